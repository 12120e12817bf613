"""Speed of InverseDynamicsFeatures and KBMInverseDynamics for n = 2..5 joints.

Prints transform throughput, fit time (paper structure with 1.3 p samples and
Lagrangian structure with 1.3 p_L / n samples) and one-sample predict latency.
Run: ``python benchmarks/bench_id.py``.
"""

import numpy as np
from _timing import best_of

from sklearn_kbm import InverseDynamicsFeatures, KBMInverseDynamics
from sklearn_kbm.experiments import lagrangian_layout


def main():
    rng = np.random.default_rng(0)
    print(
        f"{'n':>2} {'p paper':>8} {'transform samples/s':>20} {'fit paper s':>12} "
        f"{'p lagr.':>8} {'fit lagr. s':>12} {'predict 1 us (paper/lagr.)':>28}"
    )
    for n in range(2, 6):
        f = InverseDynamicsFeatures().fit(np.zeros((1, 3 * n)))
        p = f.n_output_features_
        X = rng.uniform(-1, 1, (min(20000, 4 * p), 3 * n))
        y = rng.normal(size=(len(X), n))
        t_tr = best_of(f.transform, X)
        m = int(1.3 * p)
        t_fit = (
            best_of(KBMInverseDynamics().fit, X[:m], y[:m], repeat=1)
            if n < 5
            else float("nan")
        )
        pl = lagrangian_layout(n).n_params
        ml = int(1.3 * pl / n) + 1
        lag = KBMInverseDynamics(structure="lagrangian")
        t_lag = best_of(lag.fit, X[:ml], y[:ml], repeat=1)
        pap = KBMInverseDynamics().fit(X[:200], y[:200]) if n < 5 else None
        t1 = (
            best_of(pap.predict, X[:1], repeat=20) * 1e6
            if pap is not None
            else float("nan")
        )
        t2 = best_of(lag.predict, X[:1], repeat=20) * 1e6
        print(
            f"{n:>2} {p:>8} {len(X) / t_tr:>20.0f} {t_fit:>12.3f} {pl:>8} {t_lag:>12.3f} "
            f"{t1:>13.0f} / {t2:<13.0f}"
        )


if __name__ == "__main__":
    import warnings

    warnings.simplefilter("ignore")
    main()
