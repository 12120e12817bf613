"""
A pipeline with GridSearchCV over gamma and alpha
=================================================

``InverseDynamicsFeatures`` followed by ``Ridge`` is the paper's model; a grid
search picks the KBM weight ``gamma`` and the ridge penalty by cross-validation,
like any scikit-learn pipeline. Scored by the normalised MSE per joint
(:func:`sklearn_kbm.metrics.normalized_mean_squared_error`): uniform R² would be
decided by the joint with the largest relative error alone.
"""

import matplotlib.pyplot as plt
import numpy as np
from sklearn.linear_model import Ridge
from sklearn.model_selection import GridSearchCV, KFold
from sklearn.pipeline import make_pipeline

from sklearn_kbm import InverseDynamicsFeatures, KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics, paper_regions
from sklearn_kbm.metrics import nmse_scorer

robot = load_robot("puma560", n_joints=3)
train, test = paper_regions(3)
X, y = make_inverse_dynamics(robot, 900, q_range=train, noise=0.03, random_state=0)
pipe = make_pipeline(InverseDynamicsFeatures(), Ridge(fit_intercept=False))
grid = GridSearchCV(
    pipe,
    {
        "inversedynamicsfeatures__gamma": [0.5, 0.7, 0.9],
        "ridge__alpha": [1e-6, 1e-4, 1e-2],
    },
    cv=KFold(4, shuffle=True, random_state=0),
    scoring=nmse_scorer,
).fit(X, y)
print("best:", grid.best_params_, f"nMSE {-grid.best_score_:.2e}")

# the same search on the estimator itself, with GCV's alpha as a candidate
est = GridSearchCV(
    KBMInverseDynamics(),
    {"gamma": [0.5, 0.9], "alpha": [1e-4, "auto"], "basis": ["bezier", "fourier"]},
    cv=KFold(4, shuffle=True, random_state=0),
    scoring=nmse_scorer,
).fit(X, y)
print("estimator:", est.best_params_, f"nMSE {-est.best_score_:.2e}")
Xe, ye = make_inverse_dynamics(robot, 500, q_range=test, random_state=1)
print("extrapolation nMSE (region 8x larger):", f"{-nmse_scorer(est, Xe, ye):.2e}")

# cross-validated nMSE of the pipeline over the grid
scores = -grid.cv_results_["mean_test_score"].reshape(3, 3)
fig, ax = plt.subplots(figsize=(5, 3.5))
im = ax.imshow(np.log10(scores), cmap="viridis")
ax.set_xticks(range(3), ["1e-6", "1e-4", "1e-2"])
ax.set_yticks(range(3), ["0.5", "0.7", "0.9"])
ax.set_xlabel("ridge alpha")
ax.set_ylabel("gamma")
for (i, j), v in np.ndenumerate(scores):
    ax.text(j, i, f"{v:.1e}", ha="center", va="center", color="w", fontsize=8)
fig.colorbar(im, label="log10 CV nMSE")
ax.set_title("Pipeline grid search (lower is better)", fontsize=9)
fig.tight_layout()
plt.show()
