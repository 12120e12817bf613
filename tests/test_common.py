"""scikit-learn's estimator checks over every public estimator of the package."""

import importlib.util

from sklearn.utils.estimator_checks import parametrize_with_checks

from sklearn_kbm import (
    BezierFeatures,
    InverseDynamicsFeatures,
    KBMChainDynamics,
    KBMForwardKinematics,
    KBMInverseDynamics,
    SemiParametricRegressor,
)
from sklearn_kbm.baselines import (
    ARDGaussianProcessRegressor,
    LWPRRegressor,
    RigidBodyRegressor,
)
from sklearn_kbm.datasets import load_robot

ESTIMATORS = [
    BezierFeatures(),
    BezierFeatures(basis="fourier", gamma=0.3),
    KBMForwardKinematics(),
    KBMForwardKinematics(alpha="auto", basis="fourier"),
    InverseDynamicsFeatures(),
    KBMInverseDynamics(),
    KBMInverseDynamics(structure="lagrangian", alpha="auto", friction=True),
    KBMForwardKinematics(estimation="bayesian"),
    KBMForwardKinematics(estimation="sparse", basis="fourier"),
    KBMInverseDynamics(structure="lagrangian", estimation="bayesian"),
    KBMInverseDynamics(
        structure="lagrangian",
        basis="fourier",
        estimation="bayesian",
        serial_chain_columns=True,
    ),
    KBMInverseDynamics(estimation="sparse"),
    KBMChainDynamics(n_starts=2, random_state=0),
    LWPRRegressor(n_epochs=1),
    ARDGaussianProcessRegressor(),
    RigidBodyRegressor(robot=load_robot("ur5", n_joints=1)),
    SemiParametricRegressor(RigidBodyRegressor(robot=load_robot("ur5", n_joints=1))),
]
if importlib.util.find_spec("jax") is not None:  # the optional extra "deep"
    from sklearn_kbm.baselines import DeLaNRegressor

    ESTIMATORS.append(DeLaNRegressor(n_units=4, max_epochs=2, random_state=0))
if importlib.util.find_spec("figaroh") is not None:  # the optional extra "figaroh"
    from sklearn_kbm.experiments import FigarohIdentification

    ESTIMATORS.append(FigarohIdentification(robot=load_robot("ur5", n_joints=2)))
# make_gpr returns a Pipeline of scikit-learn's own StandardScaler and
# ARDGaussianProcessRegressor (checked above with its default kernel); its ARD
# kernel has one length scale per input of the robot, so generic data of other
# widths does not apply.

# The inverse-dynamics estimators take X = [q, qd, qdd] with 3 * n_joints columns
# and y with one torque column per joint. These generic checks feed data with 1, 2,
# 4, 5 or 10 columns (or 1-D / 5-column targets) and our contract rejects it with a
# ValueError naming the numbers; nothing else in them fails (verified by reading
# each failure: they all stop at that ValueError).
_CONTRACT = "generic data has a column count that is not 3 * n_joints [q, qd, qdd]"
_ID_CHECKS = [
    "check_dtype_object",
    "check_estimators_dtypes",
    "check_estimators_fit_returns_self",
    "check_estimators_overwrite_params",
    "check_fit2d_1feature",
    "check_fit2d_1sample",
    "check_fit_check_is_fitted",
    "check_fit_idempotent",
    "check_n_features_in",
    "check_n_features_in_after_fitting",
    "check_positive_only_tag_during_fit",
    "check_readonly_memmap_input",
]
_ID_REGRESSOR_CHECKS = [
    "check_estimators_partial_fit_n_features",
    "check_non_transformer_estimators_n_iter",
    "check_regressor_data_not_an_array",
    "check_regressor_multioutput",
    "check_regressors_int",
    "check_regressors_no_decision_function",
    "check_regressors_train",
]
EXPECTED_FAILED = {
    "InverseDynamicsFeatures": dict.fromkeys(_ID_CHECKS, _CONTRACT),
    "KBMInverseDynamics": dict.fromkeys(_ID_CHECKS + _ID_REGRESSOR_CHECKS, _CONTRACT),
    "RigidBodyRegressor": dict.fromkeys(
        [
            c
            for c in _ID_CHECKS + _ID_REGRESSOR_CHECKS
            if "partial_fit" not in c and "n_iter" not in c
        ],
        _CONTRACT,  # it has no partial_fit
    ),
    "KBMChainDynamics": dict.fromkeys(_ID_CHECKS + _ID_REGRESSOR_CHECKS, _CONTRACT),
    # FIGAROH 1.0.2 fails on a one-joint arm (Pinocchio returns its 1 x 10
    # regressor as a 1-D array), so the checked arm has two joints: 6 columns,
    # and the generic data of these checks has 3 (verified: each stops at the
    # column-count ValueError)
    "FigarohIdentification": dict.fromkeys(
        [
            c
            for c in _ID_CHECKS + _ID_REGRESSOR_CHECKS
            if "partial_fit" not in c and "n_iter" not in c
        ]
        + [
            "check_dict_unchanged",
            "check_dont_overwrite_parameters",
            "check_estimators_nan_inf",
            "check_estimators_pickle",
            "check_f_contiguous_array_estimator",
            "check_fit2d_predict1d",
            "check_fit_score_takes_y",
            "check_methods_sample_order_invariance",
            "check_methods_subset_invariance",
            "check_pipeline_consistency",
            "check_supervised_y_2d",
        ],
        _CONTRACT,
    ),
    "DeLaNRegressor": dict.fromkeys(
        [
            c
            for c in _ID_CHECKS + _ID_REGRESSOR_CHECKS
            if "partial_fit" not in c and "n_iter" not in c
        ],
        _CONTRACT,  # no partial_fit; n_iter_ is checked on 3 columns and passes
    ),
    # its parts are the inverse-dynamics estimators above
    "SemiParametricRegressor": dict.fromkeys(
        [c for c in _ID_CHECKS + _ID_REGRESSOR_CHECKS if "n_iter" not in c], _CONTRACT
    ),
}


# Generic data of 10 columns make a forward-kinematics model of 3**10 = 59049
# parameters; the Bayesian and sparse modes work on p x p normal equations
# (26 GiB here) and refuse that size with a ValueError before allocating (the
# ridge mode's minimum-norm lstsq on the design handles it). Verified: each of
# these stops at that ValueError.
_WIDE = "10 generic columns give 59049 parameters: 26 GiB normal equations, refused"
_WIDE_CHECKS = [
    "check_dtype_object",
    "check_fit2d_1sample",
    "check_regressor_data_not_an_array",
    "check_regressor_multioutput",
    "check_regressors_int",
    "check_regressors_train",
]


def _xfail(est):
    if type(est).__name__ == "KBMForwardKinematics" and est.estimation != "ridge":
        return dict.fromkeys(_WIDE_CHECKS, _WIDE)
    return EXPECTED_FAILED.get(type(est).__name__, {})


@parametrize_with_checks(ESTIMATORS, expected_failed_checks=_xfail)
def test_sklearn_compatible(estimator, check):
    check(estimator)
