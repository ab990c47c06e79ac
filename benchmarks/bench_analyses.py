"""Benchmark of the beyond-the-thesis analyses against issue 4's targets.

Run: ``python benchmarks/bench_analyses.py``. In one run it times

* a 1000 × 1000 stability map (Routh–Hurwitz) plus its exact boundary,
  both models (target: under 2 s together);
* a critical-speed search over V = 1…200 m/s, both models (target: under 0.5 s);
* a 50-point bifurcation sweep of the nonlinear model over V = 1…200 m/s on
  two worker processes, both models (target: under 60 s),

and prints the measured figures beside the targets.
"""

from __future__ import annotations

import os
import time

from lagesh.analysis.dynamics.limit_cycle import bifurcation
from lagesh.analysis.stability.boundary import map_boundary
from lagesh.analysis.stability.critical import critical_values
from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.sweep import GridAxis
from lagesh.models import GearParameters, get_model

SHIMMY = GearParameters(e=0.1325)  # a gear that shimmies between about 88 and 121 m/s


def best_of(n: int, fn):  # type: ignore[no-untyped-def]
    times, result = [], None
    for _ in range(n):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return min(times), result


def main() -> None:
    print(f"LaGeSh beyond-the-thesis benchmark ({os.cpu_count()} CPUs)\n")
    rows = []
    x, y = GridAxis("e", -0.1, 0.4, 1000), GridAxis("V", 1.0, 200.0, 1000)
    params = GearParameters(Fz=10000.0)
    for model in ("1dof", "2dof"):
        t_map, m = best_of(3, lambda model=model: stability_map(get_model(model), params, x, y, "routh"))
        t_bnd, b = best_of(3, lambda m=m: map_boundary(m))
        pts = sum(b.counts().values())
        measured = (f"{t_map:.2f} s map + {t_bnd:.2f} s boundary = {t_map + t_bnd:.2f} s "
                    f"({pts} boundary points)")
        rows.append((f"{model} 1000×1000 map + exact boundary", measured, "< 2 s",
                     t_map + t_bnd < 2.0))
    for model in ("1dof", "2dof"):
        t_crit, r = best_of(5, lambda model=model: critical_values(get_model(model), SHIMMY, "V", 1.0,
                                                                 200.0))
        vals = ", ".join(f"{c.value:.6f}" for c in r.crossings)
        rows.append((f"{model} critical speeds V = 1…200 m/s",
                     f"{t_crit * 1000:.1f} ms (V = {vals} m/s)", "< 0.5 s", t_crit < 0.5))
    for model in ("1dof", "2dof"):
        t0 = time.perf_counter()
        bif = bifurcation(get_model(model), SHIMMY, GridAxis("V", 1.0, 200.0, 50), workers=2)
        t_bif = time.perf_counter() - t0
        counts = ", ".join(f"{n} {k}" for k, n in bif.counts().items() if n)
        rows.append((f"{model} 50-point bifurcation, 2 workers",
                     f"{t_bif:.1f} s ({counts})", "< 60 s", t_bif < 60.0))
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    print(f"{'case':<{w0}}  {'measured':<{w1}}  {'target':<7}  met")
    for name, measured, target, ok in rows:
        print(f"{name:<{w0}}  {measured:<{w1}}  {target:<7}  {'yes' if ok else 'NO'}")


if __name__ == "__main__":
    main()
