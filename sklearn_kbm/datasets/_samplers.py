"""Random samples of forward kinematics and inverse dynamics, with the paper's noise."""

from __future__ import annotations

import numpy as np
from sklearn.utils import check_random_state

__all__ = [
    "sample_ranges",
    "make_inverse_dynamics",
    "make_forward_kinematics",
    "paper_regions",
    "add_paper_noise",
]


def sample_ranges(spec, n_joints: int, *, robot=None, what="range") -> np.ndarray:
    """Normalise a range specification to an ``(n_joints, 2)`` array of ``[low, high]``.

    Parameters
    ----------
    spec : float, (low, high), array-like of shape (n_joints, 2) or "limits"
        A scalar half-width ``h > 0`` (``[-h, h]`` for every joint), a
        ``(low, high)`` pair for every joint, one pair per joint, or
        ``"limits"`` (the robot's joint limits, ``[-pi, pi]`` for a joint
        without limits).
    n_joints : int
        Number of joints (rows of the result).
    robot : Robot, optional
        The robot whose limits ``"limits"`` means; required for it.
    what : str, default="range"
        Name of the range in error messages (e.g. ``"q_range"``).

    Returns
    -------
    ranges : ndarray of shape (n_joints, 2)
        ``[low, high]`` of each joint, finite with ``low <= high``.

    Raises
    ------
    ValueError
        If ``spec`` is not one of these forms, a half-width is not positive,
        or a range is not finite with ``low <= high``.
    """
    if isinstance(spec, str):
        if spec != "limits" or robot is None:
            raise ValueError(
                f"{what} must be a number, a (low, high) pair, one pair "
                f"per joint or 'limits'; got {spec!r}."
            )
        r = np.c_[robot.lower, robot.upper]
        r = np.where(np.isfinite(r), r, np.array([-np.pi, np.pi]))
    else:
        r = np.asarray(spec, dtype=float)
        if r.ndim == 0:
            if not r > 0:
                raise ValueError(f"{what} half-width must be > 0; got {float(r)}.")
            r = np.tile([-float(r), float(r)], (n_joints, 1))
        elif r.shape == (2,):
            r = np.tile(r, (n_joints, 1))
        elif r.shape != (n_joints, 2):
            raise ValueError(
                f"{what} must be a scalar half-width, a (low, high) pair or "
                f"{n_joints} pairs; got shape {r.shape}."
            )
    if not np.all(np.isfinite(r)) or np.any(r[:, 1] < r[:, 0]):
        raise ValueError(
            f"{what} needs finite low <= high for every joint; got {r.tolist()}."
        )
    return r


def add_paper_noise(y, noise: float, rng) -> np.ndarray:
    """Gaussian noise of standard deviation ``noise * (max - min)`` of each column
    of ``y`` (the paper's Sec. IV.A).

    Parameters
    ----------
    y : ndarray of shape (n_samples, n_outputs)
        Noise-free targets.
    noise : float
        The relative level (0.05: 5 % of each column's range).
    rng : numpy.random.Generator
        The noise's source.

    Returns
    -------
    y_noisy : ndarray of shape (n_samples, n_outputs)
        ``y`` plus the noise (``y`` itself when ``noise`` is 0).

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_kbm.datasets import add_paper_noise
    >>> y = np.array([[0.0], [10.0]])
    >>> noisy = add_paper_noise(y, 0.05, np.random.default_rng(0))
    >>> bool(np.all(np.abs(noisy - y) < 5 * 0.5))
    True
    """
    if noise < 0:
        raise ValueError(f"noise must be >= 0; got {noise}.")
    if noise == 0:
        return y
    span = y.max(axis=0) - y.min(axis=0)
    return y + rng.normal(size=y.shape) * (noise * span)


def _uniform(rng, ranges, m):
    return rng.uniform(ranges[:, 0], ranges[:, 1], size=(m, ranges.shape[0]))


