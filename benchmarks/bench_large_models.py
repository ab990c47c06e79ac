"""Benchmark: gear-sized models (10, 20, 40 states) — compile, poles, and a stability map
by the certified block method against batched eigenvalues on the full grid.

    python benchmarks/bench_large_models.py [--quick]

The models are the test suite's constructed linear models (tests/support/constructed.py:
A = T·blockdiag(modes)·T⁻¹, modes 1–60 Hz, real parts affine in V and e, eigenvalues
known exactly), written as model files. For each size, measured side by side in one run:

* compile: ``load_model_file`` of the fresh file (parse, check, Jacobian, lambdify);
* poles: ``lagesh poles --model FILE`` in a fresh process (start-up, compile, the point
  verdict) and, in this process, ``point_stability`` on the compiled model;
* map: ``stability_map(..., method="eigen")`` — the certified block method for these
  sizes — on the e–V plane, 1000 × 1000 for 10 and 20 states, 500 × 500 for 40;
* batched eigenvalues: ``grid_stability(..., "eigen")`` (one ``numpy.linalg.eigvals``
  call per chunk, the eigenvalue map of small models) timed on a sample of the grid's
  rows and extrapolated to the full grid (the full run takes minutes);
* agreement: the certified map against the batched eigenvalues on the sampled rows
  (every point), and against the known eigenvalues on the whole grid at every point off
  a 1e-6 band (no mode's real part within 1e-6 of its frequency of zero).

Targets (issue 17): compile + poles of the 40-state file < 5 s; the 20-state
1000 × 1000 map < 10 s and ≥ 5 × faster than batched eigenvalues; the same verdict at
every point off the band. Exits with status 1 if agreement or a target fails. The load
average is printed: other work on the machine slows every column alike.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SIZES = {10: 1000, 20: 1000, 40: 500}
SAMPLE_ROWS = {10: 16, 20: 8, 40: 4}
SEEDS = {10: 0, 20: 0, 40: 0}


def lagesh_poles(path: Path) -> float:
    exe = Path(sys.executable).with_name("lagesh")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "lagesh"]
    t = time.perf_counter()
    subprocess.run(cmd + ["poles", "--model", str(path)], check=True, capture_output=True)
    return time.perf_counter() - t


def measure(n: int, points: int, rows: int, folder: Path) -> dict[str, object]:
    from tests.support.constructed import constructed_model

    from lagesh.analysis.stability.maps import stability_map
    from lagesh.analysis.stability.verdict import grid_stability, point_stability
    from lagesh.analysis.sweep import GridAxis
    from lagesh.models import load_model_file

    cm = constructed_model(n, SEEDS[n], name=f"bench{n}")
    path = cm.write(folder)
    t = time.perf_counter()
    m = load_model_file(path)
    compile_s = time.perf_counter() - t
    poles_cli = lagesh_poles(path)
    t = time.perf_counter()
    point_stability(m, m.defaults())
    poles_s = time.perf_counter() - t

    x, y = GridAxis("e", -0.3, 0.3, points), GridAxis("V", 0.0, 200.0, points)
    t = time.perf_counter()
    result = stability_map(m, m.defaults(), x, y, "eigen")
    map_s = time.perf_counter() - t
    stats = result.extras["certified"]

    picked = np.unique(np.linspace(0, y.n - 1, rows).round().astype(int))
    grid = m.defaults().replace(e=x.values[None, :], V=y.values[picked, None])
    t = time.perf_counter()
    ref = grid_stability(m, grid, "eigen")
    eig_s = (time.perf_counter() - t) * y.n / picked.size
    same_rows = int(np.count_nonzero(ref.stable == result.stable[picked]))
    same_roots = int(np.count_nonzero(ref.unstable_roots == result.unstable_roots[picked]))

    E, V = np.meshgrid(x.values, y.values)
    off = ~cm.near_boundary(V, E, rtol=1e-6)
    wrong = int(np.count_nonzero((result.stable != cm.stable(V, E)) & off))
    return {"n": n, "points": points, "compile": compile_s, "poles_cli": poles_cli,
            "poles": poles_s, "map": map_s, "eig": eig_s, "rows": picked.size,
            "same_rows": same_rows, "same_roots": same_roots, "row_points": ref.stable.size,
            "off": int(off.sum()), "wrong": wrong, "eigen_points": stats["eigen_points"],
            "direct": stats["direct"], "stable": result.stable_percent}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="a quarter of the points per axis (a smoke run; targets not judged)")
    args = ap.parse_args()
    load = os.getloadavg()
    print(f"bench_large_models: {os.cpu_count()} CPUs, load average "
          f"{load[0]:.1f} {load[1]:.1f} {load[2]:.1f}; numpy {np.__version__}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n, points in SIZES.items():
            points = points // 4 if args.quick else points
            r = measure(n, points, SAMPLE_ROWS[n], Path(tmp))
            rows.append(r)
            print(f"  n = {n}: done ({r['map']:.1f} s map)", flush=True)
    print()
    print(f"{'states':>6} {'grid':>11} {'compile':>8} {'poles':>8} {'lagesh poles':>13} "
          f"{'certified map':>14} {'batched eig*':>13} {'ratio':>6} {'eig pts':>8} "
          f"{'agree (rows)':>14} {'wrong off 1e-6':>15}")
    for r in rows:
        p = r["points"]
        print(f"{r['n']:>6} {f'{p}×{p}':>11} {r['compile']:>7.2f}s {r['poles']:>7.3f}s "
              f"{r['poles_cli']:>12.2f}s {r['map']:>13.2f}s {r['eig']:>12.1f}s "
              f"{r['eig'] / r['map']:>5.1f}× {100 * r['eigen_points'] / p ** 2:>7.2f}% "
              f"{r['same_rows']:>6}/{r['row_points']:<7} {r['wrong']:>6} of {r['off']:,}")
    print("\n* batched eigenvalues timed on " + ", ".join(
        f"{r['rows']} rows ({r['n']} states)" for r in rows)
        + " of the grid and extrapolated to all rows; 'agree (rows)': the certified verdict "
          "equals theirs on those rows; 'eig pts': share of the points whose eigenvalues the "
          "certified method computed (block centres and directly decided points).")
    failed = [r for r in rows if r["wrong"] or r["same_rows"] != r["row_points"]]
    if args.quick:
        return 1 if failed else 0
    r20 = next(r for r in rows if r["n"] == 20)
    r40 = next(r for r in rows if r["n"] == 40)
    targets = [
        ("compile + poles of the 40-state file < 5 s (fresh process)",
         r40["poles_cli"] < 5.0, f"{r40['poles_cli']:.2f} s"),
        ("20-state 1000×1000 map < 10 s", r20["map"] < 10.0, f"{r20['map']:.2f} s"),
        ("20-state map ≥ 5× faster than batched eigenvalues", r20["eig"] / r20["map"] >= 5.0,
         f"{r20['eig'] / r20['map']:.1f}×"),
        ("same verdict as the eigenvalues off the 1e-6 band", not failed,
         "yes" if not failed else "NO"),
    ]
    print()
    for text, ok, value in targets:
        print(f"  {'met' if ok else 'NOT MET':>7}: {text} — {value}")
    return 0 if all(ok for _, ok, _ in targets) else 1


if __name__ == "__main__":
    sys.exit(main())
