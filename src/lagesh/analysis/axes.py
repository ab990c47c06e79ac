"""Transitional alias of :mod:`lagesh.analysis.sweep` (swept parameters); removed at the end of issue 19."""

from lagesh.analysis.sweep import *  # noqa: F403
from lagesh.analysis.sweep import GridAxis, check_axis, check_sweep_range, every_nth, parse_range

__all__ = ["GridAxis", "check_axis", "check_sweep_range", "every_nth", "parse_range"]
