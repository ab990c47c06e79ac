"""What every figure shares: new figures, saving by suffix, colours, labels and captions."""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib import rcParams
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.legend import Legend
from matplotlib.textpath import TextToPath
from matplotlib.transforms import ScaledTranslation

from lagesh.errors import LageshInputError
from lagesh.models import GearModel

#: Stable and unstable colours: blue/orange stay distinct for colour-blind readers.
STABLE_COLOR = "#4C9BE8"
UNSTABLE_COLOR = "#F28E2B"
#: The third colour of the shimmy pictures: stable, but a large disturbance shimmies.
BISTABLE_COLOR = "#B07AA1"
BISTABLE_LABEL = "stable, but a large disturbance shimmies"
OPEN_COLOR = "#D62728"
CLOSED_COLOR = "#1F77B4"
CYCLE_COLOR = "#1F77B4"
UNSETTLED_COLOR = "#D62728"
CRITICAL_COLOR = "0.35"
METHOD_TITLES = {"eigen": "eigenvalues", "routh": "Routh–Hurwitz"}
STATE_LABELS = {
    "psi": "yaw angle ψ (rad)",
    "dpsi": "yaw rate ψ' (rad/s)",
    "delta": "lateral angle δ (rad)",
    "ddelta": "lateral rate δ' (rad/s)",
    "y1": "tyre deflection y₁ (m)",
}
FIGURE_FORMATS = ("png", "svg", "pdf")


def axis_label(name: str, model: GearModel) -> str:
    """``"caster length (trail) e (m)"``-style label of ``model``'s parameter ``name``."""
    s = model.spec(name)
    unit = f" ({s.unit})" if s.unit else ""
    return f"{s.description} {name}{unit}"


#: ``fixed_caption(..., PACKED, width=PACKED_WIDTH)``: one line, for :func:`set_title` to break
#: (after commas) where the figure's width ends.
PACKED = 1000
PACKED_WIDTH = 100_000


def fixed_caption(fixed: Mapping[str, float], model: GearModel, per_line: int = 5,
                  width: int = 96) -> str:
    """The fixed parameters of ``model`` as ``name = value unit`` lines: at most ``per_line``
    items and ``width`` characters a line, never breaking an item."""
    items = [f"{k} = {v:g} {model.spec(k).unit}".rstrip() for k, v in fixed.items()]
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


def text_width(text: str, fontsize: float, weight: str = "normal") -> float:
    """Width in points of one line of ``text`` in the default font at ``fontsize``."""
    if not text:
        return 0.0
    prop = FontProperties(size=fontsize, weight=weight)
    w, _h, _d = _TEXT_TO_PATH.get_text_width_height_descent(text, prop, ismath=False)
    return float(w)


_TEXT_TO_PATH = TextToPath()


def axes_width_pt(ax: Axes) -> float:
    """The width (points) of ``ax`` as its figure is now sized (the GUI's canvas, or the
    ``--png`` figure)."""
    fig = ax.get_figure()
    if fig is None:
        return 500.0
    return ax.get_position().width * fig.get_figwidth() * 72


def wrap_text(text: str, width_pt: float, fontsize: float, weight: str = "normal") -> str:
    """Each line of ``text`` broken at spaces into lines at most ``width_pt`` wide (as
    measured in the font), never inside a number and its unit ("+0.0191 1/s", "0.5 %")
    nor inside a ``name = value`` item."""
    return "\n".join(wrapped for line in text.split("\n")
                     for wrapped in _wrap_measured(line, width_pt, fontsize, weight))


#: Handle length and column spacing (in font sizes) of the legends :func:`legend_columns` packs.
LEGEND_HANDLE = 1.6
LEGEND_SPACING = 1.6


