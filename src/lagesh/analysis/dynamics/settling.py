"""Transitional: the settle rule moved to :mod:`lagesh.analysis.integration.verdict`.

Kept only until every importer (the CLI, the GUI) imports
:class:`~lagesh.analysis.integration.verdict.SettleRule` from there; then
this module is removed.
"""

from lagesh.analysis.integration.verdict import MAX_RUN, STATUSES, SettleRule, judge

__all__ = ["MAX_RUN", "STATUSES", "SettleRule", "judge"]
