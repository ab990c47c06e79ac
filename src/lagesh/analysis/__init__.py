"""Pure analysis (no Qt, no pyplot), one subpackage per concern.

* :mod:`lagesh.analysis.stability` — Routh–Hurwitz, verdicts, maps, boundaries,
  critical values, studies;
* :mod:`lagesh.analysis.dynamics` — simulation, limit cycles, bifurcation sweeps;
* :mod:`lagesh.analysis.control` — controller designs, figures of merit, envelopes.

Shared by all three: :mod:`lagesh.analysis.sweep` (swept parameters) and
:mod:`lagesh.analysis.progress` (progress generators). Each layer imports only
the ones below it: control → dynamics → stability.
"""