def legend_columns(labels: list[str], fontsize: float, width_pt: float,
                   handle: float = LEGEND_HANDLE, spacing: float = LEGEND_SPACING,
                   most: int | None = None) -> int:
    """The most columns (up to ``most``) a legend of ``labels`` can have and stay within
    ``width_pt``, filled as matplotlib fills them (column by column)."""
    widths = [max(text_width(line, fontsize) for line in t.split("\n")) for t in labels]
    n = len(labels)
    for ncols in range(min(n, most or n), 1, -1):
        rows, large = divmod(n, ncols)
        per_col = [rows + 1] * large + [rows] * (ncols - large)
        start, need = 0, 0.0
        for k in per_col:
            if k:
                need += max(widths[start:start + k]) + (handle + 0.8) * fontsize
            start += k
        need += spacing * fontsize * (ncols - 1) + 1.0 * fontsize  # (+ border padding)
        if need <= width_pt:
            return ncols
    return 1


def legend_below(ax: Axes, handles: list, labels: list[str], fontsize: float = 8,
                 most: int = 2) -> Legend:
    """The legend of ``ax`` under its x axis label (where it hides no data, and no label),
    in as many columns (up to ``most``) as the figure's width holds."""
    fig = ax.get_figure()
    width = fig.get_figwidth() * 72 * 0.96 if fig is not None else 500.0
    ncols = legend_columns(list(labels), fontsize, width, most=most)
    # Below the tick labels and the axis label (their heights in points, as matplotlib
    # lays them out), a little gap.
    tick = float(rcParams["xtick.major.size"]) + float(rcParams["xtick.major.pad"])
    tick_text = 1.2 * FontProperties(size=rcParams["xtick.labelsize"]).get_size_in_points()
    label_lines = ax.get_xlabel().count("\n") + 1 if ax.get_xlabel() else 0
    label_size = ax.xaxis.label.get_fontsize()
    drop = tick + tick_text + float(rcParams["axes.labelpad"]) + 1.2 * label_size * label_lines + 3
    if fig is not None:
        anchor = ax.transAxes + ScaledTranslation(0, -drop / 72, fig.dpi_scale_trans)
    else:
        anchor = ax.transAxes
    return ax.legend(handles=list(handles), labels=list(labels), loc="upper center",
                     bbox_to_anchor=(0.5, 0.0), bbox_transform=anchor, ncols=ncols,
                     fontsize=fontsize, frameon=False, borderaxespad=0.0,
                     handlelength=LEGEND_HANDLE, columnspacing=LEGEND_SPACING)


def asinh_ticks(ax: Axes, which: str, ticks: list[float], linear_width: float,
                lo: float, hi: float, fontsize: float = 10, share: float = 0.8) -> list[float]:
    """Of ``ticks`` within [lo, hi] on an asinh axis (``which``: "x" or "y"), those whose
    labels stay apart at the axes' length as the figure is now sized (``share`` of it: the
    layout takes some): 0 first, then outwards."""
    inside = [t for t in ticks if lo <= t <= hi]
    fig = ax.get_figure()
    if fig is None or not inside:
        return inside
    pos = ax.get_position()
    length = share * (pos.width * fig.get_figwidth() if which == "x"
                      else pos.height * fig.get_figheight()) * 72
    a, b = np.arcsinh(np.array([lo, hi]) / linear_width)
    per_unit = length / max(b - a, 1e-12)

    def room(t: float) -> float:  # half the room a label needs along the axis
        return (text_width(f"{t:g}", fontsize) / 2 + 3) if which == "x" else 0.7 * fontsize

    kept: list[float] = []
    for t in sorted(inside, key=abs):
        p = np.arcsinh(t / linear_width) * per_unit
        if all(abs(p - np.arcsinh(k / linear_width) * per_unit) >= room(t) + room(k)
               for k in kept):
            kept.append(t)
    return sorted(kept)


def legend_right(ax: Axes, handles: list, labels: list[str], fontsize: float = 8) -> Legend:
    """The legend of ``ax`` to the right of it (beside a short, wide plot whose curves fill
    it, where a legend under it would take the height the plot needs)."""
    return ax.legend(handles=list(handles), labels=list(labels), loc="upper left",
                     bbox_to_anchor=(1.01, 1.0), fontsize=fontsize, frameon=False,
                     borderaxespad=0.0, handlelength=LEGEND_HANDLE)


