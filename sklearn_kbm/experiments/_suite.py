"""The paper's experiments (Sec. IV) and the comparison with the baselines."""

from __future__ import annotations

import copy
import time
from collections import Counter
from dataclasses import asdict, dataclass, field

import numpy as np

from ._methods import DEFAULT_METHODS, evaluate, make_method, nmse

__all__ = ["Config", "run_suite"]


@dataclass
class Config:
    """Sizes and settings of the suite of :func:`run_suite`.

    Presets: ``quick_config()`` (minutes), ``full_config()`` (the paper's
    sample counts) and ``tiny_config()`` (seconds, for tests).

    ``caps`` bounds the training samples of the methods that cannot take many
    (GPR is cubic in them): a capped method is fitted at its cap, and the
    tables say so. ``table_caps`` overrides them in the comparison table of
    the ``table_caps_robots`` (the full run takes GPR to 2000 samples in the
    PUMA 560's table, to 1000 everywhere else).

    Parameters
    ----------
    sizes : tuple of int, default=(250, 500, 1000, 2000)
        Training-set sizes of the learning curves (Fig. 2).
    noise_levels : tuple of float, default=(0.01, 0.05)
        Relative torque noise levels of the noise experiment (Fig. 3).
    fig3_n_train : int, default=1000
        Training samples of the noise experiment and the uncertainty path.
    table_sizes : tuple of int, default=(500, 1000, 2000)
        Training-set sizes of the comparison table.
    caps : dict, default={"gpr": 500, "gpr-shared": 500, "lwpr": 1000}
        Method name to the largest training set it is fitted on.
    table_caps : dict, default={}
        Caps that override ``caps`` in the comparison table.
    table_caps_robots : tuple of str or None, default=None
        The robots whose table ``table_caps`` applies to (None: every robot);
        the others keep ``caps`` there too.
    n_test : int, default=500
        Samples of each test set.
    path_points : int, default=120
        Points of the uncertainty path through joint space.
    mus : tuple of float, default=(0.1, 0.3, 0.6, 1.0)
        NLMS learning rates of the adaptation experiment (Fig. 5).
    speed_repeats : int, default=5
        Repetitions of each timing of the speed experiment (the best is
        kept).
    quick : bool, default=True
        Cheaper settings of the baselines (no GPR optimiser restart, fewer
        LWPR epochs); see :func:`make_method`.
    methods : tuple of str, default=DEFAULT_METHODS
        The methods compared, names from ``METHODS``.
    seed : int, default=0
        Base seed of every data set.
    positive_inertia : str, default="auto"
        The KBM models' ``positive_inertia`` (:func:`make_method`).
    """

    sizes: tuple = (250, 500, 1000, 2000)
    noise_levels: tuple = (0.01, 0.05)
    fig3_n_train: int = 1000
    table_sizes: tuple = (500, 1000, 2000)
    caps: dict = field(
        default_factory=lambda: {"gpr": 500, "gpr-shared": 500, "lwpr": 1000}
    )
    table_caps: dict = field(default_factory=dict)
    table_caps_robots: tuple | None = None
    n_test: int = 500
    path_points: int = 120
    mus: tuple = (0.1, 0.3, 0.6, 1.0)
    speed_repeats: int = 5
    quick: bool = True
    methods: tuple = DEFAULT_METHODS
    seed: int = 0
    positive_inertia: str = "auto"

    @classmethod
    def quick_config(cls):
        """The reduced suite (minutes): the default sizes.

        Returns
        -------
        config : Config
            ``Config()``.
        """
        return cls()

    @classmethod
    def full_config(cls):
        """The paper's sample counts (hours).

        Returns
        -------
        config : Config
            Larger sizes, five noise levels, GPR up to 1000 samples (2000 in
            the PUMA 560's comparison table) and ``quick=False``.
        """
        return cls(
            sizes=(250, 500, 1000, 1831, 2500, 3662, 5493, 8000),
            noise_levels=(0.01, 0.02, 0.03, 0.04, 0.05),
            fig3_n_train=2000,
            table_sizes=(500, 1000, 2000),
            caps={"gpr": 1000, "gpr-shared": 1000, "lwpr": 4000},
            table_caps={"gpr": 2000, "gpr-shared": 2000},
            table_caps_robots=("puma560",),
            n_test=1000,
            speed_repeats=20,
            quick=False,
        )

    @classmethod
    def tiny_config(cls):
        """A suite of seconds, for tests.

        Returns
        -------
        config : Config
            Tens of samples per fit and one setting per experiment; the KBM
            models check their inertia matrix and do not project it (the
            projection of models of tens of samples is most of the time
            otherwise; its own tests are in the test suite).
        """
        return cls(
            sizes=(60, 120),
            noise_levels=(0.05,),
            fig3_n_train=120,
            table_sizes=(120,),
            caps={"gpr": 60, "gpr-shared": 60, "lwpr": 60},
            n_test=50,
            path_points=20,
            mus=(0.5,),
            speed_repeats=2,
            positive_inertia="check",
        )


