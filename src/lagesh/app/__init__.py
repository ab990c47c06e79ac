"""The application layer: the use cases both shells offer, without Qt.

One function per use case, called alike by the CLI (:mod:`lagesh.cli`) and the
GUI (:mod:`lagesh.gui`), so the two give the same answer and hold no domain
rule of their own. Models arrive as :class:`~lagesh.models.GearModel` values
(the shells resolve names); results are the analyses' frozen dataclasses.

- :mod:`lagesh.app.maps`: a stability map with its exact boundary
  (:func:`~lagesh.app.maps.map_with_boundary`), the bistable region over it,
  the preset planes, and the boundary and critical lines in words.
- :mod:`lagesh.app.points`: a point clicked on a map — its verdict, modes and
  the critical values through it (:func:`~lagesh.app.points.clicked_point`).
- :mod:`lagesh.app.compare`: LQR, pole placement and PID compared at one point,
  with the types left out and why (:func:`~lagesh.app.compare.compare`).

It imports :mod:`lagesh.analysis` and :mod:`lagesh.models`, never Qt,
:mod:`lagesh.gui` or :mod:`lagesh.cli`; nothing below it imports it.
"""
