"""Transitional alias of :mod:`lagesh.gui.tabs.sweep_fields` (the swept-parameter fields);
removed once the Stable Region and Controller tabs import that module (issue 19)."""

from lagesh.gui.tabs.sweep_fields import *
from lagesh.gui.tabs.sweep_fields import (
    THESIS_RANGES,
    ChosenAxis,
    choice_label,
    default_range,
    grid_axis,
    points_spec,
    range_spec,
)

__all__ = ["THESIS_RANGES", "ChosenAxis", "choice_label", "default_range", "grid_axis",
           "points_spec", "range_spec"]