class _Context:
    """What the experiments of one robot share: test sets, fitted models, counts."""

    def __init__(self, robot, cfg, progress):
        from sklearn_kbm.datasets import make_inverse_dynamics, paper_regions

        self.robot, self.cfg, self.progress = robot, cfg, progress
        self.train, test = paper_regions(robot.n_joints)
        self.tests0 = {
            region: make_inverse_dynamics(
                robot, cfg.n_test, q_range=r, random_state=cfg.seed + 2 + k
            )
            for k, (region, r) in enumerate(
                (("interpolation", self.train), ("extrapolation", test))
            )
        }
        self.warnings = Counter()
        self.fits = {}

    def n_for(self, method, n, *, table=False):
        robots = self.cfg.table_caps_robots
        table = table and (robots is None or self.robot.name in robots)
        caps = {**self.cfg.caps, **self.cfg.table_caps} if table else self.cfg.caps
        return min(n, caps.get(method, n))

    def train_set(self, n, noise, q_range=None, seed=0):
        """Training samples and the noise's standard deviation per joint."""
        from sklearn_kbm.datasets import make_inverse_dynamics
        from sklearn_kbm.datasets._samplers import add_paper_noise

        q_range = self.train if q_range is None else q_range
        X, y0 = make_inverse_dynamics(
            self.robot, n, q_range=q_range, random_state=self.cfg.seed + seed + n
        )
        rng = np.random.default_rng(self.cfg.seed + seed + n + 1)
        sigma = noise * (y0.max(0) - y0.min(0))
        return X, add_paper_noise(y0, noise, rng), sigma

    def region_fit(self, method, n, noise, *, table=False):
        """Fit ``method`` on ``n`` samples of the training region (cached) and
        score it on both regions; returns (n used, fit s, results, model)."""
        m = self.n_for(method, n, table=table)
        key = (method, m, noise)
        if key not in self.fits:
            X, y, sigma = self.train_set(m, noise, seed=40)
            rng = np.random.default_rng(self.cfg.seed + 41)
            tests = {
                r: (Xt, yt, yt + rng.normal(size=yt.shape) * sigma)
                if noise > 0
                else (Xt, yt)
                for r, (Xt, yt) in self.tests0.items()
            }
            model = make_method(
                method,
                self.robot,
                noise=noise,
                quick=self.cfg.quick,
                positive_inertia=self.cfg.positive_inertia,
            )
            fit_s, res = evaluate(
                method,
                model,
                X,
                y,
                tests,
                sigma=sigma if noise > 0 else None,
                warning_counts=self.warnings,
            )
            self.fits[key] = (m, fit_s, res, model)
        return self.fits[key]


def _row(experiment, method, n_train, noise, region, res, fit_s, **extra):
    return dict(
        experiment=experiment,
        method=method,
        n_train=int(n_train),
        noise=float(noise),
        region=region,
        fit_seconds=float(fit_s),
        **res,
        **extra,
    )


def fig2_learning_curves(ctx):
    """Test error vs training samples at 5 % noise (the full joint circle)."""
    from sklearn_kbm.datasets import make_inverse_dynamics

    cfg, robot = ctx.cfg, ctx.robot
    rows = []
    Xt, yt = make_inverse_dynamics(robot, cfg.n_test, random_state=cfg.seed + 1)
    sigma = None
    for n in cfg.sizes:
        X, y, sigma = ctx.train_set(n, 0.05, q_range=np.pi, seed=10)
        for method in cfg.methods:
            if ctx.n_for(method, n) < n:
                continue
            ctx.progress.set_description(f"{robot.name} fig2 {method} n={n}")
            model = make_method(
                method,
                robot,
                noise=0.05,
                quick=cfg.quick,
                positive_inertia=cfg.positive_inertia,
            )
            fit_s, res = evaluate(
                method,
                model,
                X,
                y,
                {"i": (Xt, yt)},
                sigma=sigma,
                warning_counts=ctx.warnings,
            )
            rows.append(_row("fig2", method, n, 0.05, "interpolation", res["i"], fit_s))
            ctx.progress.update()
    # the sensor noise per joint: the dashed lines of Fig. 2
    return rows, {"noise_std_per_joint": sigma.tolist()}


