"""The conventions of joint arrays shared by the inverse-dynamics models: the
columns ``[q, qd, qdd]`` of ``X`` and the names of the torque terms."""

from __future__ import annotations

__all__ = ["ID_TERMS", "check_terms", "split_joint_columns"]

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
