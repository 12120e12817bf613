"""Speed of BezierFeatures and KBMForwardKinematics for n = 3..6 joints.

Prints, for each joint count: transform throughput (samples/s and GB/s of
features written), fit time with 2 * 3^n samples, and one-sample predict
latency. Run: ``python benchmarks/bench_fk.py``.
"""

import numpy as np
from _timing import best_of

from sklearn_kbm import BezierFeatures, KBMForwardKinematics


def main():
    rng = np.random.default_rng(0)
    print(
        f"{'n':>2} {'p':>6} {'transform samples/s':>20} {'GB/s':>6} {'fit s (m=2p)':>13} "
        f"{'predict 1 sample us':>20}"
    )
    for n in range(3, 7):
        p = 3**n
        Q = rng.uniform(-np.pi, np.pi, (20000 if n < 6 else 5000, n))
        F = BezierFeatures().fit(Q)
        t = best_of(F.transform, Q, repeat=3)
        m = 2 * p
        Qf = rng.uniform(-np.pi, np.pi, (m, n))
        Y = np.c_[np.cos(Qf).sum(1), np.sin(Qf).prod(1), np.cos(Qf[:, 0])]
        model = KBMForwardKinematics()
        t_fit = best_of(model.fit, Qf, Y, repeat=3)
        q1 = Qf[:1]
        t_pred = best_of(model.predict, q1, repeat=50)
        print(
            f"{n:>2} {p:>6} {len(Q) / t:>20.0f} {Q.shape[0] * p * 8 / t / 1e9:>6.2f} "
            f"{t_fit:>13.4f} {t_pred * 1e6:>20.1f}"
        )


if __name__ == "__main__":
    main()
