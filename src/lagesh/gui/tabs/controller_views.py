"""What a controller tab shows of a design or a comparison: its views, tables and words.

The views — Start, Roots, Moment — are entries of :data:`CONTROLLER_VIEWS`,
each a button drawing the shared result with a :mod:`lagesh.plotting`
function and exporting its data; a new view is a new entry. A comparison
(:mod:`lagesh.app.compare`) is drawn by :func:`draw_comparison`, its figures of
merit tabulated by :func:`fill_merit_table` and summed up by
:func:`comparison_summary`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray
from PySide6.QtWidgets import QTableWidget, QTableWidgetItem

from lagesh.analysis.control.merit import ControllerComparison, FiguresOfMerit
from lagesh.analysis.control.response import ControlledResponse
from lagesh.analysis.control.settings import MARKET_MOMENT
from lagesh.gui.tabs.controller_types import CONTROLLER_BY_KEY, design_gains_text, poles_text
from lagesh.gui.tabs.tables import fit_columns
from lagesh.plotting.control import (
    draw_actuator_moment,
    draw_comparison_moments,
    draw_comparison_responses,
    draw_controlled_response,
    draw_moment,
    draw_poles,
    merit_rows,
)

Columns = tuple[list[str], list[NDArray[Any]]]


def _pad(values: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """``values`` extended with NaN to length ``n`` (an open loop that diverged stops early)."""
    out = np.full(n, np.nan)
    out[: min(n, values.size)] = values[:n]
    return out


def _start_columns(resp: ControlledResponse) -> Columns:
    cl, ol = resp.closed_loop, resp.open_loop
    n = cl.t.size
    return (["t", "psi_without_controller", "psi_with_controller", "M"],
            [cl.t, _pad(ol.state("psi"), n), _pad(cl.state("psi"), n), _pad(resp.moment, n)])


def _roots_columns(resp: ControlledResponse) -> Columns:
    d = resp.design
    poles = np.concatenate([d.open_loop_poles, d.closed_loop_poles])
    closed = np.r_[np.zeros(d.open_loop_poles.size, int), np.ones(d.closed_loop_poles.size, int)]
    return ["closed_loop", "re", "im"], [closed, poles.real, poles.imag]


def _moment_columns(resp: ControlledResponse) -> Columns:
    return ["t", "M_commanded", "M"], [resp.closed_loop.t, resp.commanded_moment, resp.moment]


def _draw_moment(fig: Figure, resp: ControlledResponse) -> None:
    ax = fig.add_subplot()
    if resp.actuator.limited:
        draw_actuator_moment(ax, resp)  # commanded vs delivered, the limits, reached or not
    else:
        draw_moment(ax, resp, MARKET_MOMENT)  # the market's actuator for reference


@dataclass(frozen=True)
class ControllerView:
    """One button of a controller tab: how it draws the result and exports its data."""

    key: str
    button: str
    tooltip: str
    draw: Callable[[Figure, ControlledResponse], None]
    columns: Callable[[ControlledResponse], Columns]


CONTROLLER_VIEWS: tuple[ControllerView, ...] = (
    ControllerView("start", "Start", "ψ(t) from ψ0 without and with the controller, on one plot",
                   lambda fig, r: draw_controlled_response(fig.add_subplot(), r), _start_columns),
    ControllerView("roots", "Roots", "Open-loop (×) and closed-loop (○) poles on the complex plane",
                   lambda fig, r: draw_poles(fig.add_subplot(), r.design), _roots_columns),
    ControllerView("moment", "Moment",
                   "Actuator moment M(t) with its peak marked: delivered and commanded with the "
                   f"limits when the actuator is limited, else against the ±{MARKET_MOMENT:.0f} Nm "
                   "that actuators on the market deliver",
                   _draw_moment, _moment_columns),
)
VIEW_BY_KEY = {v.key: v for v in CONTROLLER_VIEWS}


def compare_columns(cmp: ControllerComparison) -> Columns:
    ol = cmp.open_loop
    n = cmp.responses[0].closed_loop.t.size
    header = ["t", "psi_without_controller"]
    cols: list[NDArray[Any]] = [cmp.responses[0].closed_loop.t, _pad(ol.state("psi"), n)]
    for resp in cmp.responses:
        header += [f"psi_{resp.design.kind}", f"M_{resp.design.kind}"]
        cols += [_pad(resp.closed_loop.state("psi"), n), _pad(resp.moment, n)]
    return header, cols


def draw_comparison(fig: Figure, cmp: ControllerComparison) -> None:
    top, bottom = fig.subplots(2, 1, sharex=True)
    draw_comparison_responses(top, cmp)
    draw_comparison_moments(bottom, cmp)
    top.set_xlabel("")


def _seconds(v: float) -> str:
    return "not within the run" if not np.isfinite(v) else f"{v:.3f} s"


def merit_text(m: FiguresOfMerit) -> str:
    """Figures of merit of one design, for the summary."""
    zeta = ("no oscillating yaw mode" if not np.isfinite(m.damping_ratio) else
            f"yaw (shimmy) mode {m.shimmy_frequency:.1f} Hz with damping ratio {m.damping_ratio:.3f}")
    if m.least_damped_mode and m.least_damped_mode != "yaw":
        zeta += (f" (least damped: {m.least_damped_mode} mode, ζ = {m.least_damped_ratio:.3f} at "
                 f"{m.least_damped_frequency:.1f} Hz)")
    text = (f"settling time (2 % of ψ0) <b>{_seconds(m.settling_time)}</b>; {zeta}; peak moment "
            f"<b>{m.peak_moment:.0f} Nm</b> at {1000 * m.peak_time:.1f} ms")
    if m.moment_limit is not None:
        text += (f"; moment limit ±{m.moment_limit:.0f} Nm "
                 + ("<b>reached</b>" if m.limit_reached else "not reached"))
    if m.rate_limit is not None:
        text += (f"; rate limit {m.rate_limit:.3g} Nm/s "
                 + ("<b>reached</b>" if m.rate_limit_reached else "not reached"))
    colour = "#1b5e20" if m.converged else "#b71c1c"
    verdict = "converges" if m.converged else "does NOT converge"
    return text + f"; the response <span style='color:{colour}'><b>{verdict}</b></span>"


def design_summary(resp: ControlledResponse, merit: FiguresOfMerit) -> str:
    """The summary of one design's view: loops, the run's figures of merit, the peak."""
    d = resp.design
    ol = "stable" if d.open_loop_stable else "unstable"
    cl_colour = "#1b5e20" if d.closed_loop_stable else "#b71c1c"
    cl = "stable" if d.closed_loop_stable else "UNSTABLE"
    within = "within" if resp.peak_moment <= MARKET_MOMENT else "ABOVE"
    plant = "nonlinear" if resp.closed_loop.nonlinear else "linear"
    return (
        f"<b>{d.model.title}, {d.label}:</b> open loop {ol} "
        f"(largest real part {d.open_loop_poles.real.max():+.4g} 1/s), closed loop "
        f"<span style='color:{cl_colour}'><b>{cl}</b></span> "
        f"(largest real part {d.closed_loop_poles.real.max():+.4g} 1/s). "
        f"{plant.capitalize()} run: {merit_text(merit)}. The peak is {within} the "
        f"{MARKET_MOMENT:.0f} Nm that actuators on the market deliver."
        + (f" Poles placed at {poles_text(d.closed_loop_poles)} 1/s." if d.kind == "place" else "")
    )


def design_gain_text(resp: ControlledResponse) -> str:
    """The gain line of one design's view."""
    d = resp.design
    if d.kind == "pid":
        return f"<b>PID gains</b> (M = −(kp·ψ + ki·∫ψ dt + kd·ψ̇_f)) — {design_gains_text(d)}"
    return f"<b>Gain K</b> (M = −K·x) — {design_gains_text(d)}"


