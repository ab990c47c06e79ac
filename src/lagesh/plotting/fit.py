"""A fit to test data: measured against fitted per record, and the modal points on the fitted
model's modes along V.

:func:`draw_fit` lays the panels out in a Figure (the CLI's ``--png``, the Test data
tab): one panel per record and signal, top to bottom (measured dots, the fitted model's
curve, the residual rms), then — with modal points — the fitted modes' frequency and
damping ratio against V (:func:`lagesh.plotting.modes.draw_frequency` and
:func:`~lagesh.plotting.modes.draw_damping`) with the measured points on them, each in
the colour of the mode it was matched to.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import NDArray

from lagesh.analysis.fit.data import ModalPoint, Record
from lagesh.analysis.fit.estimate import FitResult
from lagesh.analysis.stability.mode_tracks import ModeSweep
from lagesh.plotting.figures import (
    OPEN_COLOR,
    STATE_LABELS,
    legend_columns,
    set_suptitle,
    set_title,
)
from lagesh.plotting.modes import draw_damping, draw_frequency, mode_color
from lagesh.plotting.plot import Plot, drawn

Array = NDArray[np.float64]

MEASURED_COLOR = "k"
FITTED_COLOR = OPEN_COLOR
#: States that are angles (a second axis in degrees beside the radians), with their symbols.
ANGLE_STATES = {"psi": "ψ", "delta": "δ", "beta": "β"}
#: Units of the states by name (for the residuals; the models do not declare them).
STATE_UNITS = {"psi": "rad", "dpsi": "rad/s", "delta": "rad", "ddelta": "rad/s",
               "beta": "rad", "dbeta": "rad/s", "y1": "m"}
#: A record with more samples than this is drawn as a thinned cloud of dots.
MAX_DOTS = 1500
#: Height of one record panel and of the modal row (inches).
PANEL_HEIGHT, MODAL_HEIGHT = 2.1, 3.4
FIGURE_WIDTH = 10.0


def state_label(name: str) -> str:
    """``"yaw angle ψ (rad)"`` for a known state, else the name and its unit if known."""
    if name in STATE_LABELS:
        return STATE_LABELS[name]
    unit = STATE_UNITS.get(name)
    return f"{name} ({unit})" if unit else name


def state_unit(name: str) -> str:
    return STATE_UNITS.get(name, "")


def fit_figure_size(result: FitResult) -> tuple[float, float]:
    """Width and height (inches) of the figure :func:`draw_fit` fills for ``result``."""
    panels = sum(len(r.columns) for r in result.request.records)
    modal = 1 if result.request.modal else 0
    return FIGURE_WIDTH, 1.0 + PANEL_HEIGHT * panels + MODAL_HEIGHT * modal


def operating_point(record: Record, result: FitResult) -> str:
    """``"V = 30 m/s, Fz = 60000 N"``."""
    m = result.request.model
    return ", ".join(f"{k} = {v:g} {m.spec(k).unit}".rstrip() for k, v in record.at.items())


def draw_record(ax: Axes, record: Record, signal: str, fitted: Array | None,
                where: str = "", rms: float = math.nan) -> Plot:
    """One record's measured ``signal`` (dots) and the fitted model's (a line) against t;
    an angle gets a second axis in degrees."""
    t = record.t
    y = np.asarray(record.columns[signal], dtype=float)
    step = max(1, math.ceil(t.size / MAX_DOTS))
    if fitted is not None:
        ax.plot(t, fitted, lw=1.2, color=FITTED_COLOR, alpha=0.85, label="fitted model")
    ax.plot(t[::step], y[::step], ".", ms=2.0, color=MEASURED_COLOR, zorder=3,
            label="measured")
    ax.set_xlim(float(t[0]), float(t[-1]))
    ax.set_ylabel(state_label(signal), fontsize=8)
    if signal in ANGLE_STATES:
        sec = ax.secondary_yaxis("right", functions=(np.degrees, np.radians))
        sec.set_ylabel(f"{ANGLE_STATES[signal]} (°)", fontsize=8)
    ax.grid(True, alpha=0.3)
    title = f"{record.name}" + (f" — {where}" if where else "")
    if math.isfinite(rms):
        unit = state_unit(signal)
        title += f"; residual rms {rms:.3g}{' ' + unit if unit else ''}"
        if signal in ANGLE_STATES:
            title += f" ({math.degrees(rms):.3g}°)"
    set_title(ax, title, fontsize=9)
    return drawn([ax])


def draw_modal(frequency_ax: Axes, damping_ax: Axes, sweep: ModeSweep,
               points: Sequence[ModalPoint], tracks: Sequence[str | None]) -> Plot:
    """The fitted modes' frequency and damping ratio along V with the measured ``points``
    (``tracks``: the name of the mode each was matched to; hollow black: none)."""
    draw_frequency(frequency_ax, sweep)
    draw_damping(damping_ax, sweep, legend=False)
    names = [t.name for t in sweep.tracks]
    for ax in (frequency_ax, damping_ax):
        for line in ax.lines:
            if line.get_label() in names:
                line.set_label(f"fitted {line.get_label()} mode")
    for ax, value in ((frequency_ax, "frequency_hz"), (damping_ax, "damping_ratio")):
        for name in dict.fromkeys(tracks):
            mine = [p for p, t in zip(points, tracks) if t == name]
            color = mode_color(sweep, sweep.tracks[names.index(name)]) if name in names else "k"
            ax.plot([p.V for p in mine], [getattr(p, value) for p in mine], "o", ms=5,
                    mfc="none" if name is None else color, mec="k", mew=0.8, zorder=7,
                    label=f"measured ({name or 'no mode'})")
    lo = min([sweep.values[0]] + [p.V for p in points])
    hi = max([sweep.values[-1]] + [p.V for p in points])
    for ax in (frequency_ax, damping_ax):
        ax.set_xlim(lo, hi)
    frequency_ax.set_ylabel("frequency (Hz)", fontsize=8)
    set_title(frequency_ax, "measured modes (dots) on the fitted modes: frequency", fontsize=9)
    set_title(damping_ax, "damping ratio ζ (linear within ±0.02, log beyond)", fontsize=9)
    damping_ax.set_xlabel(frequency_ax.get_xlabel())
    return drawn([frequency_ax, damping_ax])


def draw_fit(fig: Figure, result: FitResult,
             fitted: Mapping[str, Mapping[str, Array]],
             sweep: ModeSweep | None = None,
             tracks: Sequence[str | None] = ()) -> Plot:
    """Every record's signals measured and fitted (one panel each, top to bottom), then the
    modal row (frequency, damping) if ``sweep`` is given.

    Parameters
    ----------
    fig
        The figure to fill (size it with :func:`fit_figure_size`).
    result
        The fit.
    fitted
        Per record name, the fitted model's signals on the record's times.
    sweep, tracks
        The fitted model's modes along V and, per modal point of the request, the name of
        the mode it is matched to.

    Returns
    -------
    Plot
        Axes: the record panels in order, then frequency and damping.
    """
    req = result.request
    panels = [(r, s) for r in req.records for s in r.columns]
    modal = sweep is not None and bool(req.modal)
    rows = len(panels) + (1 if modal else 0)
    ratios = [PANEL_HEIGHT] * len(panels) + ([MODAL_HEIGHT] if modal else [])
    grid = fig.add_gridspec(max(rows, 1), 2, height_ratios=ratios or [1.0])
    axes: list[Axes] = []
    first_time: Axes | None = None
    for i, (rec, signal) in enumerate(panels):
        ax = fig.add_subplot(grid[i, :], sharex=None)
        first_time = first_time or ax
        curve = fitted.get(rec.name, {}).get(signal)
        draw_record(ax, rec, signal, curve, operating_point(rec, result),
                    _rms(rec, signal, curve))
        axes.append(ax)
    if panels:
        axes[-1].set_xlabel("time t (s)")
    if modal:
        assert sweep is not None
        f_ax = fig.add_subplot(grid[rows - 1, 0])
        z_ax = fig.add_subplot(grid[rows - 1, 1])
        draw_modal(f_ax, z_ax, sweep, req.modal, list(tracks) or [None] * len(req.modal))
        axes += [f_ax, z_ax]
    state = "converged" if result.converged else "NOT converged"
    estimates = "; ".join(f"{n} = {e.value:.4g} ± {e.std_error:.2g}" if math.isfinite(e.std_error)
                          else f"{n} = {e.value:.4g} (not identifiable)"
                          for n, e in result.parameters.items())
    set_suptitle(fig, f"{req.model.title} — fit of {', '.join(req.free)} ({state})\n"
                      f"{estimates}", fontsize=9)
    handles: dict[str, object] = {}
    for ax in axes:
        for h, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, h)
    if handles:
        ncols = legend_columns(list(handles), 8, 0.96 * fig.get_figwidth() * 72, handle=2.0,
                               spacing=2.0)
        fig.legend(list(handles.values()), list(handles), loc="outside lower center",
                   ncols=ncols, fontsize=8, frameon=False)
    return drawn(axes)


def _rms(record: Record, signal: str, curve: Array | None) -> float:
    if curve is None:
        return math.nan
    r = np.asarray(record.columns[signal], dtype=float) - np.asarray(curve, dtype=float)
    return float(np.sqrt(np.mean(r ** 2)))
