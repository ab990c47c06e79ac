"""Control: a controller's response, poles and moment, actuator limits, comparison, envelope.

Each panel draws on one Axes; :func:`draw_controller_figure` and
:func:`draw_comparison_figure` stack them into the ``--png`` figures of ``lagesh
lqr`` (``place``, ``pid``) and ``lagesh compare``. The envelope map updates in
place while a parameter moves (:func:`show_envelope_preview`).
"""

from __future__ import annotations

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from lagesh.analysis.control.designs import ControlledResponse, ControllerDesign
from lagesh.analysis.control.envelope import (
    DESTABILISED,
    REGION_LABELS,
    STABILISED,
    STABLE_BOTH,
    UNSTABLE_BOTH,
    EnvelopeMap,
)
from lagesh.analysis.control.merit import ControllerComparison, FiguresOfMerit
from lagesh.plotting.figures import (
    CLOSED_COLOR,
    METHOD_TITLES,
    OPEN_COLOR,
    PACKED,
    PACKED_WIDTH,
    STATE_LABELS,
    axis_label,
    fixed_caption,
    legend_below,
    legend_right,
    set_title,
    set_title_lines,
)
from lagesh.plotting.maps import image_extent
from lagesh.plotting.plot import Plot, drawn, existing


def controller_name(design: ControllerDesign) -> str:
    """"LQR", "pole placement", "PID" (the design's label)."""
    return str(getattr(design, "label", design.kind.upper()))


def draw_controlled_response(ax: Axes, resp: ControlledResponse) -> Plot:
    """ψ(t) without and with the controller on one axis."""
    before = existing(ax)
    ol, cl = resp.open_loop, resp.closed_loop
    ax.plot(ol.t, ol.yaw, color=OPEN_COLOR, lw=0.9, label="without controller")
    ax.plot(cl.t, cl.yaw, color=CLOSED_COLOR, lw=1.4, label="with controller")
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(STATE_LABELS.get(ol.yaw_name, f"{ol.yaw_name} (rad)"))
    ax.grid(True, alpha=0.3)
    legend_below(ax, *ax.get_legend_handles_labels(), most=4)  # (ψ(t) fills the axes)
    set_title(ax, f"{resp.design.model.title} — {controller_name(resp.design)} controller",
                 fontsize=10)
    return drawn([ax], before)


def draw_poles(ax: Axes, design: ControllerDesign) -> Plot:
    """Open- (×) and closed-loop (○) poles on the complex plane."""
    before = existing(ax)
    ol, cl = design.open_loop_poles, design.closed_loop_poles
    ax.axvline(0.0, color="0.4", lw=0.8)
    ax.axhline(0.0, color="0.4", lw=0.8)
    ax.scatter(ol.real, ol.imag, marker="x", s=60, color=OPEN_COLOR, label="open loop", zorder=3)
    ax.scatter(cl.real, cl.imag, marker="o", s=50, facecolors="none", edgecolors=CLOSED_COLOR,
               linewidths=1.5, label="closed loop", zorder=3)
    ax.set_xlabel("real part (1/s)")
    ax.set_ylabel("imaginary part (rad/s)")
    ax.grid(True, alpha=0.3)
    legend_below(ax, *ax.get_legend_handles_labels(), most=4)
    verdict = "stable" if design.closed_loop_stable else "UNSTABLE"
    set_title(ax, f"{design.model.title} — {controller_name(design)} poles "
                 f"(closed loop {verdict})", fontsize=10)
    return drawn([ax], before)


def draw_moment(ax: Axes, resp: ControlledResponse, limit: float | None = None) -> Plot:
    """Actuator moment M(t) with its peak marked (and ±limit if given)."""
    before = existing(ax)
    t, m = resp.closed_loop.t, resp.moment
    if limit is None:
        limit = resp.actuator.moment_limit
    ax.plot(t, m, color=CLOSED_COLOR, lw=1.0, label="actuator moment")
    k = resp.peak_index
    ax.plot(t[k], m[k], "o", color=OPEN_COLOR, label=f"peak |M| = {resp.peak_moment:.0f} Nm")
    ax.annotate(f"{resp.peak_moment:.0f} Nm at {t[k]*1000:.1f} ms", (t[k], m[k]),
                xytext=(12, -4), textcoords="offset points", fontsize=9,
                bbox={"boxstyle": "square,pad=0.15", "fc": "w", "ec": "none", "alpha": 0.85})
    if limit is not None:
        for sgn in (1, -1):
            ax.axhline(sgn * limit, color="0.3", ls="--", lw=0.8,
                       label=f"limit ±{limit:.0f} Nm" if sgn > 0 else None)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("moment M (Nm)")
    ax.grid(True, alpha=0.3)
    legend_below(ax, *ax.get_legend_handles_labels(), most=4)
    set_title(ax, f"{resp.design.model.title} — {controller_name(resp.design)} actuator moment",
                 fontsize=10)
    return drawn([ax], before)


