"""Pickling and copying of the evaluators."""

from __future__ import annotations

__all__ = ["Snapshot"]


class Snapshot:
    """Pickling and ``copy.deepcopy`` rebuild the evaluator from its
    arguments, then restore what it has adapted: its buffers are views of one
    another, which both would copy apart (the copy would then compute with
    buffers that no call fills)."""

    def __getstate__(self):
        return {"init": self._init_args(), "state": self._state()}

    def __setstate__(self, saved):
        type(self).__init__(self, **saved["init"])
        self._set_state(saved["state"])

    def _state(self):
        return None

    def _set_state(self, state):
        pass
