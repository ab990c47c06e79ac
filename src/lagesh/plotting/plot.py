"""What every draw function returns: a :class:`Plot`, the figure with the Axes and artists drawn.

Like python-control's ``ControlPlot``: one small object holding the figure, its
Axes and what was drawn on them (lines, images, legends, a colour bar), so that
a caller can adjust or inspect a figure without searching it.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.colorbar import Colorbar
from matplotlib.figure import Figure, SubFigure
from matplotlib.image import AxesImage
from matplotlib.legend import Legend
from matplotlib.lines import Line2D


@dataclass(frozen=True)
class Plot:
    """A drawn figure: the Axes a draw function drew on and the artists it added.

    Attributes
    ----------
    figure
        The Figure the Axes are on.
    axes
        The Axes drawn on, in the order the draw function documents (panels top to
        bottom, or a study's maps in table order); a colour bar's Axes is not one.
    lines
        Every :class:`~matplotlib.lines.Line2D` added (curves, markers, reference
        lines), Axes by Axes, each Axes' in drawing order.
    artists
        Every other artist added: shaded spans, scatters, bars, contours,
        annotations, tables, secondary axes.
    images
        The images added: the one of the result's values (a map's) first.
    legends
        The legends added: the figure's first, then those of the Axes.
    colorbar
        The colour bar added, if any.
    """

    figure: Figure | SubFigure
    axes: tuple[Axes, ...]
    lines: tuple[Line2D, ...] = ()
    artists: tuple[Artist, ...] = ()
    images: tuple[AxesImage, ...] = ()
    legends: tuple[Legend, ...] = ()
    colorbar: Colorbar | None = None

    @property
    def ax(self) -> Axes:
        """The first (for most plots the only) Axes."""
        return self.axes[0]

    @property
    def image(self) -> AxesImage | None:
        """The image of the result's values (what a live preview updates), if any."""
        return self.images[0] if self.images else None

    @property
    def legend(self) -> Legend | None:
        """The plot's legend: the figure's, else that of the first Axes with one."""
        return self.legends[0] if self.legends else None

    def __iter__(self) -> Iterator[Axes]:
        # (transitional: callers that unpacked the list of Axes the draw functions returned)
        return iter(self.axes)


def _on(ax: Axes) -> list[Artist]:
    """What has been added to ``ax`` (not its spines, axis, title or background)."""
    legend = ax.get_legend()
    return [*ax.lines, *ax.images, *ax.collections, *ax.patches, *ax.texts, *ax.tables,
            *ax.artists, *ax.child_axes, *([legend] if legend is not None else [])]


def _figure(ax: Axes) -> Figure | SubFigure:
    fig = ax.get_figure()
    assert fig is not None  # (every Axes a draw function is given is on a figure)
    return fig


def existing(*axes: Axes) -> frozenset[int]:
    """The artists already on ``axes`` and their figure's legends (identities): what a draw
    function finds there, and :func:`drawn` leaves out."""
    found = [a for ax in axes for a in _on(ax)]
    found += list(_figure(axes[0]).legends) if axes else []
    return frozenset(map(id, found))


def drawn(axes: Sequence[Axes], before: frozenset[int] = frozenset(), *,
          image: AxesImage | None = None, colorbar: Colorbar | None = None) -> Plot:
    """The :class:`Plot` of what is on ``axes`` (and their figure's legends) that was not
    there ``before`` (:func:`existing`); ``image``: the image of the result's values."""
    fig = _figure(axes[0])
    added = [a for ax in axes for a in _on(ax) if id(a) not in before]
    images = [a for a in added if isinstance(a, AxesImage)]
    if image is not None:
        images = [image, *(i for i in images if i is not image)]
    legends = [g for g in fig.legends if id(g) not in before]
    legends += [a for a in added if isinstance(a, Legend)]
    return Plot(
        figure=fig,
        axes=tuple(axes),
        lines=tuple(a for a in added if isinstance(a, Line2D)),
        artists=tuple(a for a in added if not isinstance(a, Line2D | AxesImage | Legend)),
        images=tuple(images),
        legends=tuple(legends),
        colorbar=colorbar,
    )
