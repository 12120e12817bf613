"""
Fitting on a Dask cluster
=========================

The fit of a KBM model is a sum over samples, so it distributes: each chunk
of samples becomes its partial normal equations on a worker, the partial sums
are added in a tree, and the solve runs once on the client
(:func:`sklearn_kbm.distributed.fit_dask`). Here a local cluster of two
in-process workers fits the Lagrangian structure of the 4-joint PUMA 560 from
20,000 noisy samples in chunks of 2,000, and the result is compared with the
in-memory fit of the same data.
"""

import time

import dask.array as da
import matplotlib.pyplot as plt
import numpy as np
from distributed import Client

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
from sklearn_kbm.distributed import fit_dask

robot = load_robot("puma560", n_joints=4)
X, y = make_inverse_dynamics(robot, 20_000, noise=0.02, random_state=0)
Xt, yt = make_inverse_dynamics(robot, 1000, random_state=1)

with Client(processes=False, n_workers=2, threads_per_worker=1, dashboard_address=None):
    t0 = time.perf_counter()
    dist = fit_dask(
        KBMInverseDynamics(structure="lagrangian"),
        da.from_array(X, chunks=(2000, -1)),
        da.from_array(y, chunks=(2000, -1)),
    )
    t_dist = time.perf_counter() - t0
t0 = time.perf_counter()
local = KBMInverseDynamics(structure="lagrangian").fit(X, y)
t_local = time.perf_counter() - t0

diff = np.abs(dist.predict(Xt) - local.predict(Xt)).max()
print(
    f"fit_dask {t_dist:.1f} s, fit {t_local:.1f} s; largest difference {diff:.1e} N m"
)
rmse = np.sqrt(np.mean((dist.predict(Xt) - yt) ** 2, axis=0))

fig, ax = plt.subplots(figsize=(5, 3))
ax.bar(np.arange(1, 5), rmse)
ax.set_xticks(np.arange(1, 5))
ax.set_xlabel("joint")
ax.set_ylabel("test RMSE [N m]")
ax.set_yscale("log")
ax.set_title("Lagrangian model fitted on 2 workers (2 % noise)")
fig.tight_layout()
plt.show()
