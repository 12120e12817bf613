"""DeLaNRegressor: Deep Lagrangian Networks for inverse dynamics (on JAX)."""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, _fit_context
from sklearn.model_selection import ParameterGrid
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from ._delan_components import DeLaNComponentsMixin

__all__ = ["DEFAULT_DELAN_GRID", "DeLaNRegressor"]

_ACTIVATIONS = ("softplus", "tanh", "elu", "relu", "sin")
#: The parameters ``param_grid`` may vary.
_TUNABLE = (
    "n_units",
    "n_layers",
    "activation",
    "learning_rate",
    "max_epochs",
    "batch_size",
    "weight_decay",
)
#: ``tune=True`` with ``param_grid=None``: a centre (64 units, 2 layers,
#: softplus, learning rate 3e-3, weight decay 1e-5) and one change of each
#: kind from it (tanh, 128 units, 3 layers, learning rate 1e-3, weight decay
#: 1e-4): six trainings, the epochs of each chosen on its validation curve
#: (every 50 epochs up to ``max_epochs``).
_CENTRE = {
    "n_units": 64,
    "n_layers": 2,
    "activation": "softplus",
    "learning_rate": 3e-3,
    "weight_decay": 1e-5,
}
DEFAULT_DELAN_GRID = [
    {k: [v] for k, v in (_CENTRE | change).items()}
    for change in (
        {},
        {"activation": "tanh"},
        {"n_units": 128},
        {"n_layers": 3},
        {"learning_rate": 1e-3},
        {"weight_decay": 1e-4},
    )
]
#: Epochs per compiled block of Adam steps (and between validation scores).
_CHUNK = 50


def _net():
    """The JAX module, imported on first use (the package imports without JAX)."""
    try:
        import jax  # noqa: F401
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "DeLaNRegressor needs JAX: pip install 'sklearn-kbm[deep]' "
            "(or pip install jax jaxlib)."
        ) from exc
    from . import _delan_net

    return _delan_net


def _x64():
    import jax

    return jax.enable_x64(True)


def _positive(x):
    x = np.asarray(x, dtype=np.float64)
    return np.where(np.isfinite(x) & (x > 1e-12), x, 1.0)


