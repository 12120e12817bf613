"""Measured joint logs: :class:`JointLog` and its readers (NumPy ``.npz``,
``.csv``, ROS 1 and ROS 2 bags).

A log of a real arm has positions, usually velocities, torques, and no
accelerations; it holds trajectories, not independent samples.
:mod:`._derivatives` turns it into ``X = [q, qd, qdd]``, ``y`` and ``groups``.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["JointLog", "read_joint_log"]


@dataclass
class JointLog:
    """A measured log of a serial arm (checked: shapes, finite values).

    Parameters
    ----------
    t : array-like of shape (n_samples,)
        Time stamps (seconds), increasing within each trajectory.
    q : array-like of shape (n_samples, n_joints)
        Joint angles (radians).
    tau : array-like of shape (n_samples, n_joints)
        Joint torques (N m, joint side).
    qd : array-like of shape (n_samples, n_joints) or None, default=None
        Measured joint velocities (radians per second), if logged.
    trajectory : array-like of shape (n_samples,) or None, default=None
        Trajectory label of each sample; None: one trajectory.

    Attributes
    ----------
    t : ndarray of shape (n_samples,)
        Time stamps (seconds), increasing within each trajectory.
    q : ndarray of shape (n_samples, n_joints)
        Joint angles (radians).
    tau : ndarray of shape (n_samples, n_joints)
        Joint torques (N m).
    qd : ndarray of shape (n_samples, n_joints) or None
        Measured joint velocities (radians per second), if logged.
    trajectory : ndarray of shape (n_samples,)
        Trajectory label of each sample (one trajectory: all zero).
    """

    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    qd: np.ndarray | None = None
    trajectory: np.ndarray = field(default=None)

    def __post_init__(self):
        self.t = np.asarray(self.t, dtype=float).reshape(-1)
        self.q = np.atleast_2d(np.asarray(self.q, dtype=float))
        self.tau = np.atleast_2d(np.asarray(self.tau, dtype=float))
        if self.qd is not None:
            self.qd = np.atleast_2d(np.asarray(self.qd, dtype=float))
        if self.trajectory is None:
            self.trajectory = np.zeros(self.t.size, dtype=int)
        self.trajectory = np.asarray(self.trajectory).reshape(-1)
        m, n = self.q.shape
        for name in ("t", "tau", "qd", "trajectory"):
            a = getattr(self, name)
            if a is not None and a.shape[0] != m:
                raise ValueError(
                    f"the log's {name} has {a.shape[0]} rows and q has {m}: every "
                    "array needs one row per sample."
                )
        for name in ("tau", "qd"):
            a = getattr(self, name)
            if a is not None and a.shape[1] != n:
                raise ValueError(
                    f"the log's {name} has {a.shape[1]} columns and q has {n}: one "
                    "column per joint."
                )
        for name in ("t", "q", "qd", "tau"):
            a = getattr(self, name)
            if a is not None and not np.all(np.isfinite(a)):
                row = int(np.flatnonzero(~np.isfinite(a).reshape(m, -1).all(1))[0])
                raise ValueError(
                    f"the log's {name} has a NaN or infinite value at row {row}: "
                    "drop or repair those samples first."
                )

    @property
    def n_joints(self) -> int:
        """Number of joints (columns of ``q``)."""
        return self.q.shape[1]


def read_joint_log(path, *, topic=None, joint_names=None) -> JointLog:
    """Read a joint log from a NumPy ``.npz`` or ``.csv`` file, or a ROS bag.

    The layout: ``t`` (seconds); ``q``, ``tau`` and optionally ``qd``, one
    column per joint; optionally ``trajectory`` (a label per sample). In a
    ``.npz`` file these are arrays of those names (``q`` of shape
    ``(n_samples, n_joints)``); in a ``.csv`` file a header row names the
    columns ``t``, ``q0 .. q{n-1}``, ``qd0 ..`` (optional), ``tau0 ..`` and
    ``trajectory`` (optional), in any order.

    A ROS 1 bag (``.bag``) or a ROS 2 bag (its folder) is read with the
    pure-Python ``rosbags`` package (``pip install "sklearn_kbm[ros]"``): the
    ``sensor_msgs/JointState`` messages of one topic, their header stamps as
    ``t``, ``position``, ``velocity`` (where logged) and ``effort`` as ``q``,
    ``qd`` and ``tau``, each message's values mapped to the columns by joint
    name (so messages may list the joints in any order); where every header
    stamp is zero, the bag's own time stamps. A bag is one trajectory.

    Parameters
    ----------
    path : str or path-like
        The file (or a ROS 2 bag's folder).
    topic : str or None, default=None
        Bags: the JointState topic; None: the only one (an error if there are
        several, naming them).
    joint_names : sequence of str or None, default=None
        Bags: the joints, in the order of the columns; None: those of the
        first message.

    Returns
    -------
    log : JointLog
        The log, checked (shapes, finite values).
    """
    path = Path(path)
    if path.is_dir() or path.suffix in (".bag", ".db3", ".mcap"):
        return _read_bag(path, topic=topic, joint_names=joint_names)
    if path.suffix == ".npz":
        with np.load(path) as f:
            data = {k: f[k] for k in f.files}
    elif path.suffix == ".csv":
        data = _read_csv(path)
    else:
        raise ValueError(
            f"{path.name}: a joint log is a .npz or a .csv file (see "
            "read_joint_log for the layout)."
        )
    missing = [k for k in ("t", "q", "tau") if k not in data]
    if missing:
        raise ValueError(
            f"{path.name} has no {', '.join(missing)}; a joint log needs t, q and "
            f"tau (and may have qd and trajectory); found {sorted(data)}."
        )
    return JointLog(
        t=data["t"],
        q=data["q"],
        tau=data["tau"],
        qd=data.get("qd"),
        trajectory=data.get("trajectory"),
    )


def _read_csv(path):
    # numpy's C parser into one float array: the memory of the values alone
    # (an hour of a 6-joint arm at 1 kHz is 3.6 million rows)
    with open(path, newline="") as f:
        header = [h.strip() for h in next(csv.reader(f))]
    values = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, dtype=float)
    if values.shape[1] != len(header):
        raise ValueError(
            f"{Path(path).name} has {len(header)} names in its header and "
            f"{values.shape[1]} values per row."
        )
    col = {h: i for i, h in enumerate(header)}
    data = {}
    for key in ("t", "trajectory"):
        if key in col:
            data[key] = values[:, col[key]]
    for key in ("q", "qd", "tau"):
        names = []
        while f"{key}{len(names)}" in col:
            names.append(f"{key}{len(names)}")
        if names:
            data[key] = values[:, [col[h] for h in names]]
    return data


def _read_bag(path, *, topic, joint_names):
    try:
        from rosbags.highlevel import AnyReader
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "reading ROS bags needs rosbags: pip install rosbags "
            '(or "sklearn_kbm[ros]")'
        ) from exc
    with AnyReader([Path(path)]) as reader:
        states = [c for c in reader.connections if c.msgtype.endswith("JointState")]
        topics = sorted({c.topic for c in states})
        if topic is None:
            if len(topics) != 1:
                raise ValueError(
                    f"{Path(path).name} has {len(topics)} JointState topics "
                    f"{topics}; choose one with topic=."
                )
            topic = topics[0]
        chosen = [c for c in states if c.topic == topic]
        if not chosen:
            raise ValueError(
                f"{Path(path).name} has no JointState topic {topic!r}; it has {topics}."
            )
        t, received, q, qd, tau = [], [], [], [], []
        for connection, stamp_ns, raw in reader.messages(connections=chosen):
            msg = reader.deserialize(raw, connection.msgtype)
            names = list(msg.name)
            if joint_names is None:  # the columns: those of the first message
                joint_names = names
            missing = [j for j in joint_names if j not in names]
            if missing:
                raise ValueError(
                    f"a JointState message of {topic!r} has no joint {missing[0]!r} "
                    f"(it has {names})."
                )
            index = [names.index(j) for j in joint_names]
            stamp = msg.header.stamp
            t.append(stamp.sec + 1e-9 * getattr(stamp, "nanosec", 0))
            received.append(1e-9 * stamp_ns)
            q.append(np.asarray(msg.position)[index])
            tau.append(np.asarray(msg.effort)[index])
            vel = np.asarray(msg.velocity)
            qd.append(vel[index] if vel.size else None)
    if not t:
        raise ValueError(f"{Path(path).name}: no JointState message on {topic!r}.")
    velocities = None if any(v is None for v in qd) else np.array(qd)
    if not any(t):  # drivers that leave the header unstamped: the bag's times
        t = received
    return JointLog(t=np.array(t), q=np.array(q), tau=np.array(tau), qd=velocities)
