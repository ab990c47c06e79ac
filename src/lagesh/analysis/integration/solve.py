"""One way to integrate an ODE over a time span: DOP853 under :class:`IntegrationSettings`.

:func:`integrate` is ``scipy.integrate.solve_ivp`` with the method and the
tolerances fixed by the settings, and a failure (the step size fell below
what the tolerances need, a non-finite right-hand side) raised as
:class:`~lagesh.errors.IntegrationError` rather than returned in a status.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lagesh.analysis.integration.settings import TIME_HISTORY, IntegrationSettings
from lagesh.errors import IntegrationError


def integrate(rhs: Callable[[float, NDArray[np.float64]], Any], t_span: tuple[float, float],
              y0: ArrayLike, settings: IntegrationSettings = TIME_HISTORY, *,
              t_eval: NDArray[np.float64] | None = None,
              events: Callable[..., float] | Sequence[Callable[..., float]] | None = None,
              ) -> Any:
    """Integrate y' = rhs(t, y) over ``t_span`` from ``y0`` with DOP853.

    Parameters
    ----------
    rhs
        The right-hand side f(t, y) → dy/dt.
    t_span
        (t0, t1) in s.
    y0
        The initial state.
    settings
        Tolerances and the largest step.
    t_eval
        Times (s) to sample the solution at; None: the steps taken.
    events
        solve_ivp's event functions (a terminal one ends the run with status 1).

    Returns
    -------
    scipy's ``OdeResult``: ``t``, ``y`` (states × samples), ``status`` (0 reached
    the end, 1 a terminal event), ``message``.

    Raises
    ------
    IntegrationError
        When the integrator failed (solve_ivp's status −1).
    """
    import scipy.integrate  # (here: the modules that import this one stay light)

    sol = scipy.integrate.solve_ivp(
        rhs, (float(t_span[0]), float(t_span[1])), y0, method="DOP853", t_eval=t_eval,
        rtol=settings.rtol, atol=settings.atol, max_step=settings.max_step, events=events)
    if sol.status == -1:
        raise IntegrationError(f"integration failed: {sol.message}")
    return sol
