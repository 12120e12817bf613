"""What every evaluator shares: its construction from arrays, pickling and
copying."""

from __future__ import annotations

from sklearn.utils.validation import check_is_fitted

__all__ = ["Snapshot", "fitted_structure"]


def fitted_structure(model, what: str):
    """The structure object of a fitted KBM ``model``, or a clear error."""
    structure = getattr(type(model), "_structure", None)
    if structure is None:
        raise TypeError(f"{what} needs a fitted KBM model; got {type(model).__name__}.")
    check_is_fitted(model)
    return model._structure


class Snapshot:
    """Evaluators are built from a fitted model; internally from the arrays
    the model maps to (``_build``), which is also how pickling and
    ``copy.deepcopy`` rebuild them, before restoring what they have adapted:
    their buffers are views of one another, which both would copy apart (the
    copy would then compute with buffers that no call fills)."""

    @classmethod
    def _from_arrays(cls, *args, **kwargs):
        """An evaluator built from its arrays (the definition, in tests)."""
        self = cls.__new__(cls)
        self._build(*args, **kwargs)
        return self

    def __getstate__(self):
        return {"arrays": self._init_args(), "state": self._state()}

    def __setstate__(self, saved):
        # "init": the arguments of 0.1.0's constructors, the same arrays
        self._build(**saved.get("arrays", saved.get("init")))
        self._set_state(saved["state"])

    def _state(self):
        return None

    def _set_state(self, state):
        pass
