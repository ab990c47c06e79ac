"""Transitional: the batched integrator moved to :mod:`lagesh.analysis.integration.batched`.

Kept only until every importer (``lagesh.plotting.amplitude``) imports from
:mod:`lagesh.analysis.integration`; then this module is removed.
"""

from lagesh.analysis.integration.batched import BatchedCycles, PointSet
from lagesh.analysis.integration.verdict import (
    DECAYED,
    DIVERGED,
    LIMIT_CYCLE,
    NO_EQUILIBRIUM,
    NOT_SETTLED,
    VERDICTS,
)

BATCH_STATUSES = VERDICTS

__all__ = ["BATCH_STATUSES", "DECAYED", "DIVERGED", "LIMIT_CYCLE", "NOT_SETTLED", "NO_EQUILIBRIUM",
           "BatchedCycles", "PointSet"]
