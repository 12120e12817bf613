"""Package-level promises: a light import, the public names."""

import subprocess
import sys

import sklearn_kbm


def test_import_is_light():
    """The learners never import Pinocchio or matplotlib; datasets import
    Pinocchio only when a robot is loaded."""
    code = (
        "import sys, sklearn_kbm, sklearn_kbm.datasets, sklearn_kbm.baselines;"
        "print('pinocchio' in sys.modules, 'matplotlib' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert out.stdout.split() == ["False", "False"]


def test_public_names():
    assert set(sklearn_kbm.__all__) == {
        "BezierFeatures",
        "InverseDynamicsFeatures",
        "KBMForwardKinematics",
        "KBMInverseDynamics",
        "__version__",
    }
    for name in sklearn_kbm.__all__:
        assert getattr(sklearn_kbm, name) is not None
    assert sklearn_kbm.__version__.count(".") == 2
