"""Nonlinear amplitude maps: the batched integrator against one limit_cycle run per point.

Run: ``python benchmarks/bench_amplitude.py [--quick]``. For the thesis's
``1dof`` over e 0…0.3 m × V 1…200 m/s on a 100 × 100 grid (2 worker
processes, the default settle rule: ψ0 = 0.1 rad, t_max = 30 s), at the
default Fz = 9000 N (the issue's done-when command) and at Fz = 10 kN, it
prints

* the wall time of the whole map and the points per second — target:
  under 60 s on this 2-core machine;
* the agreement with ``limit_cycle`` (one DOP853 run per point: the compiled integrator where the model has kernels, else scipy's solve_ivp) at
  ten grid points sampled across the verdicts: verdicts equal, largest
  relative difference of the cycle amplitudes — target: within 1 %;
* what the map would take point by point: the sampled ``limit_cycle`` runs'
  seconds per simulated second, times the whole grid's simulated seconds
  (known from the map), over the same two workers.

``--quick``: a 40 × 40 grid and five sampled points (a smoke run).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lagesh.analysis.dynamics.amplitude_map import AmplitudeMap, amplitude_map
from lagesh.analysis.dynamics.limit_cycle import limit_cycle
from lagesh.analysis.sweep import GridAxis
from lagesh.models import get_model

WORKERS = 2
TARGET_S = 60.0


def sample(result: AmplitudeMap, n: int, seed: int = 0) -> list[tuple[int, int]]:
    """About ``n`` grid points: cycles, decays and points that do not settle, in proportion
    to what is interesting (at least one of each verdict present), reproducibly."""
    rng = np.random.default_rng(seed)
    status = result.status
    share = {"limit cycle": 0.4, "decayed": 0.4, "not settled": 0.2, "diverged": 0.1}
    picks: list[tuple[int, int]] = []
    for verdict, f in share.items():
        where = np.argwhere(status == verdict)
        if len(where) == 0:
            continue
        k = max(1, round(f * n))
        for i in rng.choice(len(where), size=min(k, len(where)), replace=False):
            picks.append((int(where[i][0]), int(where[i][1])))
    return picks[:n] if len(picks) > n else picks


def bench(Fz: float, n: int, points: int) -> None:
    m = get_model("1dof")
    params = m.defaults(Fz=Fz)
    x, y = GridAxis("e", 0.0, 0.3, n), GridAxis("V", 1.0, 200.0, n)
    t0 = time.perf_counter()
    result = amplitude_map(m, params, x, y, workers=WORKERS)
    wall = time.perf_counter() - t0
    counts = ", ".join(f"{k} {v}" for k, v in result.counts().items())
    print(f"1dof, Fz = {Fz:g} N, {x.text()} × {y.text()} ({result.n_points:,} points), "
          f"{WORKERS} workers:")
    print(f"  batched map: {wall:.1f} s, {result.n_points / wall:.0f} points/s "
          f"({counts}); target < {TARGET_S:g} s: {'meets' if wall < TARGET_S else 'MISSES'} it")
    print(f"  {'e (m)':>7} {'V (m/s)':>8}  {'batched':<12} {'limit_cycle':<12} "
          f"{'amp batched':>12} {'amp 1 run':>13} {'rel diff':>9} {'run (s)':>8} "
          f"{'1 run (s)':>13}")
    worst, agree, spent, simulated = 0.0, 0, 0.0, 0.0
    picks = sample(result, points)
    for i, j in picks:
        e, V = float(x.values[j]), float(y.values[i])
        t1 = time.perf_counter()
        one = limit_cycle(m, params.replace(e=e, V=V), result.rule)
        spent += time.perf_counter() - t1
        simulated += one.t_run
        mine = str(result.status[i, j])
        agree += mine == one.status
        a = float(result.amplitude[i, j])
        rel = abs(a - one.amplitude) / one.amplitude if one.status == "limit cycle" else 0.0
        if one.status == "limit cycle" and mine == "limit cycle":
            worst = max(worst, rel)
        amp = (lambda v: "" if np.isnan(v) else f"{v:.6f}")
        print(f"  {e:>7.4f} {V:>8.2f}  {mine:<12} {one.status:<12} {amp(a):>12} "
              f"{amp(one.amplitude):>13} {rel:>9.1e} {one.t_run:>8g} "
              f"{time.perf_counter() - t1:>13.2f}")
    print(f"  agreement: {agree}/{len(picks)} verdicts equal; cycle amplitudes within "
          f"{100 * worst:.2g} % (target 1 %: {'meets' if worst <= 0.01 else 'MISSES'} it)")
    per_second = spent / max(simulated, 1e-9)
    estimate = per_second * float(result.cycles.t_run.sum()) / WORKERS
    print(f"  one limit_cycle run per point instead: {per_second:.3f} s per simulated second × "
          f"{result.cycles.t_run.sum():,.0f} s simulated / {WORKERS} workers ≈ "
          f"{estimate:.0f} s ({estimate / wall:.0f}× the batched map)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="40 × 40 grid, five points")
    args = parser.parse_args()
    n, points = (40, 5) if args.quick else (100, 10)
    for Fz in (9000.0, 10000.0):
        bench(Fz, n, points)


if __name__ == "__main__":
    main()