def fig3_noise(ctx):
    """Error vs noise level, interpolation and extrapolation (16x region)."""
    rows = []
    for noise in ctx.cfg.noise_levels:
        for method in ctx.cfg.methods:
            ctx.progress.set_description(
                f"{ctx.robot.name} fig3 {method} noise={noise}"
            )
            m, fit_s, res, _ = ctx.region_fit(method, ctx.cfg.fig3_n_train, noise)
            for region, r in res.items():
                rows.append(_row("fig3", method, m, noise, region, r, fit_s))
            ctx.progress.update()
    return rows, {}


def comparison_table(ctx, fig2_rows):
    """Equal samples (every table size a method can take), noise-free and 5 %
    noise, interpolation and extrapolation; and the samples each method needs
    to reach a target error on the learning curves."""
    rows = []
    for n in ctx.cfg.table_sizes:
        for noise in (0.0, 0.05):
            for method in ctx.cfg.methods:
                ctx.progress.set_description(f"{ctx.robot.name} table {method} n={n}")
                m, fit_s, res, _ = ctx.region_fit(method, n, noise, table=True)
                for region, r in res.items():
                    rows.append(
                        _row("table", method, m, noise, region, r, fit_s, n_requested=n)
                    )
                ctx.progress.update()
    target = 0.01
    need = {}
    for method in ctx.cfg.methods:
        ok = sorted(
            r["n_train"]
            for r in fig2_rows
            if r["method"] == method and r["nmse"] <= target
        )
        need[method] = ok[0] if ok else None
    return rows, {"target_nmse": target, "samples_to_target": need}


def fig5_adaptation(ctx):
    """Sec. IV.B: a batch model without the tool adapts on the figure-eight with
    the 2.5 kg tool; 42 samples alternately train/test; three passes."""
    from sklearn_kbm import KBMInverseDynamics
    from sklearn_kbm.datasets import figure_eight, load_robot, make_inverse_dynamics

    robot, cfg = ctx.robot, ctx.cfg
    n_settings = 2 * len(cfg.mus) + 1
    tool = load_robot(
        robot.name, n_joints=robot.n_joints, payload=dict(mass=2.5, com=[0.2, 0.0, 0.0])
    )
    try:
        _, Xf, yf = figure_eight(tool)
    except (RuntimeError, ValueError) as exc:  # eq. (10) is placed for the PUMA 560
        ctx.progress.update(n_settings)
        return [], {"skipped": f"figure-eight not traceable by {robot.name}: {exc}"}
    Xtr, ytr, Xte, yte = Xf[::2], yf[::2], Xf[1::2], yf[1::2]
    rows = []
    settings = [("kbm-paper-ridge", "nlms", mu) for mu in cfg.mus]
    settings += [("kbm-lagrangian-ridge", "nlms", mu) for mu in cfg.mus]
    settings += [("kbm-lagrangian-ridge", "rls", None)]
    base = {}
    n = robot.n_joints
    p_paper = n * (n + 3) // 2 * 5 ** (n - 1) + 3**n
    # noise-free batch models: 1.3 x the paper's minimum, 400 for the Lagrangian
    for structure, m in {"paper": int(1.3 * p_paper), "lagrangian": 400}.items():
        X, y = make_inverse_dynamics(robot, m, random_state=cfg.seed + 30)
        base[structure] = KBMInverseDynamics(structure=structure, basis="fourier").fit(
            X, y
        )
    for method, rule, mu in settings:
        model = copy.deepcopy(base[method.split("-")[1]])  # the same start for all
        model.set_params(incremental=rule, learning_rate=mu or 0.5, rls_init=10.0)
        curve = [nmse(model.predict(Xte), yte)]
        t0 = time.perf_counter()
        for _ in range(3):
            for i in range(len(Xtr)):
                model.partial_fit(Xtr[i : i + 1], ytr[i : i + 1])
                curve.append(nmse(model.predict(Xte), yte))
        dt = time.perf_counter() - t0
        res = dict(
            nmse=curve[-1],
            rmse_per_joint=np.sqrt(
                np.mean((model.predict(Xte) - yte) ** 2, 0)
            ).tolist(),
        )
        rows.append(
            _row(
                "fig5",
                method,
                len(Xtr),
                0.0,
                "interpolation",
                res,
                dt,
                rule=rule,
                learning_rate=mu,
                curve=curve,
            )
        )
        ctx.progress.update()
    return rows, {}


