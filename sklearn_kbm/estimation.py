"""The array algorithms of the estimation modes, for designs of your own.

The estimators choose and run them (``estimation=``, ``partial_fit``); these
are the same functions on arrays: evidence maximisation with one prior
precision per group of columns from normal equations, and the incremental
NLMS and RLS steps.
"""

from ._estimation.evidence import evidence_maximisation
from ._estimation.incremental import nlms_update, rls_init_matrix, rls_update

__all__ = ["evidence_maximisation", "nlms_update", "rls_init_matrix", "rls_update"]
