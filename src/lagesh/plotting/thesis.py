"""Plots of the thesis's results: maps, time histories, controller response, poles, moment."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from lagesh.analysis.control import ControlledResponse, StateFeedbackDesign
from lagesh.analysis.maps import StabilityMap
from lagesh.analysis.simulation import Simulation
from lagesh.errors import LageshInputError
from lagesh.models import MODEL_TITLES, SPECS

#: Stable and unstable colours: blue/orange stay distinct for colour-blind readers.
STABLE_COLOR = "#4C9BE8"
UNSTABLE_COLOR = "#F28E2B"
OPEN_COLOR = "#D62728"
CLOSED_COLOR = "#1F77B4"
METHOD_TITLES = {"eigen": "eigenvalues", "routh": "Routh–Hurwitz"}
STATE_LABELS = {
    "psi": "yaw angle ψ (rad)",
    "dpsi": "yaw rate ψ' (rad/s)",
    "delta": "lateral angle δ (rad)",
    "ddelta": "lateral rate δ' (rad/s)",
    "y1": "tyre deflection y₁ (m)",
}
FIGURE_FORMATS = ("png", "svg", "pdf")


def axis_label(name: str) -> str:
    """``"caster length (trail) e (m)"``-style label of a parameter."""
    s = SPECS[name]
    return f"{s.description} {name} ({s.unit})"


def fixed_caption(fixed: Mapping[str, float], per_line: int = 5) -> str:
    """The fixed parameters as ``name = value unit`` lines."""
    items = [f"{k} = {v:g} {SPECS[k].unit}" for k, v in fixed.items()]
    return "\n".join(", ".join(items[i : i + per_line]) for i in range(0, len(items), per_line))


def new_figure(width: float = 8.0, height: float = 6.0, dpi: int = 100) -> Figure:
    """A Figure not attached to pyplot, laid out with constrained layout."""
    return Figure(figsize=(width, height), dpi=dpi, layout="constrained")


def save_figure(fig: Figure, path: str | Path) -> None:
    """Save ``fig`` as PNG, SVG or PDF (by suffix)."""
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in FIGURE_FORMATS:
        raise LageshInputError(
            f"{path}: unknown figure format {suffix!r}; allowed: {', '.join(FIGURE_FORMATS)}"
        )
    try:
        fig.savefig(path, format=suffix)
    except OSError as exc:
        raise LageshInputError(f"{path}: cannot be written ({exc.strerror or exc})") from None


def draw_stability_map(ax: Axes, result: StabilityMap) -> None:
    """Stable/unstable regions of ``result`` with legend, labels, share and caption."""
    xs, ys = result.x_values, result.y_values
    cmap = ListedColormap([UNSTABLE_COLOR, STABLE_COLOR])
    ax.pcolormesh(xs, ys, result.stable.astype(float), cmap=cmap, vmin=0, vmax=1,
                  shading="nearest", rasterized=True)
    ax.set_xlabel(axis_label(result.x.name))
    ax.set_ylabel(axis_label(result.y.name))
    ax.set_xlim(xs[0], xs[-1])
    ax.set_ylim(ys[0], ys[-1])
    ax.legend(
        handles=[Patch(color=STABLE_COLOR, label="stable"),
                 Patch(color=UNSTABLE_COLOR, label="unstable (shimmy)")],
        loc="upper right", framealpha=0.9,
    )
    ax.set_title(
        f"{MODEL_TITLES[result.model]} — {METHOD_TITLES[result.method]}: "
        f"stable {result.stable_percent:.2f} % of {result.n_points:,} points\n"
        + fixed_caption(result.fixed),
        fontsize=9,
    )


def draw_time_history(fig: Figure, sim: Simulation, verdict: str | None = None) -> list[Axes]:
    """ψ(t) (and δ(t), y₁(t) where the model has them), one axis each, shared time."""
    names = [n for n in ("psi", "delta", "y1") if n in sim.state_names]
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
    for ax, name in zip(axes, names):
        ax.plot(sim.t, sim.state(name), lw=0.9, color=CLOSED_COLOR, label=name)
        ax.set_ylabel(STATE_LABELS[name])
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time t (s)")
    kind = "nonlinear" if sim.nonlinear else "linear"
    title = f"{MODEL_TITLES[sim.model]}, {kind} model"
    if verdict:
        title += f" — {verdict}"
    if sim.diverged:
        title += f"\n(stopped at t = {sim.t[-1]:.3g} s: the state exceeded 10⁶)"
    axes[0].set_title(title, fontsize=10)
    return list(axes)


def controller_name(design: StateFeedbackDesign) -> str:
    """"LQR", "pole placement", "PID" (the design's label)."""
    return str(getattr(design, "label", design.kind.upper()))


def draw_controlled_response(ax: Axes, resp: ControlledResponse) -> None:
    """ψ(t) without and with the controller on one axis."""
    ol, cl = resp.open_loop, resp.closed_loop
    ax.plot(ol.t, ol.state("psi"), color=OPEN_COLOR, lw=0.9, label="without controller")
    ax.plot(cl.t, cl.state("psi"), color=CLOSED_COLOR, lw=1.4, label="with controller")
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(STATE_LABELS["psi"])
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right")
    ax.set_title(f"{MODEL_TITLES[resp.design.model]} — {controller_name(resp.design)} controller",
                 fontsize=10)


def draw_poles(ax: Axes, design: StateFeedbackDesign) -> None:
    """Open- (×) and closed-loop (○) poles on the complex plane."""
    ol, cl = design.open_loop_poles, design.closed_loop_poles
    ax.axvline(0.0, color="0.4", lw=0.8)
    ax.axhline(0.0, color="0.4", lw=0.8)
    ax.scatter(ol.real, ol.imag, marker="x", s=60, color=OPEN_COLOR, label="open loop", zorder=3)
    ax.scatter(cl.real, cl.imag, marker="o", s=50, facecolors="none", edgecolors=CLOSED_COLOR,
               linewidths=1.5, label="closed loop", zorder=3)
    ax.set_xlabel("real part (1/s)")
    ax.set_ylabel("imaginary part (rad/s)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    verdict = "stable" if design.closed_loop_stable else "UNSTABLE"
    ax.set_title(f"{MODEL_TITLES[design.model]} — {controller_name(design)} poles "
                 f"(closed loop {verdict})", fontsize=10)


def draw_moment(ax: Axes, resp: ControlledResponse, limit: float | None = None) -> None:
    """Actuator moment M(t) with its peak marked (and ±limit if given)."""
    t, m = resp.closed_loop.t, resp.moment
    if limit is None:
        limit = resp.actuator.moment_limit
    ax.plot(t, m, color=CLOSED_COLOR, lw=1.0, label="actuator moment")
    k = resp.peak_index
    ax.plot(t[k], m[k], "o", color=OPEN_COLOR, label=f"peak |M| = {resp.peak_moment:.0f} Nm")
    ax.annotate(f"{resp.peak_moment:.0f} Nm at {t[k]*1000:.1f} ms", (t[k], m[k]),
                xytext=(12, -4), textcoords="offset points", fontsize=9)
    if limit is not None:
        for sgn in (1, -1):
            ax.axhline(sgn * limit, color="0.3", ls="--", lw=0.8,
                       label=f"limit ±{limit:.0f} Nm" if sgn > 0 else None)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("moment M (Nm)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right")
    ax.set_title(f"{MODEL_TITLES[resp.design.model]} — {controller_name(resp.design)} actuator moment",
                 fontsize=10)
