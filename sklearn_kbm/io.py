"""Saving and loading fitted models safely, with ``skops.io``.

``pickle`` and ``joblib`` files run arbitrary code when loaded: load them only
from sources you trust. The skops format stores a model as data and, when
loading, refuses every type that is not on an explicit list. :func:`load` trusts
exactly the package's own types (:data:`TRUSTED_TYPES`) besides what skops
trusts by default (numpy arrays, scikit-learn's estimators, builtins); a file
holding anything else is refused. ``skops`` is an optional dependency
(``pip install skops``).
"""

from __future__ import annotations

__all__ = ["TRUSTED_TYPES", "dump", "load"]

#: The package's types that a saved model may contain.
TRUSTED_TYPES = [
    "sklearn_kbm._bayes.DualPosterior",  # the module path of 0.1.0
    "sklearn_kbm._bayes.GaussianPosterior",
    "sklearn_kbm._estimation.evidence.DualPosterior",
    "sklearn_kbm._estimation.evidence.GaussianPosterior",
    "sklearn_kbm._columns.ColumnLayout",
    "sklearn_kbm._columns.Segment",
    "sklearn_kbm._dynamics.KBMInverseDynamics",
    "sklearn_kbm._features.BezierFeatures",
    "sklearn_kbm._features.InverseDynamicsFeatures",
    "sklearn_kbm._chain.estimator.KBMChainDynamics",
    "sklearn_kbm._inertia.InertiaCertificate",
    "sklearn_kbm._kinematics.KBMForwardKinematics",
    "sklearn_kbm._lagrangian.LagrangianLayout",
    "sklearn_kbm._semiparametric.SemiParametricRegressor",
    "sklearn_kbm.baselines._rigid_body.RigidBodyRegressor",
    "sklearn_kbm.baselines._ard_gpr.ARDGaussianProcessRegressor",
    "sklearn_kbm.baselines._gpr.PerOutputRegressor",
    "sklearn_kbm.baselines._lwpr.LWPRRegressor",
    "sklearn_kbm.baselines._delan.DeLaNRegressor",
    "sklearn_kbm.baselines._lwpr_core.LWPRSubmodel",
    "sklearn_kbm.baselines._lwpr_core.Options",
    "sklearn_kbm.baselines._lwpr_core.ReceptiveField",
    # the kernels of make_gpr (scikit-learn's own)
    "sklearn.gaussian_process.kernels.ConstantKernel",
    "sklearn.gaussian_process.kernels.Product",
    "sklearn.gaussian_process.kernels.RBF",
    "sklearn.gaussian_process.kernels.Sum",
    "sklearn.gaussian_process.kernels.WhiteKernel",
    "sklearn_kbm.datasets._robot.Robot",
]


def _skops():
    try:
        import skops.io as sio
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "saving and loading models safely needs skops: pip install skops"
        ) from exc
    return sio


def dump(model, file) -> None:
    """Save a fitted model in the skops format.

    Parameters
    ----------
    model : estimator
        A KBM estimator or transformer, fitted or not (or a scikit-learn
        pipeline of them).
    file : str or path-like
        Destination (conventionally ``*.skops``).

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> from sklearn_kbm import KBMForwardKinematics
    >>> from sklearn_kbm.io import dump, load
    >>> Q = np.random.default_rng(0).uniform(-2, 2, size=(30, 2))
    >>> model = KBMForwardKinematics().fit(Q, np.cos(Q[:, 0]) + np.sin(Q.sum(1)))
    >>> path = os.path.join(tempfile.mkdtemp(), "fk.skops")
    >>> dump(model, path)
    >>> bool(np.all(load(path).predict(Q) == model.predict(Q)))
    True
    """
    _skops().dump(model, file)


def load(file):
    """Load a model saved by :func:`dump`, trusting only the package's types.

    Parameters
    ----------
    file : str or path-like
        A file written by :func:`dump`.

    Returns
    -------
    model : estimator
        The saved model, as it was dumped.

    Raises
    ------
    skops.io.exceptions.UntrustedTypesFoundException
        If the file holds a type outside :data:`TRUSTED_TYPES` and skops's
        defaults: such a file is not loaded.
    """
    return _skops().load(file, trusted=TRUSTED_TYPES)