def make_inverse_dynamics(
    robot,
    n_samples: int,
    *,
    q_range=np.pi,
    qd_range=1.0,
    qdd_range=2.0,
    noise: float = 0.0,
    random_state=None,
):
    """Uniform random ``[q, qd, qdd]`` and the robot's torques.

    Parameters
    ----------
    robot : Robot
        The arm whose torques are computed (Pinocchio's RNEA plus its
        friction).
    n_samples : int
        Number of samples drawn.
    q_range, qd_range, qdd_range : float, (low, high), (n, 2) array or "limits"
        Sampling ranges (rad, rad/s, rad/s^2); a scalar is a half-width.
    noise : float, default=0.0
        Relative noise on the torques only: standard deviation ``noise`` times
        the value range of each torque over the generated set.
    random_state : int, RandomState instance or None, default=None
        Seed of the samples and the noise.

    Returns
    -------
    X : ndarray of shape (n_samples, 3 n)
        Columns ``[q, qd, qdd]``.
    y : ndarray of shape (n_samples, n)
        Joint torques.

    Examples
    --------
    >>> from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
    >>> X, y = make_inverse_dynamics(load_robot("puma560", n_joints=4), 10, random_state=0)
    >>> X.shape, y.shape
    ((10, 12), (10, 4))
    """
    n = robot.n_joints
    if int(n_samples) < 1:
        raise ValueError(f"n_samples must be >= 1; got {n_samples}.")
    rng = check_random_state(random_state)
    qr = sample_ranges(q_range, n, robot=robot, what="q_range")
    vr = sample_ranges(qd_range, n, what="qd_range")
    ar = sample_ranges(qdd_range, n, what="qdd_range")
    m = int(n_samples)
    X = np.hstack([_uniform(rng, qr, m), _uniform(rng, vr, m), _uniform(rng, ar, m)])
    y = robot.inverse_dynamics(X)
    return X, add_paper_noise(y, noise, rng)


def make_forward_kinematics(
    robot,
    n_samples: int,
    *,
    q_range=np.pi,
    frame=None,
    rotation: bool = False,
    noise: float = 0.0,
    random_state=None,
):
    """Uniform random joint angles and the position of a frame.

    Parameters
    ----------
    robot : Robot
        The robot whose forward kinematics labels the samples.
    n_samples : int
        Number of samples, at least 1.
    q_range : float, (low, high), (n, 2) array or "limits", default=pi
        Sampling range of the joint angles (radians); a scalar is a
        half-width, ``"limits"`` the robot's joint limits (see
        :func:`sample_ranges`).
    frame : str, optional
        Frame whose position is returned; default the robot's end frame.
    rotation : bool, default=False
        Also return the frame's rotation matrix (9 more columns).
    noise : float, default=0.0
        Relative noise on the outputs only: standard deviation ``noise``
        times the value range of each output column over the generated set.
    random_state : int, RandomState instance or None, default=None
        Seed of the samples and the noise.

    Returns
    -------
    Q : ndarray of shape (n_samples, n)
        Joint angles (radians).
    P : ndarray of shape (n_samples, 3) or (n_samples, 12)
        World position (metres), followed by the 9 rotation entries
        (row-major) if ``rotation``.
    """
    n = robot.n_joints
    if int(n_samples) < 1:
        raise ValueError(f"n_samples must be >= 1; got {n_samples}.")
    rng = check_random_state(random_state)
    Q = _uniform(
        rng, sample_ranges(q_range, n, robot=robot, what="q_range"), int(n_samples)
    )
    if rotation:
        P, R = robot.forward_kinematics(Q, frame, rotation=True)
        P = np.hstack([P, R.reshape(len(Q), 9)])
    else:
        P = robot.forward_kinematics(Q, frame)
    return Q, add_paper_noise(P, noise, rng)


def paper_regions(
    n_joints: int, *, half_width=np.pi / 4, center=0.0, volume_factor=16.0
):
    """Training and test joint ranges of the paper's Sec. IV.A.2.

    The interpolation region is ``center +- half_width`` for each joint; the
    extrapolation region has the same centre and ``volume_factor`` times its
    volume (each range scaled by ``volume_factor ** (1 / n_joints)``: doubled
    for 4 joints).

    Parameters
    ----------
    n_joints : int
        Number of joints.
    half_width : float or array-like of shape (n_joints,), default=pi/4
        Half-width (radians) of each joint's interpolation range.
    center : float or array-like of shape (n_joints,), default=0.0
        Centre (radians) of each joint's ranges.
    volume_factor : float, default=16.0
        Volume of the extrapolation region over that of the interpolation
        region.

    Returns
    -------
    train, test : ndarray of shape (n_joints, 2)
        ``[low, high]`` (radians) of each joint in the interpolation and the
        extrapolation region.

    Examples
    --------
    >>> import numpy as np
    >>> train, test = paper_regions(4)
    >>> np.degrees(train[0]).round(), np.degrees(test[0]).round()
    (array([-45.,  45.]), array([-90.,  90.]))
    """
    c = np.broadcast_to(np.asarray(center, dtype=float), (n_joints,))
    h = np.broadcast_to(np.asarray(half_width, dtype=float), (n_joints,))
    k = float(volume_factor) ** (1.0 / n_joints)
    return np.c_[c - h, c + h], np.c_[c - k * h, c + k * h]
