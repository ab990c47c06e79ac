"""Plotting functions shared by the GUI and the CLI's ``--png``.

Each function draws a core result onto matplotlib Axes (or into a Figure it
is given) and never touches pyplot, so the GUI embeds exactly the figure the
CLI saves. One module per concern: :mod:`~lagesh.plotting.maps`,
:mod:`~lagesh.plotting.dynamics`, :mod:`~lagesh.plotting.control`, and what
they share, :mod:`~lagesh.plotting.figures`.
"""
