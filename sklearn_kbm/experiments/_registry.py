"""The one registry of compared methods, for the simulated tables and the logs.

Each method is registered once, with where it runs (``"simulation"``: the
paper's tables and the seven-joint table; ``"log"``: ``kbm-bench --log``),
whether it needs the arm's kinematics, whether it predicts standard
deviations, and a builder from a :class:`Setting` (the data's joints, noise,
friction, the physics model of a log). :func:`build_method` is the only way
an experiment makes an estimator; ``make_method`` and ``log_method`` are its
two faces.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = ["REGISTRY", "MethodSpec", "Setting", "build_method", "method_names"]


@dataclass
class Setting:
    """What a builder needs to know of the data.

    Attributes
    ----------
    n_joints : int
        Joints.
    robot : Robot or None
        The simulated robot (its model for the rigid-body oracle).
    noise : float
        Relative noise of the training torques (0: noise-free).
    friction : bool
        Whether the data have friction (the logs do).
    quick : bool
        Cheaper settings (fewer GPR restarts and LWPR epochs).
    random_state : int
        Seed of the methods' randomness.
    lwpr_init_d : float
        LWPR's ``init_d``.
    positive_inertia : str
        The KBM models' ``positive_inertia``.
    physics : estimator or None
        A log's rigid-body identification (from its URDF).
    kbm_params : dict
        More parameters of every KBM model of a log (friction at the motors,
        smooth Coulomb switches).
    """

    n_joints: int
    robot: object = None
    noise: float = 0.05
    friction: bool = False
    quick: bool = False
    random_state: int = 0
    lwpr_init_d: float = 0.1
    positive_inertia: str = "auto"
    physics: object = None
    kbm_params: dict = field(default_factory=dict)


@dataclass(frozen=True)
class MethodSpec:
    """One compared method."""

    name: str
    build: Callable[[Setting], object]
    where: tuple
    has_std: bool = False
    needs_kinematics: bool = False


#: name -> MethodSpec, in the order of the tables.
REGISTRY: dict[str, MethodSpec] = {}


def register(name, *, where=("simulation", "log"), has_std=False, kinematics=False):
    """Register the decorated builder as method ``name``."""

    def deco(fn):
        REGISTRY[name] = MethodSpec(name, fn, tuple(where), has_std, kinematics)
        return fn

    return deco


def method_names(where: str) -> tuple:
    """The registered methods that run in ``where`` (``"simulation"``,
    ``"log"``), in registration order."""
    return tuple(n for n, s in REGISTRY.items() if where in s.where)


def build_method(name: str, setting: Setting, *, where: str):
    """The unfitted estimator of method ``name`` for ``setting``.

    Raises
    ------
    ValueError
        If ``name`` is not a method of ``where``, or needs the kinematics
        that ``setting`` lacks.
    """
    spec = REGISTRY.get(name)
    if spec is None or where not in spec.where:
        raise ValueError(
            f"unknown method {name!r}; expected one of {method_names(where)}"
        )
    if spec.needs_kinematics and setting.physics is None and setting.robot is None:
        raise ValueError(
            f"{name!r} needs the arm's kinematics: pass physics (kbm-bench: --urdf)."
        )
    return spec.build(setting)


# ------------------------------------------------------------------ builders
#: the ridge mode's alpha: GCV on noisy data, plain least squares noise-free
_MODE_PARAMS = {
    "ridge": lambda s: {"alpha": "auto" if s.noise > 0 else 0.0},
    "bayesian": lambda s: {},
    "sparse": lambda s: {},
}
_MODE_STD = {"ridge": False, "bayesian": True, "sparse": False}


def _kbm_grid(structure, serial_chain, mode):
    def build(s):
        from sklearn_kbm import KBMInverseDynamics

        return KBMInverseDynamics(
            structure=structure,
            serial_chain_columns=serial_chain,
            basis="fourier",
            estimation=mode,
            positive_inertia=s.positive_inertia,
            **_MODE_PARAMS[mode](s),
        )

    return build


# kbm-<structure>-<mode>; "chain": the Lagrangian structure with the columns
# of a serial chain's inertia matrix (serial_chain_columns=True)
for _label, _structure, _serial in (
    ("paper", "paper", False),
    ("lagrangian", "lagrangian", False),
    ("chain", "lagrangian", True),
):
    for _mode in _MODE_PARAMS:
        register(
            f"kbm-{_label}-{_mode}", where=("simulation",), has_std=_MODE_STD[_mode]
        )(_kbm_grid(_structure, _serial, _mode))


def _log_kbm(s, *, noise_weights=False):
    from sklearn_kbm import KBMInverseDynamics

    return KBMInverseDynamics(
        structure="lagrangian",
        estimation="bayesian",
        basis="fourier",
        friction=True,
        output_weights="noise" if noise_weights else "auto",
    ).set_params(**s.kbm_params)


register("kbm", where=("log",), has_std=True)(_log_kbm)
register("kbm-noise", where=("log",), has_std=True)(
    lambda s: _log_kbm(s, noise_weights=True)
)


@register("kbm-factored", has_std=True)
def _factored(s):
    from sklearn_kbm import KBMChainDynamics

    p = s.kbm_params
    return KBMChainDynamics(
        friction=s.friction,
        coulomb_velocity=p.get("coulomb_velocity", 0.0),
        stribeck_velocity=p.get("stribeck_velocity"),
        transmission=p.get("transmission"),
        random_state=s.random_state,
    )


def _residual(s, name="kbm"):
    return REGISTRY[name].build(s).set_params(positive_inertia="off")


@register("factored-semi-gate", where=("log",), has_std=True)
def _factored_semi(s):
    from sklearn_kbm import SemiParametricRegressor

    return SemiParametricRegressor(
        _factored(s), residual=_residual(s), gate="validation"
    )


def _physics(s):
    from sklearn.base import clone

    from sklearn_kbm.baselines import RigidBodyRegressor

    if s.physics is not None:
        return clone(s.physics)
    return RigidBodyRegressor(robot=s.robot, friction=s.friction)


def _semi(kind):
    def build(s):
        from sklearn_kbm import SemiParametricRegressor

        residual = None  # the semi-parametric model's default residual model
        if kind == "noise" or s.kbm_params:
            residual = _residual(s, "kbm-noise" if kind == "noise" else "kbm")
        gate = "validation" if kind == "gate" else None
        return SemiParametricRegressor(_physics(s), residual=residual, gate=gate)

    return build


for _name, _kind in (("semi", ""), ("semi-noise", "noise"), ("semi-gate", "gate")):
    register(_name, where=("log",), has_std=True, kinematics=True)(_semi(_kind))


def _gpr(per_output):
    def build(s):
        from sklearn_kbm.baselines import make_gpr

        return make_gpr(
            3 * s.n_joints,
            n_restarts_optimizer=0 if s.quick else 1,
            per_output=per_output,
            random_state=s.random_state,
        )

    return build


register("gpr", has_std=True)(_gpr(True))
register("gpr-shared", where=("simulation",), has_std=True)(_gpr(False))


@register("lwpr")
def _lwpr(s):
    from sklearn_kbm.baselines import LWPRRegressor

    return LWPRRegressor(
        init_d=s.lwpr_init_d,
        n_epochs=2 if s.quick else 3,
        random_state=s.random_state,
    )


register("rigid-body", kinematics=True)(_physics)


@register("figaroh", where=("log",), kinematics=True)
def _figaroh(s):
    """FIGAROH's identification (base parameters, weighted least squares) with
    its friction, rotor-inertia and offset columns; needs ``figaroh`` (the
    ``figaroh`` extra) and the arm's kinematics (``--urdf``)."""
    from ._figaroh import FigarohIdentification

    robot = s.physics.robot if s.physics is not None else s.robot
    return FigarohIdentification(robot=robot)


@register("delan")
def _delan(s):
    """Deep Lagrangian Networks, tuned on held-out training rows (the last
    rows in time on a log), with friction where the data have it; needs JAX
    (the ``deep`` extra)."""
    from sklearn_kbm.baselines import DeLaNRegressor

    return DeLaNRegressor(
        tune=True,
        friction=s.friction,
        validation_split="last" if s.friction else "random",
        random_state=s.random_state,
    )
