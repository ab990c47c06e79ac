"""Describing-function maps (``lagesh describing-map``) against the tracked amplitude map.

Run: ``python benchmarks/bench_describing_map.py [--quick]``. On the issue's plane — ``1dof``,
Fz = 19 kN, e 0…0.3 m × V 1…200 m/s, 100 × 100 points — it runs in one process, back to back:

* the describing-function map at the defaults (80 amplitudes, 256 samples per period) in one
  process and on 2 worker processes, and at 64 samples per period (2 workers), with the wall
  time per point;
* the amplitude map by tracking cycles (``--method track``, 2 workers), the fastest way LaGeSh
  has to the settled amplitudes, and the ratio of the times;
* the agreement: where both report a cycle (or none), and the relative difference of the
  amplitudes where both do (the prediction is the first harmonic of ψ, the map max ψ), and of
  the 64-sample map against the 256-sample one.

``--quick``: a 30 × 30 grid.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lagesh.analysis.dynamics.amplitude_track import track_map
from lagesh.analysis.dynamics.describing import DescribingSettings
from lagesh.analysis.dynamics.describing_map import GROWS, describing_map
from lagesh.analysis.integration.verdict import LIMIT_CYCLE
from lagesh.analysis.sweep import GridAxis
from lagesh.models import get_model

WORKERS = 2


def bench(Fz: float, n: int) -> None:
    m = get_model("1dof")
    params = m.defaults(Fz=Fz)
    x, y = GridAxis("e", 0.0, 0.3, n), GridAxis("V", 1.0, 200.0, n)
    describing_map(m, params, GridAxis("e", 0.1, 0.2, 2), GridAxis("V", 80, 120, 2))  # warm
    t0 = time.perf_counter()
    df1 = describing_map(m, params, x, y)
    t_df1 = time.perf_counter() - t0
    t0 = time.perf_counter()
    df = describing_map(m, params, x, y, workers=WORKERS)
    t_df = time.perf_counter() - t0
    t0 = time.perf_counter()
    df64 = describing_map(m, params, x, y, DescribingSettings(samples=64), workers=WORKERS)
    t_df64 = time.perf_counter() - t0
    t0 = time.perf_counter()
    tr = track_map(m, params, x, y, workers=WORKERS)
    t_tr = time.perf_counter() - t0
    N = x.n * y.n
    print(f"1dof, Fz = {Fz:g} N, {x.text()} × {y.text()} ({N:,} points):")
    print(f"  describing map, 256 samples, 1 process: {t_df1:7.1f} s "
          f"({1e3 * t_df1 / N:.2f} ms/point, {df1.notes['chunks']} chunks of ≤ "
          f"{df1.notes['chunk_points']} points)")
    print(f"  describing map, 256 samples, {WORKERS} workers: {t_df:7.1f} s "
          f"({1e3 * t_df / N:.2f} ms/point, {df.notes['chunks']} chunks; "
          f"{t_df1 / t_df:.2f}× faster than 1)")
    same = bool(np.array_equal(df.code, df1.code))
    rel1 = np.nanmax(np.abs(df.amplitude / df1.amplitude - 1))
    print(f"    the two: verdicts equal {same}, amplitudes at most {rel1:.1e} apart")
    print(f"  describing map,  64 samples, {WORKERS} workers: {t_df64:7.1f} s "
          f"({1e3 * t_df64 / N:.2f} ms/point)")
    print(f"  amplitude map (track, {WORKERS} workers): {t_tr:7.1f} s")
    print(f"  ratio track / describing: {t_tr / t_df:.2f}× (256 samples), "
          f"{t_tr / t_df64:.2f}× (64 samples)")
    sim_cycle = tr.code == LIMIT_CYCLE
    df_cycle = np.isfinite(df.amplitude)
    agree = int(np.count_nonzero(sim_cycle == df_cycle))
    print(f"  cycle / no cycle the same: {agree:,} / {N:,} points "
          f"({int(np.count_nonzero(df_cycle & ~sim_cycle))} predicted where the map has none, "
          f"{int(np.count_nonzero(sim_cycle & ~df_cycle))} the other way, of them "
          f"{int(np.count_nonzero(sim_cycle & (df.code == GROWS)))} where oscillations grow "
          f"at every amplitude up to {df.settings.amplitude_hi:g} rad: a larger cycle)")
    both = sim_cycle & df_cycle
    if both.any():
        rel = np.abs(df.amplitude[both] / tr.amplitude[both] - 1)
        fr = np.abs(df.frequency_hz[both] / tr.frequency_hz[both] - 1)
        print(f"  where both have a cycle ({int(both.sum()):,}): amplitude differs by median "
              f"{100 * np.median(rel):.3f} %, at most {100 * rel.max():.3f} %; frequency at "
              f"most {100 * fr.max():.4f} %")
    same = np.isfinite(df64.amplitude) == df_cycle
    rel64 = np.abs(df64.amplitude[df_cycle & same] / df.amplitude[df_cycle & same] - 1)
    print(f"  64 against 256 samples: verdicts equal at {int(same.sum()):,} / {N:,}, amplitude "
          f"at most {100 * rel64.max() if rel64.size else 0:.2e} % apart")
    print(f"  bistable points predicted: {int(df.bistable.sum())} (the map: "
          f"{int(np.count_nonzero(sim_cycle & tr.cycles.linear_stable))})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="30 × 30 grid")
    args = parser.parse_args()
    bench(19000.0, 30 if args.quick else 100)


if __name__ == "__main__":
    main()
