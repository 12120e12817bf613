"""
The KBM basis functions
=======================

The rational Bézier basis of one joint (degree 2 and 4) for two values of
gamma, and its partition of unity (the black line: the functions sum to one
everywhere). The well-conditioned range is ``|theta| <= a`` with
``gamma = cos(a)`` (shaded): inside it every function lies in [0, 1]; outside
it the functions stay finite (they are trigonometric polynomials) but grow,
the more so the larger gamma.
"""

import matplotlib.pyplot as plt
import numpy as np

from sklearn_kbm import BezierFeatures

theta = np.linspace(-np.pi, np.pi, 400)
fig, axes = plt.subplots(2, 2, figsize=(9, 5.5))
for row, gamma in enumerate((0.5, 0.9)):
    a = np.arccos(gamma)
    for col, degree in enumerate((2, 4)):
        ax = axes[row, col]
        # one joint: the transformer's columns are the univariate basis
        B = BezierFeatures(degree=degree, gamma=gamma).fit_transform(theta[:, None])
        ax.axvspan(-a, a, color="0.92")
        for i in range(degree + 1):
            ax.plot(theta, B[:, i], color=f"C{i}", label=f"$\\phi_{i}$")
        ax.plot(theta, B.sum(1), color="k", lw=2, label="sum = 1")
        ax.set_title(f"degree {degree}, gamma = {gamma}", fontsize=9)
        ax.set_xlabel("theta [rad]")
        ax.set_ylabel("basis function value")
        ax.legend(fontsize=7, loc="upper center", ncol=3)
fig.tight_layout()
print(
    "partition of unity:",
    np.abs(BezierFeatures(degree=4).fit_transform(theta[:, None]).sum(1) - 1).max(),
)
plt.show()