def set_title(ax: Axes, text: str, fontsize: float = 10) -> None:
    """Title ``ax`` with each line of ``text`` wrapped to the axes' width.

    A long title (a verdict with its numbers) must not be cut at the window's
    edge: the width available is read off the figure as it is now (the GUI's
    canvas size, or the ``--png`` figure size).
    """
    # (the layout may narrow the axes for its labels: a little room to spare)
    ax.set_title(wrap_text(text, 0.92 * axes_width_pt(ax), fontsize), fontsize=fontsize)


def set_title_lines(ax: Axes, variants: list[str], lines: int, fontsize: float = 10) -> None:
    """Title ``ax`` with the first of ``variants`` that wraps to at most ``lines`` lines,
    padded with blank lines to exactly ``lines`` (a live frame that keeps the plot where the
    exact frame put it); with none that short, the shortest."""
    width = 0.92 * axes_width_pt(ax)
    wrapped = [wrap_text(v, width, fontsize) for v in variants]
    fits = [w for w in wrapped if w.count("\n") + 1 <= lines]
    text = fits[0] if fits else min(wrapped, key=lambda w: w.count("\n"))
    text += "\n" * max(0, lines - (text.count("\n") + 1))
    ax.set_title(text, fontsize=fontsize)


def set_suptitle(fig: Figure, text: str, fontsize: float = 9, weight: str = "normal",
                 margin: float = 0.96) -> None:
    """The figure's title, each line wrapped to (``margin`` of) the figure's width."""
    fig.suptitle(wrap_text(text, fig.get_figwidth() * 72 * margin, fontsize, weight),
                 fontsize=fontsize, fontweight=weight)


#: A number (with sign, decimals, exponent, thousands commas, an opening bracket).
_NUMBER = re.compile(r"^[(\[]?[-+−]?(\d[\d,]*)?(\.\d+)?([eE][-+]?\d+)?[%)\]]?[.,;:]?$")
_DIGIT_END = re.compile(r"\d[)\]]?$")


def _is_unit(word: str) -> bool:
    """A unit after a number: "%", "1/s", "Hz", "Nm/rad", "m/s)", "°" — short, no digit first
    except for "1/…"."""
    core = word.rstrip(".,;:)]")
    if not core or len(core) > 8:
        return False
    return core[0] in "%°" or core.startswith("1/") or (core[0].isalpha() and not
                                                       core.isalpha() or core in _UNITS)


_UNITS = {"m", "s", "ms", "N", "Nm", "Hz", "kg", "rad", "deg", "points", "samples", "m/s",
          "kN", "mm", "px", "min", "h"}


def _atoms(line: str) -> list[str]:
    """``line``'s words, a number glued to its unit and ``name = value`` glued together."""
    words = line.split(" ")
    atoms: list[str] = []
    glue_next = False
    for w in words:
        if atoms and (glue_next or w == "=" or
                      (_DIGIT_END.search(atoms[-1]) and _NUMBER.match(atoms[-1].split(" ")[-1])
                       and _is_unit(w))):
            atoms[-1] += " " + w
        else:
            atoms.append(w)
        glue_next = w == "="
    return atoms


def _wrap_measured(line: str, width_pt: float, fontsize: float, weight: str) -> list[str]:
    if text_width(line, fontsize, weight) <= width_pt:
        return [line]
    caption = all(" = " in chunk for chunk in line.split(", "))
    if caption:  # a caption line of name = value items: break only after its commas
        atoms = [c + ("," if k < len(line.split(", ")) - 1 else "")
                 for k, c in enumerate(line.split(", "))]
    else:
        atoms = _atoms(line)
    out: list[str] = []
    for atom in atoms:
        if out and text_width(out[-1] + " " + atom, fontsize, weight) <= width_pt:
            out[-1] += " " + atom
        else:
            out.append(atom)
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
