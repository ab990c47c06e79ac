"""Uncertain parameters: how likely the gear shimmies, and which parameters drive it.

* :mod:`~lagesh.analysis.uncertainty.distributions` — ``NAME=DIST`` specifications
  (``uniform:LO:HI``, ``normal:MEAN:SD``, ``pm:P%``), checked against the
  parameter's allowed values, and the map from the unit cube to values;
* :mod:`~lagesh.analysis.uncertainty.robust` — the probability of linear
  instability along a swept parameter, with its confidence interval, the worst
  case over the samples and Sobol' sensitivity indices (:func:`iter_robust_sweep`);
* :mod:`~lagesh.analysis.uncertainty.probability_map` — the probability of
  shimmy over a map plane (:func:`iter_probability_map`).

Builds on :mod:`lagesh.analysis.stability` only (its verdicts on arrays of
parameters); nothing else in the analysis depends on it.
"""
