"""
The KBM basis functions
=======================

The rational Bézier basis of one joint (degree 2 and 4) for two values of
gamma, and the partition of unity. The well-conditioned range is
``|theta| <= a`` with ``gamma = cos(a)``.
"""

import matplotlib.pyplot as plt
import numpy as np

from sklearn_kbm._basis import univariate_basis

theta = np.linspace(-np.pi, np.pi, 400)
fig, axes = plt.subplots(1, 2, figsize=(9, 3.2), sharey=True)
for ax, degree in zip(axes, (2, 4)):
    for gamma, ls in ((0.5, "-"), (0.9, "--")):
        B = univariate_basis(theta, degree=degree, gamma=gamma)
        for i in range(degree + 1):
            ax.plot(
                theta,
                B[:, i],
                ls=ls,
                color=f"C{i}",
                label=f"i={i}" if gamma == 0.5 else None,
            )
        ax.plot(theta, B.sum(1), ls=ls, color="k", lw=0.8)
    ax.set_title(f"degree {degree} (solid gamma=0.5, dashed 0.9)")
    ax.set_xlabel("theta [rad]")
axes[0].legend(fontsize=7)
fig.tight_layout()
print(
    "partition of unity:",
    np.abs(univariate_basis(theta, degree=4, gamma=0.5).sum(1) - 1).max(),
)