#: Region colours (index = region code); blue/green/purple/orange stay
#: distinguishable for the common colour-vision deficiencies.
REGION_COLORS = {
    UNSTABLE_BOTH: "#F28E2B",
    DESTABILISED: "#B07AA1",
    STABILISED: "#59A14F",
    STABLE_BOTH: "#A0CBE8",
}
#: One colour per controller type in comparisons.
KIND_COLORS = {"lqr": "#1F77B4", "place": "#2CA02C", "pid": "#9467BD"}
#: Line styles too, so nearly equal responses (LQR vs placement) stay visible.
KIND_STYLES = {"lqr": "-", "place": "--", "pid": "-"}
COMMANDED_COLOR = "0.45"
LIMIT_COLOR = "0.2"


def draw_envelope(ax: Axes, result: EnvelopeMap) -> Plot:
    """Open- and closed-loop stable regions of ``result`` overlaid on one map.

    Four regions (stable with and without the controller, stabilised by it,
    destabilised by it, unstable either way), each with its share of the
    grid in the legend; the base (design) point is starred. The map is one
    image (the Plot's ``image``); :func:`show_envelope_preview` redraws it for a
    new result in place.
    """
    before = existing(ax)
    codes = sorted(REGION_COLORS)
    cmap = ListedColormap([REGION_COLORS[c] for c in codes])
    image = ax.imshow(result.regions, cmap=cmap, vmin=-0.5, vmax=3.5, origin="lower",
                      aspect="auto", interpolation="nearest",
                      extent=image_extent(result.x, result.y))
    handles: list[Patch | Line2D] = [
        Patch(color=REGION_COLORS[c], label=label) for c, label in _region_labels(result)
    ]
    bx, by = result.base[result.x.name], result.base[result.y.name]
    if result.base_in_grid and result.design is not None:  # scheduled: no single design point
        ax.plot([bx], [by], marker="*", ms=15, color="white", mec="black", mew=1.0, ls="none")
        handles.append(Line2D([], [], marker="*", ms=12, color="white", mec="black", ls="none",
                              label=f"design point ({result.x.name} = {bx:g}, {result.y.name} = {by:g})"))
    ax.set_xlabel(axis_label(result.x.name, result.model))
    ax.set_ylabel(axis_label(result.y.name, result.model))
    ax.set_xlim(result.x.lo, result.x.hi)
    ax.set_ylim(result.y.lo, result.y.hi)
    # below the map, so no region is hidden behind it
    legend_below(ax, handles, [str(h.get_label()) for h in handles])
    set_title(ax, _envelope_title(result), fontsize=9)
    return drawn([ax], before, image=image)


REGION_ORDER = (STABLE_BOTH, STABILISED, DESTABILISED, UNSTABLE_BOTH)


def _region_labels(result: EnvelopeMap) -> list[tuple[int, str]]:
    share = result.region_percent()
    return [(c, f"{REGION_LABELS[c]}: {share[c]:.1f} %") for c in REGION_ORDER]


def _envelope_title(result: EnvelopeMap) -> str:
    how = METHOD_TITLES.get(result.method, result.method)
    if result.closed_loop.method != result.method:
        how = f"open loop: {how}, closed loop: {METHOD_TITLES[result.closed_loop.method]}"
    if result.extras.get("preview"):
        how += ", preview while a parameter moves"
    return (f"{result.model.title} — {result.label} ({how})\n"
            f"closed loop stable {result.stable_percent:.2f} %, open loop "
            f"{result.open_loop_stable_percent:.2f} % of {result.n_points:,} points\n"
            + fixed_caption(result.fixed, result.model, PACKED, width=PACKED_WIDTH))


