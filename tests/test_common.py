"""scikit-learn's estimator checks over every public estimator of the package."""

from sklearn.utils.estimator_checks import parametrize_with_checks

from sklearn_kbm import BezierFeatures, KBMForwardKinematics

ESTIMATORS = [
    BezierFeatures(),
    BezierFeatures(degree=4, basis="fourier"),
    KBMForwardKinematics(),
    KBMForwardKinematics(alpha="auto", basis="fourier"),
]

# expected failures: estimator -> {check name: reason}
EXPECTED_FAILED = {}


def _xfail(est):
    return EXPECTED_FAILED.get(type(est).__name__, {})


@parametrize_with_checks(ESTIMATORS, expected_failed_checks=_xfail)
def test_sklearn_compatible(estimator, check):
    check(estimator)
