"""
A pipeline with GridSearchCV over gamma and alpha
=================================================

``InverseDynamicsFeatures`` followed by ``Ridge`` is the paper's model; a grid
search picks the KBM weight ``gamma`` and the ridge penalty by cross-validation,
like any scikit-learn pipeline.
"""

from sklearn.linear_model import Ridge
from sklearn.model_selection import GridSearchCV, KFold
from sklearn.pipeline import make_pipeline

from sklearn_kbm import InverseDynamicsFeatures, KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics, paper_regions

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
).fit(X, y)
print("best:", grid.best_params_, f"R2 {grid.best_score_:.4f}")

# the same search on the estimator itself, with GCV's alpha as a candidate
est = GridSearchCV(
    KBMInverseDynamics(),
    {"gamma": [0.5, 0.9], "alpha": [1e-4, "auto"], "basis": ["bezier", "fourier"]},
    cv=KFold(4, shuffle=True, random_state=0),
).fit(X, y)
print("estimator:", est.best_params_, f"R2 {est.best_score_:.4f}")
Xe, ye = make_inverse_dynamics(robot, 500, q_range=test, random_state=1)
print("extrapolation R2 (region 8x larger):", round(est.score(Xe, ye), 4))
