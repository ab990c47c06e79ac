"""Benchmark: the robust sweep and the probability map (lagesh.analysis.uncertainty).

    python benchmarks/bench_uncertainty.py [--samples N]

The issue's done-when case — k_psi ± 20 %, C_f_alpha ± 10 %, V = 1…200 m/s
(200 values), e = 0.1325 m, Fz = 10000 N — on the 1dof and 2dof models,
timed in one run, side by side:

(a) a per-sample loop: one state matrix and one ``numpy.linalg.eigvals`` call
    per evaluation, timed on a small random subsample and extrapolated;
(b) batched eigenvalues of every evaluation (one call per chunk): what the
    sweep would cost with eigenvalues instead of Routh verdicts;
(c) lagesh's ``robust_sweep``: vectorised Routh verdicts of all
    N·(k + 2) evaluations per value (Saltelli's A, B, AB_i), the worst case
    by the shifted-Routh screen (eigenvalues for the few samples that may
    exceed the running worst), the Wilson intervals and Sobol' indices.

Also the probability map (1dof e–V plane, 201 × 200 points × 256 samples),
and the one-off import of scipy.stats (Sobol' points) that every process pays
once. Prints evaluations per second, the ratios, whether (a) and (c) agree on
the subsample, and the target: (c) at least 10⁶ model evaluations per second
on both thesis models. Exits with status 1 if a target or the check fails.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time

import numpy as np

TARGET = 1e6
SUBSAMPLE = 2000
SEED = 20240601


def best_of(fn, repeats: int = 3) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def measure(name: str, N: int, sweep) -> tuple:
    """(name, evaluations, t_a, t_b, t_c, rate of (c), eigenvalue share, agree, met, result)."""
    from lagesh.analysis.sweep import GridAxis
    from lagesh.analysis.uncertainty import robust, verdicts, worst_case
    from lagesh.analysis.uncertainty.distributions import parse_vary
    from lagesh.models import get_model, state_matrices

    m = get_model(name)
    p = m.defaults(e=0.1325, Fz=10000.0)
    vs = [parse_vary(t, m, p) for t in ("k_psi=pm:20%", "C_f_alpha=pm:10%")]
    robust.robust_sweep(m, p, GridAxis("V", 1, 200, 2), vs, 64, 0)  # warm-up
    evals = N * (len(vs) + 2) * sweep.n

    # (c) lagesh, counting the samples its worst-case screen gives eigenvalues
    counted = {"eig": 0}
    offer = worst_case.WorstCase.offer

    def counting(self, *a, **k):
        counted["eig"] += a[7].size
        return offer(self, *a, **k)

    worst_case.WorstCase.offer = counting
    try:
        t_c, result = best_of(lambda: robust.robust_sweep(m, p, sweep, vs, N, 0))
    finally:
        worst_case.WorstCase.offer = offer
    eig_share = counted["eig"] / 3 / (2 * N * sweep.n)

    # (b) batched eigenvalues of every evaluation (timed on every 10th value)
    A, B = robust.sample_matrices(vs, N, 0)
    X = np.vstack([A, B, *[np.column_stack([A[:, :i], B[:, i], A[:, i + 1:]])
                           for i in range(len(vs))]])
    some = sweep.values[::10]

    def batched() -> None:
        step = 1 << 15
        for v in some:
            for r0 in range(0, X.shape[0], step):
                g = p.replace(V=v, k_psi=X[r0:r0 + step, 0], C_f_alpha=X[r0:r0 + step, 1])
                np.linalg.eigvals(state_matrices(m, g)[0])

    t_b = best_of(batched, 1)[0] * sweep.n / some.size

    # (a) per-sample loop on a random subsample, checked against (c)'s verdicts
    rng = np.random.default_rng(SEED)
    iv = rng.integers(0, sweep.n, SUBSAMPLE)
    ir = rng.integers(0, 2 * N, SUBSAMPLE)
    XAB = np.vstack([A, B])
    t0 = time.perf_counter()
    loop_verdicts = np.empty(SUBSAMPLE, dtype=bool)
    for j, (i, r) in enumerate(zip(iv, ir)):
        Am, _ = state_matrices(m, p.replace(V=sweep.values[i], k_psi=XAB[r, 0],
                                            C_f_alpha=XAB[r, 1]))
        loop_verdicts[j] = np.linalg.eigvals(Am).real.max() >= 0
    t_a = (time.perf_counter() - t0) / SUBSAMPLE * evals
    g = p.replace(V=sweep.values[iv], k_psi=XAB[ir, 0], C_f_alpha=XAB[ir, 1])
    agree = bool(np.array_equal(loop_verdicts, verdicts.not_stable(m, g)[1]))
    rate = evals / t_c
    return name, evals, t_a, t_b, t_c, rate, eig_share, agree, rate >= TARGET, result


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=4096, help="N of the robust sweep (2^k)")
    opts = ap.parse_args(argv)

    t0 = time.perf_counter()
    import scipy.stats  # noqa: F401  (the Sobol' engine's module: a one-off per process)

    import_s = time.perf_counter() - t0
    from lagesh.analysis.sweep import GridAxis
    from lagesh.analysis.uncertainty.distributions import parse_vary
    from lagesh.analysis.uncertainty.probability_map import probability_map
    from lagesh.models import get_model

    print(f"LaGeSh robust-stability benchmark — {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}, numpy {np.__version__}")
    print(f"import scipy.stats (once per process): {import_s:.2f} s\n")
    sweep = GridAxis("V", 1.0, 200.0, 200)
    N = opts.samples
    rows = [measure(name, N, sweep) for name in ("1dof", "2dof")]
    ok = all(r[7] and r[8] for r in rows)
    print(f"robust sweep, done-when case: 200 values of V × N = {N} × (k + 2 = 4) matrices (A, B, AB_1, AB_2)")
    print(f"{'model':<6} {'evaluations':>12} {'(a) loop':>11} {'(b) batched eig':>16} "
          f"{'(c) lagesh':>11} {'evals/s (c)':>12} {'(a)/(c)':>8} {'(b)/(c)':>8} "
          f"{'eig share':>9}  target ≥ 1e6/s")
    for name, evals, t_a, t_b, t_c, rate, share, agree, met, _ in rows:
        print(f"{name:<6} {evals:>12,} {t_a:>9.1f} s {t_b:>14.2f} s {t_c:>9.3f} s "
              f"{rate:>12.3g} {t_a / t_c:>7.0f}× {t_b / t_c:>7.1f}× {100 * share:>8.2f}%  "
              f"{'met' if met else 'MISSED'}{'' if agree else ' (verdicts DISAGREE)'}")
    print("  (a) extrapolated from", SUBSAMPLE, "random evaluations; (b) from every 10th value;"
          " eig share: samples of A and B given eigenvalues by the worst-case screen")
    print(f"  verdicts of (a) and (c) on the subsample agree: "
          f"{all(r[7] for r in rows)}")
    r1 = rows[0][-1]
    print(f"  1dof: P(unstable) max {r1.probability.max():.4f}, Sobol' first-order "
          + ", ".join(f"{s.name} {s.first_order:.3f} ± {s.first_order_ci:.3f}"
                      for s in r1.sensitivity))

    m = get_model("1dof")
    p = m.defaults(Fz=10000.0)
    vs = [parse_vary("k_psi=pm:20%", m, p), parse_vary("C_f_alpha=pm:10%", m, p)]
    x, y = GridAxis("e", -0.1, 0.4, 201), GridAxis("V", 1.0, 200.0, 200)
    t_map, pm = best_of(lambda: probability_map(m, p, x, y, vs, 256, 0), 2)
    evals = x.n * y.n * 256
    print(f"\nprobability map, 1dof e–V {x.n} × {y.n} points × 256 samples = {evals:,} "
          f"evaluations (+ the deterministic map): {t_map:.2f} s, {evals / t_map:.3g} evals/s "
          f"({'met' if evals / t_map >= TARGET else 'MISSED'}); P = 0 / between / 1 at "
          + " / ".join(f"{s:.1f} %" for s in pm.shares()))
    ok &= evals / t_map >= TARGET
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
