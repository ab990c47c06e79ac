"""Plotting functions shared by the GUI and the CLI's ``--png``.

Each function draws a core result onto matplotlib Axes (or into a Figure it
is given) and never touches pyplot, so the GUI embeds exactly the figure the
CLI saves.
"""

from __future__ import annotations

from lagesh.plotting.beyond import (
    draw_bifurcation,
    draw_boundaries,
    draw_limit_cycle,
    draw_study,
)
from lagesh.plotting.controllers import (
    draw_actuator_moment,
    draw_comparison_figure,
    draw_comparison_moments,
    draw_comparison_responses,
    draw_controller_figure,
    draw_envelope,
    draw_merit_table,
    merit_rows,
)
from lagesh.plotting.thesis import (
    FIGURE_FORMATS,
    axis_label,
    draw_controlled_response,
    draw_moment,
    draw_poles,
    draw_stability_map,
    draw_time_history,
    fixed_caption,
    new_figure,
    save_figure,
)

__all__ = [
    "FIGURE_FORMATS", "axis_label", "draw_actuator_moment", "draw_bifurcation", "draw_boundaries",
    "draw_comparison_figure", "draw_comparison_moments", "draw_comparison_responses",
    "draw_controlled_response", "draw_controller_figure", "draw_envelope", "draw_limit_cycle",
    "draw_merit_table",
    "draw_moment", "draw_poles", "draw_stability_map", "draw_study", "draw_time_history",
    "fixed_caption", "merit_rows", "new_figure", "save_figure",
]