def show_envelope_preview(plot: Plot, result: EnvelopeMap, moved: str | None, *,
                          first: bool) -> list[Artist]:
    """Show the preview ``result`` (same plane and design point; any resolution) in the
    envelope ``plot`` drawn by :func:`draw_envelope`, and return the artists that changed:
    the image and the headline (the moved value and both shares, as the figure's suptitle).

    ``first``: the first preview frame over this figure: the legend names the regions
    without their shares (the headline has the closed-loop one), and the axes' title
    becomes the caption of what stays fixed.
    """
    image = plot.image
    assert image is not None  # (an envelope's plot holds its image)
    ax = plot.ax
    fig = ax.get_figure()
    assert fig is not None
    value = ""
    if moved is not None and moved in result.fixed:
        value = (f"{moved} = {result.fixed[moved]:.6g} "
                 f"{result.model.spec(moved).unit}".rstrip() + ": ")
    headline = (f"{value}closed loop stable {result.stable_percent:.2f} %, open loop "
                f"{result.open_loop_stable_percent:.2f} % of {result.n_points:,} points")
    if first:
        legend = ax.get_legend()
        if legend is not None:
            for text, c in zip(legend.get_texts(), REGION_ORDER):
                text.set_text(REGION_LABELS[c])
        others = {k: v for k, v in result.fixed.items() if k != moved}
        first_line = (f"{result.model.title} — {result.label} (Routh–Hurwitz preview "
                      f"while {moved or 'a parameter'} moves)")
        rest = fixed_caption(others, result.model, PACKED, width=PACKED_WIDTH)
        # in the lines the exact envelope's title took, so that the map stays where it was
        exact_lines = ax.get_title().count("\n") + 1 if ax.get_title() else 0
        set_title_lines(ax, [f"{first_line}\n{rest}",
                             f"{first_line}; {rest.replace(chr(10), ', ')}"],
                        max(1, exact_lines - 1), fontsize=9)
        fig.suptitle(headline, fontsize=9, fontweight="bold")
    else:
        assert fig._suptitle is not None  # (set by the first frame)
        fig._suptitle.set_text(headline)
    image.set_data(result.regions)
    image.set_extent(image_extent(result.x, result.y))
    # the design point's star is drawn over the image: redrawn with it, or the image hides it
    return [image, *[line for line in ax.lines if line.get_visible()], fig._suptitle]


def draw_actuator_moment(ax: Axes, resp: ControlledResponse) -> Plot:
    """Delivered moment M(t), the commanded one where they differ, limits and peak."""
    before = existing(ax)
    t, m = resp.closed_loop.t, resp.moment
    act = resp.actuator
    if act.limited:
        ax.plot(t, resp.commanded_moment, color=COMMANDED_COLOR, lw=0.8, ls="--",
                label="commanded moment")
    ax.plot(t, m, color=CLOSED_COLOR, lw=1.1, label="delivered moment" if act.limited else "actuator moment")
    k = resp.peak_index
    ax.plot(t[k], m[k], "o", color=OPEN_COLOR, label=f"peak |M| = {resp.peak_moment:.0f} Nm")
    ax.annotate(f"{resp.peak_moment:.0f} Nm at {t[k] * 1000:.1f} ms", (t[k], m[k]),
                xytext=(12, -4), textcoords="offset points", fontsize=9,
                bbox={"boxstyle": "square,pad=0.15", "fc": "w", "ec": "none", "alpha": 0.85})
    if act.moment_limit is not None:
        for sgn in (1, -1):
            ax.axhline(sgn * act.moment_limit, color=LIMIT_COLOR, ls=":", lw=1.0,
                       label=f"limit ±{act.moment_limit:.0f} Nm" if sgn > 0 else None)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("moment M (Nm)")
    ax.grid(True, alpha=0.3)
    legend_below(ax, *ax.get_legend_handles_labels(), most=4)
    notes = []
    if act.moment_limit is not None:
        notes.append("moment limit " + ("reached" if resp.limit_reached else "not reached"))
    if act.rate_limit is not None:
        notes.append(f"rate limit {act.rate_limit:.3g} Nm/s "
                     + ("reached" if resp.rate_limit_reached else "not reached"))
    title = f"{resp.design.model.title} — {resp.design.label} actuator moment"
    if notes:
        title += "\n" + ", ".join(notes)
    set_title(ax, title, fontsize=10)
    return drawn([ax], before)


def draw_controller_figure(fig: Figure, resp: ControlledResponse,
                           merit: FiguresOfMerit | None = None) -> Plot:
    """Start, Roots and Moment of one design stacked in ``fig`` (the CLI's ``--png``)."""
    axes = fig.subplots(3, 1)
    draw_controlled_response(axes[0], resp)
    if merit is not None:
        ts = "—" if not np.isfinite(merit.settling_time) else f"{merit.settling_time:.3f} s"
        set_title(axes[0],
            axes[0].get_title() + f"\nsettling time (2 %) {ts}, yaw (shimmy) mode ζ = "
            f"{merit.damping_ratio:.3f}, least damped: {least_damped_text(merit)}, "
            + ("converges" if merit.converged else "does not converge"),
            fontsize=10,
        )
    draw_poles(axes[1], resp.design)
    draw_actuator_moment(axes[2], resp)
    return drawn(list(axes))


