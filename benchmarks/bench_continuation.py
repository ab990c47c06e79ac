"""Limit cycles by continuation against the simulation sweep, side by side in one run.

Run: ``python benchmarks/bench_continuation.py``. It times

* ``dst7`` at phi = 0.2456 rad over V 0.5…98.6 m/s (the issue's case) with the
  steps capped so that the main branch has 200 cycles — target: the whole
  run (every Hopf point, every branch) under 20 s on this 2-core machine;
* the thesis's ``1dof`` at e = 0.1325 m, Fz = 10 kN over V 1…200 m/s: the
  continuation against today's 50-point simulation sweep of the same range
  (``lagesh bifurcation``'s default, 2 worker processes) — target: at least
  10× faster — and how far the two agree where both see a stable cycle.

Each time is the best of two runs.
"""

from __future__ import annotations

import time

import numpy as np

from lagesh.analysis.dynamics.continuation import ContinuationSettings, continuation
from lagesh.analysis.dynamics.limit_cycle import bifurcation
from lagesh.analysis.sweep import GridAxis
from lagesh.models import get_model


def best_of(n: int, fn):  # type: ignore[no-untyped-def]
    times, result = [], None
    for _ in range(n):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return min(times), result


def dst7() -> None:
    m = get_model("dst7")
    p = m.defaults().replace(phi=0.2456)
    settings = ContinuationSettings(step=0.002, step_max=0.002, max_points=200)
    t, r = best_of(2, lambda: continuation(m, p, "V", 0.5, 98.6, settings))
    print(f"dst7, phi = 0.2456 rad, V 0.5–98.6 m/s, steps ≤ {settings.step_max}: "
          f"{len(r.hopf)} Hopf points, whole run {t:.2f} s")
    for b in r.relevant_branches:
        print(f"  branch from V = {b.hopf.value:.4g} m/s: {len(b.points)} cycles in "
              f"{b.seconds:.2f} s ({b.seconds / len(b.points) * 1e3:.0f} ms a cycle)")
    full = [b for b in r.relevant_branches if len(b.points) >= 200]
    ok = bool(full) and all(b.seconds < 20 for b in full)
    print(f"  target, a 200-point branch in < 20 s: {'meets' if ok else 'MISSES'} it")


def one_dof() -> None:
    m = get_model("1dof")
    p = m.defaults().replace(e=0.1325, Fz=10000.0)
    t_c, r = best_of(2, lambda: continuation(m, p, "V", 1.0, 200.0))
    sweep = GridAxis("V", 1.0, 200.0, 50)
    t_s, b = best_of(2, lambda: bifurcation(m, p, sweep, workers=2))
    print("1dof, e = 0.1325 m, Fz = 10 kN, V 1–200 m/s:")
    print(f"  continuation: {t_c:.2f} s ({sum(len(x.points) for x in r.relevant_branches)} "
          f"cycles, stable and unstable)")
    print(f"  simulation sweep, 50 points, 2 workers: {t_s:.2f} s")
    ratio = t_s / t_c
    print(f"  continuation {ratio:.1f}× faster (target ≥ 10×): "
          f"{'meets' if ratio >= 10 else 'MISSES'} the target")
    # Agreement: the continued stable amplitude (a finer branch, so that interpolating
    # between its cycles adds little), at the sweep's values.
    fine = continuation(m, p, "V", 1.0, 200.0, ContinuationSettings(step_max=0.01))
    branch = fine.relevant_branches[0]
    stable = sorted((c.value, c.amplitude) for c in branch.points if c.stable)
    v, a = np.array(stable).T
    cyc = b.status == "limit cycle"
    inside = cyc & (b.values >= v.min()) & (b.values <= v.max())
    rel = np.abs(np.interp(b.values[inside], v, a) / b.amplitude[inside] - 1)
    worst = int(np.argmax(rel))
    print(f"  agreement at the {int(inside.sum())} swept limit cycles inside the branch: "
          f"median amplitude difference {100 * np.median(rel):.2f} %, largest "
          f"{100 * rel[worst]:.2f} % at V = {b.values[inside][worst]:.4g} m/s (amplitude "
          f"{b.amplitude[inside][worst]:.4g} rad; simulation settled to "
          f"{100 * b.rule.tolerance:g} % a window)")


if __name__ == "__main__":
    dst7()
    one_dof()
