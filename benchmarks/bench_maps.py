"""Benchmark: a 1000 × 1000 stability map of the 2-DOF model, three ways.

    python benchmarks/bench_maps.py

(a) a per-point loop over python-control (``ct.ss`` + ``poles()``), timed on
    a random subsample of points and extrapolated to the million;
(b) batched numpy eigenvalues — lagesh's ``stability_map(..., method="eigen")``;
(c) lagesh's Routh–Hurwitz path on the closed-form characteristic
    polynomial — ``stability_map(..., method="routh")``.

The grid is the thesis's e–V plane (e −0.1…0.4 m, V 1…200 m/s), every other
parameter at its default. Prints points per second, the time
ratios, the peak memory of (c) (measured in a fresh interpreter), whether
the three agree on the subsample, and the issue's targets: (c) at least
10 × faster than (b), under 1 s for the million points, peak memory under
1 GiB. Exits with status 1 if a target or the agreement check fails.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
import tracemalloc

import numpy as np

N_X = N_Y = 1000
SUBSAMPLE = 2000
SEED = 20240601
GiB = 1 << 30


def grid_axes():
    from lagesh.analysis.sweep import GridAxis

    return GridAxis("e", -0.1, 0.4, N_X), GridAxis("V", 1.0, 200.0, N_Y)


def routh_map():
    from lagesh.analysis.stability.maps import stability_map
    from lagesh.models import GearParameters, get_model

    x, y = grid_axes()
    return stability_map(get_model("2dof"), GearParameters(), x, y, "routh")


def peak_rss() -> int:
    """This process's peak resident set size (bytes).

    VmHWM belongs to the process's own address space; ru_maxrss on Linux
    also carries the parent's high-water mark across fork + exec, so it is
    only the fallback.
    """
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def memory_child() -> None:
    """Run (c) once in this fresh process and report its memory use as JSON."""
    import lagesh.analysis.stability.maps  # noqa: F401  (imports are not the map's cost)

    before = peak_rss()
    tracemalloc.start()
    result = routh_map()
    _, traced_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    after = peak_rss()
    print(json.dumps({"rss_before": before, "rss_peak": after, "traced_peak": traced_peak,
                      "stable_percent": result.stable_percent}))


def timed(fn, repeat: int) -> tuple[list[float], object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return times, out


def python_control_loop(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Stable? per point, the way a script over python-control would do it."""
    import control as ct

    from lagesh.analysis.stability.spectra import marginal_band

    n = A.shape[-1]
    C, D = np.eye(n), np.zeros((n, 1))
    stable = np.empty(A.shape[0], dtype=bool)
    for k in range(A.shape[0]):
        poles = ct.ss(A[k], B[k], C, D).poles()
        stable[k] = bool(np.all(poles.real < -marginal_band(poles)))
    return stable


