"""One way to integrate the models' equations of motion, and to judge what a motion does.

* :mod:`~lagesh.analysis.integration.settings` — :class:`IntegrationSettings`
  (DOP853's tolerances, fit for ≈ 50 Hz lightly damped modes) and its presets;
* :mod:`~lagesh.analysis.integration.solve` — :func:`integrate`, the one
  wrapper over ``solve_ivp`` (a failure raises
  :class:`~lagesh.errors.IntegrationError`);
* :mod:`~lagesh.analysis.integration.amplitude` — the one definition of a
  cycle's amplitude (and its frequency);
* :mod:`~lagesh.analysis.integration.verdict` — the settle rule and the
  verdicts (strings; integer codes only as an array encoding);
* :mod:`~lagesh.analysis.integration.batched` — many operating points at
  once with a batched DOP853 (:mod:`~lagesh.analysis.integration.dopri`,
  right-hand sides from :mod:`~lagesh.analysis.integration.batch_rhs`).

This package's own names are light (no scipy until :func:`integrate` runs);
the batched integrator is imported from its module.
"""

from lagesh.analysis.integration.amplitude import cycle_frequency, peak_amplitude, peak_amplitudes
from lagesh.analysis.integration.settings import (
    BATCHED,
    SHOOTING,
    TIME_HISTORY,
    IntegrationSettings,
)
from lagesh.analysis.integration.solve import integrate
from lagesh.analysis.integration.verdict import (
    SETTLED,
    STATUSES,
    VERDICTS,
    SettleRule,
    judge,
    verdict_names,
)
from lagesh.errors import IntegrationError

__all__ = ["BATCHED", "SETTLED", "SHOOTING", "STATUSES", "TIME_HISTORY", "VERDICTS",
           "IntegrationError", "IntegrationSettings", "SettleRule", "cycle_frequency",
           "integrate", "judge", "peak_amplitude", "peak_amplitudes", "verdict_names"]
