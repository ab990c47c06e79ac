"""Plotting functions shared by the GUI and the CLI's ``--png``.

Each draw function draws a core result onto matplotlib Axes (or into a Figure
it is given), never touches pyplot — so the GUI embeds exactly the figure the
CLI saves — and returns a :class:`~lagesh.plotting.plot.Plot`: the figure, its
Axes and the artists drawn. One module per concern:
:mod:`~lagesh.plotting.maps`, :mod:`~lagesh.plotting.modes`,
:mod:`~lagesh.plotting.dynamics`, :mod:`~lagesh.plotting.continuation`,
:mod:`~lagesh.plotting.amplitude`, :mod:`~lagesh.plotting.control`,
:mod:`~lagesh.plotting.uncertainty`, and what they share,
:mod:`~lagesh.plotting.figures` and :mod:`~lagesh.plotting.plot`.
"""

from lagesh.plotting.plot import Plot

__all__ = ["Plot"]