def fmt_time(seconds: float) -> str:
    if seconds >= 120:
        return f"{seconds / 60:.1f} min"
    if seconds >= 1:
        return f"{seconds:.2f} s"
    return f"{seconds * 1e3:.0f} ms"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--memory-child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.memory_child:
        memory_child()
        return 0

    import control as ct

    from lagesh.analysis.stability.maps import stability_map
    from lagesh.models import GearParameters, get_model, state_matrices

    x, y = grid_axes()
    params = GearParameters()
    n_points = N_X * N_Y
    print(f"LaGeSh map benchmark: 2-DOF, {x.text()} × {y.text()} = {n_points:,} points, "
          "other parameters at their defaults")
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}, "
          f"Python {platform.python_version()}, numpy {np.__version__}, "
          f"python-control {ct.__version__}")

    # peak memory of (c) in a fresh interpreter (first, while this one is small)
    child = subprocess.run([sys.executable, os.path.abspath(__file__), "--memory-child"],
                           capture_output=True, text=True, check=True)
    mem = json.loads(child.stdout)

    # (c): warm up once, then best of 5
    model = get_model("2dof")
    stability_map(model, params, x, y, "routh")
    c_times, c_map = timed(lambda: stability_map(model, params, x, y, "routh"), 5)
    # (b) best of 2 (it takes seconds)
    b_times, b_map = timed(lambda: stability_map(model, params, x, y, "eigen"), 2)

    # (a) on a random subsample of grid points
    rng = np.random.default_rng(SEED)
    flat = rng.choice(n_points, size=SUBSAMPLE, replace=False)
    iy, ix = np.unravel_index(flat, (N_Y, N_X))
    sub = params.replace(e=x.values[ix], V=y.values[iy])
    A, B = state_matrices("2dof", sub)  # built in one call; only python-control is timed
    python_control_loop(A[:20], B[:20])  # warm-up
    a_times, a_stable = timed(lambda: python_control_loop(A, B), 1)
    a_per_point = a_times[0] / SUBSAMPLE

    t_a, t_b, t_c = a_per_point * n_points, min(b_times), min(c_times)

    # agreement: on the subsample all three; on the whole grid (b) against (c)
    b_sub, c_sub = b_map.stable[iy, ix], c_map.stable[iy, ix]
    sub_disagree = int(np.count_nonzero((a_stable != b_sub) | (b_sub != c_sub)))
    full_disagree = int(np.count_nonzero(b_map.stable != c_map.stable))

    print()
    print(f"{'method':<36}{'time for 1M points':>22}{'points/s':>12}{'time / (c)':>12}")
    rows = [
        ("(a) python-control, per point", t_a,
         f"{fmt_time(t_a)} (extrapolated)"),
        ("(b) batched numpy eigenvalues", t_b, fmt_time(t_b)),
        ("(c) Routh–Hurwitz, closed form", t_c, fmt_time(t_c)),
    ]
    for name, t, shown in rows:
        print(f"{name:<36}{shown:>22}{n_points / t:>12.3g}{t / t_c:>11.1f}×")
    print()
    print(f"(a): {SUBSAMPLE} random grid points took {fmt_time(a_times[0])} "
          f"({a_per_point * 1e6:.0f} µs/point: ct.ss + poles()), times {n_points // SUBSAMPLE}")
    print(f"(b): runs {', '.join(fmt_time(t) for t in b_times)}; best shown")
    print(f"(c): runs {', '.join(fmt_time(t) for t in c_times)}; best shown, "
          f"median {fmt_time(statistics.median(c_times))}")
    print(f"ratios: (b)/(c) = {t_b / t_c:.1f}, (a)/(c) = {t_a / t_c:.0f}")
    print(f"stable share: (b) {b_map.stable_percent:.4f} %, (c) {c_map.stable_percent:.4f} %; "
          f"{SUBSAMPLE}-point subsample: (a) {100 * a_stable.mean():.2f} %, "
          f"(b) {100 * b_sub.mean():.2f} %, (c) {100 * c_sub.mean():.2f} %")
    print(f"agreement: {sub_disagree} of {SUBSAMPLE} subsample points differ between (a), (b), (c); "
          f"{full_disagree} of {n_points:,} grid points differ between (b) and (c)")
    print(f"memory of (c) in a fresh process: peak RSS {mem['rss_peak'] / 2**20:.0f} MiB "
          f"({mem['rss_before'] / 2**20:.0f} MiB after the imports, before the map); "
          f"peak traced allocation during the map {mem['traced_peak'] / 2**20:.1f} MiB")

    checks = [
        ("(c) at least 10× faster than (b)", t_b / t_c >= 10, f"{t_b / t_c:.1f}×"),
        ("(c) under 1 s for the million points", t_c < 1.0, fmt_time(t_c)),
        ("(c) peak memory under 1 GiB", mem["rss_peak"] < GiB, f"{mem['rss_peak'] / 2**20:.0f} MiB RSS"),
        ("(a), (b), (c) agree on the subsample", sub_disagree == 0, f"{sub_disagree} differ"),
    ]
    print()
    for name, ok, value in checks:
        print(f"[{'PASS' if ok else 'FAIL'}] {name}: {value}")
    return 0 if all(ok for _, ok, _ in checks) else 1


if __name__ == "__main__":
    raise SystemExit(main())
