"""Package-level promises: a light import, the public names."""

import subprocess
import sys

import sklearn_kbm


def test_import_is_light():
    """The learners never import Pinocchio or matplotlib; datasets import
    Pinocchio only when a robot is loaded; JAX (optional) only when a
    DeLaNRegressor is fitted or used."""
    code = (
        "import sys, sklearn_kbm, sklearn_kbm.datasets, sklearn_kbm.baselines;"
        "print('pinocchio' in sys.modules, 'matplotlib' in sys.modules,"
        " 'jax' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert out.stdout.split() == ["False", "False", "False"]


def test_public_names():
    assert set(sklearn_kbm.__all__) == {
        "BezierFeatures",
        "ChainTorqueEvaluator",
        "InverseDynamicsFeatures",
        "KBMChainDynamics",
        "KBMForwardKinematics",
        "KBMInverseDynamics",
        "LagrangianTorqueEvaluator",
        "PositionEvaluator",
        "RLSTorqueEvaluator",
        "InertiaCertificate",
        "ResidualChangeDetector",
        "SemiParametricRegressor",
        "TorqueEvaluator",
        "__version__",
    }
    for name in sklearn_kbm.__all__:
        assert getattr(sklearn_kbm, name) is not None
    assert sklearn_kbm.__version__.count(".") == 2


def test_no_references_to_files_outside_the_repository():
    """The installed package, its docs sources, examples and README name no
    file a user does not have (the project's design notes live outside)."""
    from pathlib import Path

    pkg = Path(sklearn_kbm.__file__).parent
    root = pkg.parent
    files = [p for p in pkg.rglob("*") if p.suffix in {".py", ".json", ".txt"}]
    for sub in ("docs", "examples"):
        if (root / sub).is_dir():
            files += [
                p
                for p in (root / sub).rglob("*")
                if p.suffix in {".py", ".rst", ".txt", ".html"}
            ]
    files += [p for p in (root / "README.md",) if p.is_file()]
    assert len(files) > 30
    bad = [
        str(p)
        for p in files
        if any(s in p.read_text(errors="ignore") for s in ("kbm-math", "../shared"))
    ]
    assert bad == []
