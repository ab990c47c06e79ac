"""What every figure shares: new figures, saving by suffix, colours, labels and captions."""

from __future__ import annotations

import textwrap
from collections.abc import Mapping
from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.figure import Figure

from lagesh.errors import LageshInputError
from lagesh.models import spec

#: Stable and unstable colours: blue/orange stay distinct for colour-blind readers.
STABLE_COLOR = "#4C9BE8"
UNSTABLE_COLOR = "#F28E2B"
#: The third colour of the shimmy pictures: stable, but a large disturbance shimmies.
BISTABLE_COLOR = "#B07AA1"
BISTABLE_LABEL = "stable, but a large disturbance shimmies"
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


def axis_label(name: str, model: str | None = None) -> str:
    """``"caster length (trail) e (m)"``-style label of a parameter (of ``model``)."""
    s = spec(name, model)
    unit = f" ({s.unit})" if s.unit else ""
    return f"{s.description} {name}{unit}"


def fixed_caption(fixed: Mapping[str, float], per_line: int = 5, model: str | None = None,
                  width: int = 96) -> str:
    """The fixed parameters as ``name = value unit`` lines: at most ``per_line`` items and
    ``width`` characters a line, never breaking an item."""
    items = [f"{k} = {v:g} {spec(k, model).unit}".rstrip() for k, v in fixed.items()]
    lines: list[list[str]] = [[]]
    for item in items:
        line = lines[-1]
        if line and (len(line) >= per_line or len(", ".join([*line, item])) > width):
            lines.append([item])
        else:
            line.append(item)
    return "\n".join(", ".join(line) for line in lines if line)


#: Average glyph width of the default sans-serif font, in units of its size (points).
GLYPH_WIDTH = 0.58


def set_title(ax: Axes, text: str, fontsize: float = 10) -> None:
    """Title ``ax`` with each line of ``text`` wrapped to the axes' width.

    A long title (a verdict with its numbers) must not be cut at the window's
    edge: the width available is read off the figure as it is now (the GUI's
    canvas size, or the ``--png`` figure size).
    """
    fig = ax.get_figure()
    width_pt = ax.get_position().width * fig.get_figwidth() * 72 if fig is not None else 500.0
    chars = max(20, int(width_pt / (GLYPH_WIDTH * fontsize)))
    lines = [wrapped for line in text.split("\n") for wrapped in _wrap(line, chars)]
    ax.set_title("\n".join(lines), fontsize=fontsize)


def _wrap(line: str, chars: int) -> list[str]:
    """``line`` in pieces of at most ``chars``, at spaces; a caption line of
    ``name = value unit`` items only after its commas, so that no item is split."""
    if len(line) <= chars:
        return [line]
    if not all(" = " in chunk for chunk in line.split(", ")):
        return textwrap.wrap(line, chars, break_on_hyphens=False) or [""]
    packed: list[str] = []
    for chunk in line.split(", "):
        if packed and len(packed[-1]) + 2 + len(chunk) <= chars:
            packed[-1] += ", " + chunk
        else:
            if packed:
                packed[-1] += ","
            packed.append(chunk)
    out = []
    for piece in packed:
        out += textwrap.wrap(piece, chars, break_on_hyphens=False) or [""]
    return out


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














CYCLE_COLOR = "#1F77B4"


UNSETTLED_COLOR = "#D62728"


CRITICAL_COLOR = "0.35"
