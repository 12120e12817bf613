"""Argument conversions and output helpers shared by ``kbm-bench``'s modes."""

from __future__ import annotations

import argparse

import numpy as np

__all__ = ["jsonable", "load_spec", "velocity_delay"]


def jsonable(o):
    """``o`` with numpy values as plain Python ones and non-finite floats as
    None, for ``json.dumps``."""
    if isinstance(o, dict):
        return {str(k): jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return jsonable(o.tolist())
    if isinstance(o, (np.floating, np.integer)):
        return jsonable(o.item())
    if isinstance(o, float) and not np.isfinite(o):
        return None
    return o


def load_spec(spec, default_joints, parser):
    """``load_robot`` of ``NAME`` or ``NAME:K`` (``K`` an integer or "all")."""
    from sklearn_kbm.datasets import load_robot

    name, _, k = spec.partition(":")
    k = (k or str(default_joints)).strip()
    if k == "all":
        return load_robot(name)
    if not k.isdigit():
        parser.error(f"{spec!r}: the joint count must be an integer or 'all'")
    return load_robot(name, n_joints=int(k))


def velocity_delay(text: str):
    """``--velocity-delay``: seconds, or ``"auto"``.

    Parameters
    ----------
    text : str
        The argument.

    Returns
    -------
    delay : float or str
        Seconds, or ``"auto"``.
    """
    if text == "auto":
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"a number of seconds or 'auto', not {text!r}"
        ) from None