def uncertainty_path(ctx):
    """Predicted std against the true error along a straight path in joint
    space that starts at the centre of the training region and leaves it
    (``s = 1`` is its edge, ``s = 2`` the edge of the 16x region)."""
    cfg, robot = ctx.cfg, ctx.robot
    n = robot.n_joints
    rng = np.random.default_rng(cfg.seed + 60)
    half = 0.5 * (ctx.train[:, 1] - ctx.train[:, 0])
    direction = rng.choice([-1.0, 1.0], n) * rng.uniform(0.6, 1.0, n)
    direction /= np.max(np.abs(direction))
    s = np.linspace(0.0, 2.0, cfg.path_points)
    Q = ctx.train.mean(1) + s[:, None] * direction * half
    Qd = np.broadcast_to(rng.uniform(-0.5, 0.5, n), Q.shape)
    Qdd = np.broadcast_to(rng.uniform(-1.0, 1.0, n), Q.shape)
    X = np.hstack([Q, Qd, Qdd])
    tau = robot.inverse_dynamics(X)
    out = {"s": s.tolist(), "n_train": {}, "methods": {}}
    n_train = min(
        (ctx.n_for(m, cfg.fig3_n_train) for m in cfg.methods if m.startswith("gpr")),
        default=cfg.fig3_n_train,
    )
    for method in cfg.methods:
        if not (method.startswith("gpr") or method.endswith("-bayesian")):
            continue
        m, _, _, model = ctx.region_fit(method, n_train, 0.05)
        pred, std = model.predict(X, return_std=True)
        out["methods"][method] = dict(
            n_train=m, abs_error=np.abs(pred - tau).tolist(), std=std.tolist()
        )
    ctx.progress.update()
    return [], out


def run_suite(robot, cfg: Config, *, progress=None):
    """Run every experiment on ``robot``.

    The learning curves (Fig. 2), the noise experiment (Fig. 3), the
    comparison table, the adaptation with a tool (Fig. 5), the uncertainty
    along a path and the speed measurements.

    Parameters
    ----------
    robot : Robot
        The robot whose inverse dynamics is learned.
    cfg : Config
        Sizes and settings of the experiments.
    progress : tqdm-like, optional
        Progress bar, advanced by one per fit (``update`` and
        ``set_description``); default a new ``tqdm`` bar, closed at the end.

    Returns
    -------
    results : dict
        ``{"rows": [...], "meta": {...}}``: one dict per scored fit (the
        experiment, method, training size, noise, region, scores and fit
        time, and the robot's name) and the experiments' other outputs, the
        configuration, counts of warnings and the total time in seconds.
    """
    from ._speed import speed

    close = progress is None
    if progress is None:
        from tqdm.auto import tqdm

        n_fits = (
            len(cfg.sizes) * len(cfg.methods)
            + len(cfg.noise_levels) * len(cfg.methods)
            + 2 * len(cfg.mus)
            + 1
            + 2 * len(cfg.table_sizes) * len(cfg.methods)
            + 1
            + 2
        )
        progress = tqdm(total=n_fits, unit="fit")
    ctx = _Context(robot, cfg, progress)
    meta = {"robot": robot.name, "n_joints": robot.n_joints, "config": asdict(cfg)}
    t_start = time.perf_counter()
    rows, meta["fig2"] = fig2_learning_curves(ctx)
    r3, _ = fig3_noise(ctx)
    rt, meta["table"] = comparison_table(ctx, rows)
    r5, meta["fig5"] = fig5_adaptation(ctx)
    _, meta["path"] = uncertainty_path(ctx)
    ctx.fits.clear()
    _, meta["speed"] = speed(robot, cfg, progress)
    rows = rows + r3 + rt + r5
    for r in rows:
        r["robot"] = robot.name
    if close:
        progress.close()
    meta["warnings"] = dict(ctx.warnings)
    meta["total_seconds"] = time.perf_counter() - t_start
    return {"rows": rows, "meta": meta}
