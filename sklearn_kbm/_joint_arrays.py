"""The conventions of joint arrays shared by the inverse-dynamics models: the
columns ``[q, qd, qdd]`` of ``X``, the names of the torque terms, and the one
rule for the weights of each joint's torque rows."""

from __future__ import annotations

import numpy as np

__all__ = ["ID_TERMS", "check_terms", "range_weights", "split_joint_columns"]

ID_TERMS = ("inertia", "coriolis", "gravity", "viscous", "coulomb", "stribeck")


def split_joint_columns(X, n_joints=None, *, what="X"):
    """Split ``X = [q, qd, qdd]`` into its three blocks, checking the column count."""
    c = X.shape[1]
    if c % 3 or c == 0 or (n_joints is not None and c != 3 * n_joints):
        expected = "3*n_joints" if n_joints is None else f"3*n_joints = {3 * n_joints}"
        raise ValueError(
            f"{what} has {c} columns; inverse dynamics needs {expected} columns "
            f"[q, qd, qdd]."
        )
    n = c // 3
    return X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]


def check_terms(terms, allowed=ID_TERMS):
    """``terms`` (a name or names) as a tuple in the canonical order of
    ``allowed``, or a clear error."""
    if isinstance(terms, str):
        terms = (terms,)
    terms = tuple(terms)
    bad = [t for t in terms if t not in allowed]
    if bad or not terms or len(set(terms)) != len(terms):
        raise ValueError(
            f"terms must be a non-empty subset of {allowed} without repeats; got {terms!r}."
        )
    return tuple(t for t in allowed if t in terms)  # canonical order


def range_weights(y_min, y_max) -> np.ndarray:
    """The weight of each joint's torque rows from the torques' range: ``1 /
    (max - min)``, scaled so that the joint of the largest range keeps weight
    1; a joint whose torque never changes (range 0) keeps weight 1 too.

    Every torque model weighs its rows by this rule (``output_weights="auto"``
    of the KBM models, the factored chain, the rigid-body identification), so
    that each joint counts by its relative error, not by its torque's size.

    Parameters
    ----------
    y_min, y_max : array-like of shape (n_joints,)
        Column-wise minimum and maximum of the torques.

    Returns
    -------
    w : ndarray of shape (n_joints,)
        Positive weights, the largest range's 1.
    """
    span = np.asarray(y_max, dtype=float) - np.asarray(y_min, dtype=float)
    ok = span > 0
    ref = span[ok].max() if ok.any() else 1.0
    return np.where(ok, ref / np.where(ok, span, 1.0), 1.0)
