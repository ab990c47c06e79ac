"""Amplitude maps by tracking cycles (``--method track``) against simulating every point.

Run: ``python benchmarks/bench_amplitude_map.py [--quick] [--every K]``. For the
issue's map — ``1dof``, Fz = 19 kN, e 0…0.3 m × V 1…200 m/s on a 100 × 100
grid, the default settle rule (ψ0 = 0.1 rad, t_max = 30 s), 2 workers — it
runs both methods in one process, back to back, and prints side by side

* the wall time of each and their ratio (target: track ≤ 10 s);
* what the track map did: points tracked by shooting, points simulated
  (and why), its own split of track / simulate seconds;
* the agreement: verdicts equal point by point, and the largest and median
  relative difference of the amplitudes where both report a limit cycle.

``--every K``: the simulation map only on every K-th row (said so in the
output; its time is then scaled by K — an estimate, since a batch's cost per
point is not constant — and the agreement is over those rows).
``--quick``: a 30 × 30 grid.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lagesh.analysis.dynamics.amplitude_map import amplitude_map
from lagesh.analysis.dynamics.amplitude_track import track_map
from lagesh.analysis.sweep import GridAxis
from lagesh.models import get_model

WORKERS = 2
TARGET_S = 10.0


def bench(Fz: float, n: int, every: int) -> None:
    m = get_model("1dof")
    params = m.defaults(Fz=Fz)
    x, y = GridAxis("e", 0.0, 0.3, n), GridAxis("V", 1.0, 200.0, n)
    t0 = time.perf_counter()
    tr = track_map(m, params, x, y, workers=WORKERS)
    t_track = time.perf_counter() - t0
    if every > 1:
        rows = np.arange(0, n, every)
        y_sim = GridAxis("V", float(y.values[rows[0]]), float(y.values[rows[-1]]), rows.size)
        assert np.allclose(y_sim.values, y.values[rows])
    else:
        rows, y_sim = np.arange(n), y
    t0 = time.perf_counter()
    sim = amplitude_map(m, params, x, y_sim, workers=WORKERS)
    t_sim_run = time.perf_counter() - t0
    t_sim = t_sim_run * every
    nt = tr.notes
    print(f"1dof, Fz = {Fz:g} N, {x.text()} × {y.text()} ({tr.n_points:,} points), "
          f"{WORKERS} workers, default settle rule:")
    what = ("" if every == 1 else
            f" (run on every {every}th row, {sim.n_points:,} points, {t_sim_run:.1f} s; "
            f"scaled ×{every}: an estimate)")
    print(f"  simulate: {t_sim:7.1f} s{what}")
    print(f"  track:    {t_track:7.1f} s  (tracking {nt['seconds_track']:.1f} s, simulating "
          f"{nt['seconds_simulate']:.1f} s); target ≤ {TARGET_S:g} s: "
          f"{'meets' if t_track <= TARGET_S else 'MISSES'} it")
    print(f"  ratio simulate / track: {t_sim / t_track:.1f}×")
    print(f"  track: {nt['tracked']:,} points tracked, {nt['simulated']:,} simulated "
          f"(seeded rows by simulation {nt['seeds']}, waves {nt['waves']}, Newton failed "
          f"{nt['newton_failed']}, a multiplier near 1 {nt['near_one']}, stable cycle beside "
          f"a stable equilibrium {nt['beside_stable']})")
    print(f"  Newton iterations a point: along the fronts "
          f"{nt['newton_front'] / max(nt['points_front'], 1):.2f} ({nt['points_front']:,} "
          f"points), in the columns between {nt['newton_between'] / max(nt['points_between'], 1):.2f}"
          f" ({nt['points_between']:,} points)")
    a_code, b_code = tr.code[rows], sim.code
    equal = int(np.count_nonzero(a_code == b_code))
    print(f"  verdicts equal: {equal:,} / {b_code.size:,}")
    for i, j in np.argwhere(a_code != b_code)[:10]:
        print(f"    differ at e = {x.values[j]:.4f}, V = {y_sim.values[i]:.2f}: track "
              f"{tr.status[rows][i, j]}, simulate {sim.status[i, j]}")
    both = (a_code == 0) & (b_code == 0)
    if np.any(both):
        rel = np.abs(tr.amplitude[rows][both] - sim.amplitude[both]) / sim.amplitude[both]
        tracked = (tr.cycles.t_run[rows] == 0)[both]
        print(f"  amplitudes where both report a cycle ({int(both.sum()):,}): relative "
              f"difference median {np.median(rel):.1e}, largest {rel.max():.1e} "
              f"(at tracked points {rel[tracked].max() if tracked.any() else 0:.1e})")
        i, j = np.argwhere(both)[int(np.argmax(rel))]
        print(f"  largest at e = {x.values[j]:.4f}, V = {y_sim.values[i]:.2f}: track "
              f"{tr.amplitude[rows][i, j]:.6g} rad, simulate {sim.amplitude[i, j]:.6g} rad "
              f"(simulated {sim.cycles.t_run[i, j]:g} s); "
              f"{int(np.count_nonzero(rel > 5e-3))} points beyond the rule's tolerance 5e-3")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="30 × 30 grid")
    parser.add_argument("--every", type=int, default=1, metavar="K",
                        help="simulate only every K-th row (default 1: all)")
    args = parser.parse_args()
    bench(19000.0, 30 if args.quick else 100, args.every)


if __name__ == "__main__":
    main()
