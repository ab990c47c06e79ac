"""Pure analysis (no Qt, no pyplot), one subpackage per concern; every analysis takes the
model as a value (:class:`~lagesh.models.GearModel`).

* :mod:`lagesh.analysis.stability` — Routh–Hurwitz, verdicts, maps, boundaries,
  critical values, mode tracks, studies;
* :mod:`lagesh.analysis.uncertainty` — the probability of shimmy with uncertain
  parameters, its worst case and sensitivities (on stability only);
* :mod:`lagesh.analysis.integration` — the one way to integrate the equations
  of motion and to judge what a motion does;
* :mod:`lagesh.analysis.dynamics` — simulation, limit cycles, bifurcation sweeps;
* :mod:`lagesh.analysis.control` — controller designs, figures of merit, envelopes.

Shared by all: :mod:`lagesh.analysis.sweep` (swept parameters: grid axes,
ranges, planes), :mod:`lagesh.analysis.progress` (progress generators) and
:mod:`lagesh.analysis.parallel` (pieces of work on worker processes or a
cluster). The layers import only the ones below them: control → dynamics →
stability.
"""
