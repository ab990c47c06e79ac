"""Uncertain parameters: how likely the gear shimmies, and which parameters drive it.

* :mod:`~lagesh.analysis.uncertainty.distributions` — ``NAME=DIST`` specifications
  (``uniform:LO:HI``, ``normal:MEAN:SD``, ``pm:P%``), checked against the
  parameter's allowed values, and the map from the unit cube to values;
* :mod:`~lagesh.analysis.uncertainty.robust` — the probability of linear
  instability along a swept parameter, with its confidence interval, the worst
  case over the samples and Sobol' sensitivity indices
  (:func:`~.robust.iter_robust_sweep`);
* :mod:`~lagesh.analysis.uncertainty.probability_map` — the probability of
  shimmy over a map plane (:func:`~.probability_map.iter_probability_map`);
* :mod:`~lagesh.analysis.uncertainty.verdicts` — what both share: the verdicts
  on many samples at once, their chunks, the Wilson interval;
  :mod:`~lagesh.analysis.uncertainty.worst_case` — the robust sweep's exact
  worst case.

Builds on :mod:`lagesh.analysis.stability` only (its verdicts on arrays of
parameters); nothing else in the analysis depends on it.
"""
