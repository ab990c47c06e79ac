"""Benchmark: ``lagesh fit`` — 3 free parameters, 5 records of 2000 samples (issue 22).

    python benchmarks/bench_fit.py [--repeats N] [--starts N]

The records are 1-DOF yaw histories made by LaGeSh's own linear simulation (exact matrix
exponential, 0.5 ms steps, 2000 samples = 1 s each) at V = 20, 40, 60, 80 and 100 m/s
from ψ0 = 0.05 rad, true k_psi = 1e5 Nm/rad, c_psi = 50 Nm s/rad, σ = 0.3 m, plus
Gaussian noise of 2·10⁻⁴ rad (fixed seed), written as CSV files. Timed, each the median
of ``--repeats`` runs:

* reading and checking the five files (:func:`lagesh.app.fit.fit_request`);
* the fit itself (:func:`lagesh.analysis.fit.fit`, default multi-start), the issue's
  target: < 10 s on this machine;
* the ``--png`` figure (drawing and saving).

Prints the times, the fit's ratio to the 10 s target, its model evaluations, whether the
true values lie in the 95 % intervals. Exits with status 1 if the fit misses the target.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TARGET = 10.0  # s
#: The gear the records come from; the fit starts from the model's defaults (1e5, 50, 0.3), 10 %
#: or more away from it.
TRUE = {"k_psi": 1.1e5, "c_psi": 45.0, "sigma": 0.33}
SPEEDS = (20.0, 40.0, 60.0, 80.0, 100.0)
SAMPLES = 2000
NOISE = 2e-4
SEED = 20240622


def make_records(folder: Path) -> list[Path]:
    from lagesh.analysis.dynamics.simulation import simulate
    from lagesh.analysis.integration.settings import SAMPLE_DT
    from lagesh.models import get_model

    m = get_model("1dof")
    rng = np.random.default_rng(SEED)
    paths = []
    for V in SPEEDS:
        sim = simulate(m, m.defaults(**TRUE, V=V), psi0=0.05, t_end=(SAMPLES - 1) * SAMPLE_DT,
                       nonlinear=True)
        assert sim.t.size == SAMPLES, sim.t.size
        psi = sim.state("psi") + rng.normal(0.0, NOISE, sim.t.size)
        path = folder / f"run_V{V:g}.csv"
        np.savetxt(path, np.column_stack([sim.t, psi]), delimiter=",", header="t,psi",
                   comments="", fmt="%.12g")
        paths.append(path)
    return paths


def median_time(fn, repeats: int) -> tuple[float, list[float], object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--starts", type=int, default=None,
                    help="multi-start count (default: the FitRequest default)")
    args = ap.parse_args()

    from lagesh.analysis.fit import fit
    from lagesh.analysis.fit.estimate import FitRequest
    from lagesh.app.fit import RecordInput, fit_request, fitted_columns
    from lagesh.models import get_model

    m = get_model("1dof")
    params = m.defaults()
    starts = FitRequest.__dataclass_fields__["starts"].default if args.starts is None \
        else args.starts
    print(f"lagesh fit benchmark — {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPUs, Python {platform.python_version()}, numpy {np.__version__}")
    print(f"1dof, free k_psi, c_psi, sigma; {len(SPEEDS)} records × {SAMPLES} samples "
          f"(V = {', '.join(f'{v:g}' for v in SPEEDS)} m/s), noise {NOISE:g} rad; "
          f"starts = {starts}; median of {args.repeats}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        t0 = time.perf_counter()
        paths = make_records(folder)
        t_make = time.perf_counter() - t0
        inputs = [RecordInput(str(p), {"V": V}) for p, V in zip(paths, SPEEDS)]
        free = tuple(TRUE)

        def read():
            return fit_request(m, params, inputs, free, starts=starts)

        t_read, _, req = median_time(read, args.repeats)
        fit(req)  # warm-up: compiling the model's sensitivity functions (once per process)
        t_fit, fit_times, result = median_time(lambda: fit(req), args.repeats)

        def draw():
            from lagesh.plotting.figures import new_figure, save_figure
            from lagesh.plotting.fit import draw_fit, fit_figure_size

            fig = new_figure(*fit_figure_size(result))
            draw_fit(fig, result, {r.name: fitted_columns(result, r) for r in req.records})
            save_figure(fig, folder / "fit.png")

        t_png, _, _ = median_time(draw, args.repeats)

    covered = {n: result.parameters[n].ci95[0] < v < result.parameters[n].ci95[1]
               for n, v in TRUE.items()}
    print(f"  making the records (simulation + noise, CSV): {t_make:8.3f} s (not timed below)")
    print(f"  reading and checking 5 files:                 {t_read:8.3f} s")
    print(f"  fit (least squares, sensitivities, intervals): {t_fit:8.3f} s  "
          f"(runs: {', '.join(f'{t:.3f}' for t in fit_times)} s; "
          f"{result.evaluations} model integrations)")
    print(f"  --png figure:                                  {t_png:8.3f} s")
    print(f"  fit time / 10 s target = {t_fit / TARGET:.3f} "
          f"({'met' if t_fit < TARGET else 'MISSED'}); converged: {result.converged}")
    for n, e in result.parameters.items():
        print(f"    {n:<6} = {e.value:.6g} ± {e.std_error:.3g}, 95 % [{e.ci95[0]:.6g}, "
              f"{e.ci95[1]:.6g}] ({e.interval}); true {TRUE[n]:g}: "
              f"{'inside' if covered[n] else 'OUTSIDE'}")
    return 0 if t_fit < TARGET else 1


if __name__ == "__main__":
    sys.exit(main())