def draw_comparison_responses(ax: Axes, comparison: ControllerComparison) -> Plot:
    """ψ(t) without a controller and with each compared controller."""
    before = existing(ax)
    ol = comparison.open_loop
    ax.plot(ol.t, ol.yaw, color=OPEN_COLOR, lw=0.7, alpha=0.7, label="without controller")
    for resp in comparison.responses:
        cl = resp.closed_loop
        ax.plot(cl.t, cl.yaw, lw=1.2, color=KIND_COLORS.get(resp.design.kind),
                ls=KIND_STYLES.get(resp.design.kind, "-"), label=resp.design.label)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(STATE_LABELS.get(ol.yaw_name, f"{ol.yaw_name} (rad)"), fontsize=9)
    ax.grid(True, alpha=0.3)
    legend_right(ax, *ax.get_legend_handles_labels())  # (beside: the table above takes height)
    set_title(ax, f"{comparison.model.title} — controllers compared", fontsize=10)
    return drawn([ax], before)


def draw_comparison_moments(ax: Axes, comparison: ControllerComparison) -> Plot:
    """Delivered actuator moment of each compared controller."""
    before = existing(ax)
    limit = None
    for resp in comparison.responses:
        cl = resp.closed_loop
        ax.plot(cl.t, resp.moment, lw=1.0, color=KIND_COLORS.get(resp.design.kind),
                ls=KIND_STYLES.get(resp.design.kind, "-"), label=f"{resp.design.label} (peak {resp.peak_moment:.0f} Nm)")
        limit = resp.actuator.moment_limit
    if limit is not None:
        for sgn in (1, -1):
            ax.axhline(sgn * limit, color=LIMIT_COLOR, ls=":", lw=1.0,
                       label=f"limit ±{limit:.0f} Nm" if sgn > 0 else None)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("moment M (Nm)", fontsize=9)
    ax.grid(True, alpha=0.3)
    legend_right(ax, *ax.get_legend_handles_labels())
    set_title(ax, "actuator moment", fontsize=10)
    return drawn([ax], before)


def merit_rows(comparison: ControllerComparison) -> tuple[list[str], list[list[str]]]:
    """The comparison table as text: (column headers, one row per controller)."""
    header = ["controller", "closed loop", "settling (2 %)", "yaw ζ", "yaw f",
              "least damped", "peak |M|", "converges"]
    rows = []
    for m in comparison.merits:
        rows.append([
            m.label,
            "stable" if m.closed_loop_stable else "UNSTABLE",
            "—" if not np.isfinite(m.settling_time) else f"{m.settling_time:.3f} s",
            "—" if not np.isfinite(m.damping_ratio) else f"{m.damping_ratio:.3f}",
            "—" if not np.isfinite(m.shimmy_frequency) else f"{m.shimmy_frequency:.1f} Hz",
            least_damped_text(m),
            f"{m.peak_moment:.0f} Nm" + (" (limit)" if m.limit_reached else ""),
            "yes" if m.converged else "no",
        ])
    return header, rows


def least_damped_text(m: FiguresOfMerit) -> str:
    """"lateral ζ 0.054 at 16.2 Hz" (the least-damped closed-loop mode, named)."""
    if not m.least_damped_mode:
        return "—"
    return (f"{m.least_damped_mode} ζ {m.least_damped_ratio:.3f} at "
            f"{m.least_damped_frequency:.1f} Hz")


def draw_merit_table(ax: Axes, comparison: ControllerComparison) -> Plot:
    """The figures of merit of each compared controller as a table on ``ax`` (the Plot's
    one artist)."""
    before = existing(ax)
    header, rows = merit_rows(comparison)
    ax.set_axis_off()
    table = ax.table(cellText=rows, colLabels=header, loc="upper center", cellLoc="center")
    table.auto_set_font_size(False)
    table.set_fontsize(8)
    table.auto_set_column_width(list(range(len(header))))
    table.scale(1.0, 1.4)
    for (r, _c), cell in table.get_celld().items():
        if r == 0:
            cell.set_facecolor("#E8E8E8")
            cell.set_text_props(weight="bold")
    set_title(ax, "figures of merit", fontsize=10)
    return drawn([ax], before)


def draw_comparison_figure(fig: Figure, comparison: ControllerComparison) -> Plot:
    """Responses, moments and the merit table stacked in ``fig`` (``lagesh compare --png``)."""
    axes = fig.subplots(3, 1, height_ratios=[3, 3, 1.6])
    draw_comparison_responses(axes[0], comparison)
    draw_comparison_moments(axes[1], comparison)
    draw_merit_table(axes[2], comparison)
    return drawn(list(axes))