def comparison_summary(cmp: ControllerComparison) -> str:
    """The summary of a comparison: each type's settling and peak, the best, the left out."""
    best = min(cmp.merits, key=lambda m: (not m.converged, m.peak_moment))
    return (
        f"<b>{cmp.model.title}, controllers compared</b> at this point, same start and "
        f"actuator: " + "; ".join(
            f"{m.label} settles in {_seconds(m.settling_time)}, peak {m.peak_moment:.0f} Nm"
            + ("" if m.converged else " (does NOT converge)") for m in cmp.merits)
        + f". Smallest peak moment among those that converge: <b>{best.label}</b>."
        + "".join(f" <b>{CONTROLLER_BY_KEY[k].label} is left out:</b> {why}."
                  for k, why in cmp.refused.items())
    )


def fill_merit_table(t: QTableWidget, cmp: ControllerComparison) -> None:
    """Show the figures of merit of ``cmp`` in ``t``, one line per design, fitted."""
    heads, rows = merit_rows(cmp)
    t.clear()
    t.setColumnCount(len(heads))
    t.setRowCount(len(rows))
    t.setHorizontalHeaderLabels(heads)
    for i, row in enumerate(rows):
        for j, text in enumerate(row):
            item = QTableWidgetItem(text)
            item.setToolTip(f"{heads[j]}: {text}")
            t.setItem(i, j, item)
    t.show()
    t.resizeRowsToContents()
    fit_columns(t)
    height = t.horizontalHeader().sizeHint().height() + t.verticalHeader().length()
    t.setFixedHeight(height + 2 * t.frameWidth())