class DeLaNRegressor(DeLaNComponentsMixin, RegressorMixin, BaseEstimator):
    """Deep Lagrangian Network: inverse dynamics with a learned Lagrangian.

    The model of Lutter, Ritter & Peters (ICLR 2019) in the form of Lutter &
    Peters (IJRR 2023): one network gives the lower-triangular Cholesky factor
    ``L(q)`` of the inertia matrix, its diagonal through a softplus plus a
    small shift, so that ``M(q) = L(q) L(q)^T`` is positive definite at every
    ``q``; another the potential ``V(q)``. The torques follow from the
    Euler-Lagrange equation by automatic differentiation::

        tau = M(q) qdd + dM/dt qd - d/dq (qd^T M qd / 2) + dV/dq + tau_f(qd)

    with ``dM/dt`` the derivative of ``M`` along ``qd`` (a Jacobian-vector
    product) and, with ``friction``, ``tau_f = b qd + c sign(qd)``, viscous
    ``b >= 0`` and Coulomb ``c >= 0`` per joint (softplus). The loss is the
    mean squared torque error with each joint divided by its training torque
    standard deviation, plus ``weight_decay`` times the squared weights;
    minimised by Adam on minibatches (the learning rate decays exponentially
    to a tenth over the training). Inputs are standardised and the outputs of
    the networks scaled by fixed factors of the training data (the torques'
    standard deviations over the accelerations' per joint for ``L``'s rows,
    their mean times the positions' for ``V``).
    Computation is in float64 on JAX (CPU or accelerator).

    Parameters
    ----------
    n_units : int, default=64
        Hidden units per layer (both networks).
    n_layers : int, default=2
        Hidden layers per network.
    activation : {"softplus", "tanh", "elu", "relu", "sin"}, default="softplus"
        Hidden activation (``M`` and ``V`` are differentiated: a smooth one
        gives smooth Coriolis and gravity terms; relu gives piecewise ones).
    learning_rate : float, default=3e-3
        Adam's initial step size.
    max_epochs : int, default=500
        Passes over the training data.
    batch_size : int, default=64
        Rows per Adam step (all rows when there are fewer).
    weight_decay : float, default=1e-5
        Factor of the squared weight matrices in the loss.
    friction : bool, default=False
        Learn viscous and Coulomb friction per joint.
    tune : bool, default=False
        Choose the parameters of ``param_grid`` and the number of epochs by
        the torque loss on a held-out ``validation_fraction`` of the training
        rows (scored every 50 epochs), then refit on all training rows with
        the best (same learning-rate schedule, stopped at the best epoch).
    param_grid : dict, list of dict or None, default=None
        The candidates (as for :class:`~sklearn.model_selection.ParameterGrid`;
        keys among ``n_units``, ``n_layers``, ``activation``,
        ``learning_rate``, ``max_epochs``, ``batch_size``, ``weight_decay``);
        None is the default grid: a centre (64 units, 2 layers, softplus,
        learning rate 3e-3, weight decay 1e-5) and one change of each kind
        from it (tanh; 128 units; 3 layers; learning rate 1e-3; weight decay
        1e-4), six candidates.
    validation_fraction : float, default=0.2
        Share of the training rows held out when tuning.
    validation_split : {"random", "last"}, default="random"
        Which rows are held out: drawn at random, or the last ones in the
        order given (for rows in time order, e.g. one logged trajectory: the
        random split holds out neighbours of training rows and cannot see
        how the model extrapolates in time).
    random_state : int, RandomState instance or None, default=None
        Seeds the initial weights, the minibatches and the validation split.

    Attributes
    ----------
    n_joints_ : int
    params_ : dict of ndarray
        The networks' weights (``"L0_W"``, ..., ``"V0_W"``, ...) and the raw
        friction parameters (``"friction"``), plain numpy arrays.
    scales_ : dict of ndarray
        The fixed input and output scales of the training data.
    friction_coef_ : ndarray of shape (n_joints, 2)
        Viscous and Coulomb coefficients per joint (nonnegative); only with
        ``friction``.
    loss_curve_ : ndarray of shape (n_epochs,)
        Mean training loss per epoch.
    n_iter_ : int
        Epochs of the final fit.
    best_params_ : dict
        With ``tune``: the chosen candidate (``max_epochs`` the schedule's
        length); the fit stopped after ``n_iter_`` epochs.
    validation_indices_ : ndarray of int
        With ``tune``: the training rows held out for the choice.
    cv_results_ : list of dict
        With ``tune``: per candidate its ``params``, the validation loss at
        every checkpoint (``validation_nmse``: the torque MSE per joint over
        the training torques' variance, averaged over joints), the best
        (``best_nmse``) and its epoch (``best_epoch``).

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_kbm.baselines import DeLaNRegressor
    >>> from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
    >>> robot = load_robot("puma560", n_joints=2)
    >>> X, y = make_inverse_dynamics(robot, 200, random_state=0)
    >>> model = DeLaNRegressor(n_units=16, max_epochs=50, random_state=0).fit(X, y)
    >>> model.predict(X[:3]).shape
    (3, 2)
    >>> bool((np.linalg.eigvalsh(model.inertia_matrix(X[:5, :2])) > 0).all())
    True
    """

    _parameter_constraints: dict = {
        "n_units": [Interval(Integral, 1, None, closed="left")],
        "n_layers": [Interval(Integral, 1, None, closed="left")],
        "activation": [StrOptions(set(_ACTIVATIONS))],
        "learning_rate": [Interval(Real, 0, None, closed="neither")],
        "max_epochs": [Interval(Integral, 1, None, closed="left")],
        "batch_size": [Interval(Integral, 1, None, closed="left")],
        "weight_decay": [Interval(Real, 0, None, closed="left")],
        "friction": ["boolean"],
        "tune": ["boolean"],
        "param_grid": [dict, list, None],
        "validation_fraction": [Interval(Real, 0, 1, closed="neither")],
        "validation_split": [StrOptions({"random", "last"})],
        "random_state": ["random_state"],
    }

    def __init__(
        self,
        *,
        n_units=64,
        n_layers=2,
        activation="softplus",
        learning_rate=3e-3,
        max_epochs=500,
        batch_size=64,
        weight_decay=1e-5,
        friction=False,
        tune=False,
        param_grid=None,
        validation_fraction=0.2,
        validation_split="random",
        random_state=None,
    ):
        self.n_units = n_units
        self.n_layers = n_layers
        self.activation = activation
        self.learning_rate = learning_rate
        self.max_epochs = max_epochs
        self.batch_size = batch_size
        self.weight_decay = weight_decay
        self.friction = friction
        self.tune = tune
        self.param_grid = param_grid
        self.validation_fraction = validation_fraction
        self.validation_split = validation_split
        self.random_state = random_state

    # ------------------------------------------------------------------ fit
    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y) -> DeLaNRegressor:
        """Train the networks on ``X = [q, qd, qdd]`` and torques ``y``.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]`` (rad, rad/s, rad/s^2).
        y : array-like of shape (n_samples, n_joints) or (n_samples,)
            Joint torques (N m); 1-D for one joint.

        Returns
        -------
        self : DeLaNRegressor
            The fitted estimator.
        """
        X, y = validate_data(
            self, X, y, multi_output=True, y_numeric=True, dtype=np.float64
        )
        for stale in ("best_params_", "cv_results_", "validation_indices_"):
            self.__dict__.pop(stale, None)  # of an earlier fit with tune
        self.__dict__.pop("friction_coef_", None)
        self._y_1d = y.ndim == 1
        Y = y.reshape(len(y), -1)
        n = Y.shape[1]
        self._check_columns(X, n)
        self.n_joints_ = n
        seed = int(check_random_state(self.random_state).randint(2**31 - 1))
        base = {k: getattr(self, k) for k in _TUNABLE}
        self.scales_ = self._scales(X, Y)
        if self.tune:
            best, stop = self._search(X, Y, base, seed)
            config, self.best_params_ = base | best, best
        else:
            config, stop = base, None
        params, curve = self._train(X, Y, config, seed, stop=stop)
        self.params_ = params
        self.loss_curve_ = curve
        self.n_iter_ = int(curve.size)
        self._config = (n, int(config["n_layers"]), config["activation"], self.friction)
        if self.friction:
            self.friction_coef_ = self._call("friction_coef")
        return self

    def _check_columns(self, X, n):
        if X.shape[1] != 3 * n:
            raise ValueError(
                f"X has {X.shape[1]} columns; inverse dynamics needs 3*n_joints "
                f"columns [q, qd, qdd]: y has {n} column(s) (joints), so X needs "
                f"{3 * n}."
            )

    @staticmethod
    def _scales(X, Y):
        n = Y.shape[1]
        q, qd, qdd = X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]
        tau = _positive(Y.std(axis=0))
        q_scale = _positive(q.std(axis=0))
        return {
            "q_mean": q.mean(axis=0),
            "q_scale": q_scale,
            "tau": tau,
            "m": tau / _positive(qdd.std(axis=0)),
            "v": np.asarray(tau.mean() * q_scale.mean()),
            "f": np.c_[tau / _positive(qd.std(axis=0)), tau],
        }

    def _search(self, X, Y, base, seed):
        """The best candidate of the grid and its epoch, by validation on a
        held-out share of the training rows."""
        grid = self.param_grid if self.param_grid is not None else DEFAULT_DELAN_GRID
        for d in [grid] if isinstance(grid, dict) else grid:
            unknown = set(d) - set(_TUNABLE)
            if unknown:
                raise ValueError(
                    f"param_grid has keys {sorted(unknown)}; it may vary only "
                    f"{list(_TUNABLE)}."
                )
        m = X.shape[0]
        n_val = int(round(self.validation_fraction * m))
        if n_val < 1 or n_val >= m:
            raise ValueError(
                f"validation_fraction={self.validation_fraction} of {m} rows "
                "leaves no training or no validation row."
            )
        if self.validation_split == "last":
            perm = np.arange(m)[::-1]
        else:
            perm = np.random.default_rng(seed).permutation(m)
        val, tr = np.sort(perm[:n_val]), np.sort(perm[n_val:])
        self.validation_indices_ = val
        results = []
        for cand in ParameterGrid(grid):
            config = base | cand
            _, _, scores = self._train(
                X[tr], Y[tr], config, seed, validation=(X[val], Y[val])
            )
            k = int(np.nanargmin(scores)) if np.isfinite(scores).any() else 0
            results.append(
                {
                    "params": dict(cand),
                    "validation_nmse": scores,
                    "best_nmse": float(scores[k]),
                    "best_epoch": int(min((k + 1) * _CHUNK, config["max_epochs"])),
                }
            )
        self.cv_results_ = results
        best = min(results, key=lambda r: np.nan_to_num(r["best_nmse"], nan=np.inf))
        return best["params"], best["best_epoch"]

    def _train(self, X, Y, config, seed, *, validation=None, stop=None):
        """Adam on minibatches; returns the numpy parameters, the loss per
        epoch and, with ``validation``, the validation nMSE every ``_CHUNK``
        epochs."""
        net = _net()
        import jax.numpy as jnp

        n = Y.shape[1]
        cfg = (n, int(config["n_layers"]), config["activation"], self.friction)
        rng = np.random.default_rng(seed)
        p = net.init_params(
            rng, n, int(config["n_units"]), int(config["n_layers"]), self.friction
        )
        m = X.shape[0]
        B = int(min(config["batch_size"], m))
        per_epoch = m // B
        epochs = int(config["max_epochs"])
        run = epochs if stop is None else min(int(stop), epochs)
        curve, scores = [], []
        with _x64():
            s = {k: jnp.asarray(v) for k, v in self.scales_.items()}
            p = {k: jnp.asarray(v) for k, v in p.items()}
            mom = {k: jnp.zeros_like(v) for k, v in p.items()}
            vel = {k: jnp.zeros_like(v) for k, v in p.items()}
            if validation is not None:
                Xv, Yv = (jnp.asarray(a) for a in validation)
            total = float(epochs * per_epoch)
            lr, wd = float(config["learning_rate"]), float(config["weight_decay"])
            t = 0
            while t < run * per_epoch:
                chunk = min(_CHUNK, run - t // per_epoch)
                values = []
                for _ in range(chunk):
                    perm = rng.permutation(m)[: per_epoch * B].reshape(per_epoch, B)
                    for rows in perm:
                        t += 1
                        p, mom, vel, value = net.adam_step(
                            p,
                            mom,
                            vel,
                            s,
                            X[rows],
                            Y[rows],
                            float(t),
                            total,
                            lr,
                            wd,
                            cfg,
                        )
                        values.append(value)
                values = np.asarray(values).reshape(chunk, per_epoch).mean(axis=1)
                curve.extend(values.tolist())
                if validation is not None:
                    scores.append(float(net.loss(p, s, Xv, Yv, cfg)))
                if not np.isfinite(values[-1]):
                    break  # diverged: the curve says so
            params = {k: np.asarray(v) for k, v in p.items()}
        if validation is not None:
            return params, np.asarray(curve), np.asarray(scores)
        return params, np.asarray(curve)

    # -------------------------------------------------------------- predict
    def _call(self, what, A=None, B=None):
        net = _net()
        import jax.numpy as jnp

        with _x64():
            p = {k: jnp.asarray(v) for k, v in self.params_.items()}
            s = {k: jnp.asarray(v) for k, v in self.scales_.items()}
            if what == "friction_coef":
                return np.asarray(net.friction_coef(p, s))
            A = jnp.asarray(A)
            B = A if B is None else jnp.asarray(B)
            return np.asarray(net.batched(p, s, A, B, what, self._config))

    def predict(self, X) -> np.ndarray:
        """Torques of rows ``[q, qd, qdd]``: ``M qdd + c + g (+ friction)``.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]`` (rad, rad/s, rad/s^2).

        Returns
        -------
        y : ndarray of shape (n_samples, n_joints) or (n_samples,)
            Joint torques (N m); 1-D when fitted on a 1-D ``y``.
        """
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        out = self._call("torque", X)
        return out[:, 0] if self._y_1d else out

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.non_deterministic = False
        return tags
