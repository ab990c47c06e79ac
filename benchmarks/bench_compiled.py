"""The compiled integrator against scipy's DOP853 on the same steps, and what compiling costs.

Run: ``.venv/bin/python benchmarks/bench_compiled.py``. In one run, side by side:

* one period of a 1dof-friction cycle (e = 0.1325 m, Fz = 10 kN, M_f = 5 Nm, V = 100 m/s)
  with its variational equations and 129 samples of ψ — ``Flow.shoot`` compiled, and on
  scipy's ``solve_ivp`` (the kernels turned off), median of repeats;
* one ``limit_cycle`` run of 1dof (Fz = 19 kN, V = 100 m/s, the default settle rule) both ways;
* the right-hand sides one period of a 1dof cycle takes (Fz = 19 kN, e = 0.1 m, V = 100 m/s,
  variational equations, the tracking map's rtol 1e-9) started 0.03 and 0.15 rad from the
  equilibrium: the saturating tyre's kinks, crossed only by the larger motion, cost steps;
* the first compile: the integrator's machine code, and each model's kernels (f and
  f, J, ∂f/∂V) for 1dof-friction, dst7 and mlg-dual — each in a fresh process with empty
  caches (``NUMBA_CACHE_DIR``, ``LAGESH_CACHE_DIR`` in a temporary folder), then again with the
  caches filled (what every later run pays).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from lagesh.analysis.dynamics.limit_cycle import limit_cycle
from lagesh.analysis.dynamics.shooting import Flow
from lagesh.models import get_model

COMPILE = """
import sys, time
t0 = time.perf_counter()
import lagesh.analysis.integration.compiled
t1 = time.perf_counter()
from lagesh.analysis.dynamics.shooting import flow_kernels
from lagesh.models import get_model
m = get_model(sys.argv[1])
m.compiled
t2 = time.perf_counter()
assert flow_kernels(m, ("V",)) is not None
print(t1 - t0, time.perf_counter() - t2)
"""


def median_time(fn, repeats: int) -> float:  # type: ignore[no-untyped-def]
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def shooting() -> tuple[float, float]:
    m = get_model("1dof-friction")
    p = m.defaults(e=0.1325, Fz=10000.0, M_f=5.0, V=100.0)
    x0 = np.array(m.linearise(p).x, dtype=float)
    x0[0] += 0.03
    fast, slow = Flow(m, p, "V"), Flow(m, p, "V")
    slow.kernels = None
    fast.shoot(x0, 0.0175, 100.0, True, 129)  # (the first call loads the machine code)
    return (median_time(lambda: fast.shoot(x0, 0.0175, 100.0, True, 129), 50),
            median_time(lambda: slow.shoot(x0, 0.0175, 100.0, True, 129), 5))


def simulation() -> tuple[float, float, str]:
    m = get_model("1dof")
    p = m.defaults(Fz=19000.0, V=100.0)
    limit_cycle(m, p)
    fast = median_time(lambda: limit_cycle(m, p), 5)
    os.environ["LAGESH_NO_KERNELS"] = "1"
    try:
        slow = median_time(lambda: limit_cycle(m, p), 3)
    finally:
        del os.environ["LAGESH_NO_KERNELS"]
    run = limit_cycle(m, p)
    return fast, slow, f"{run.status} after {run.t_run:g} s simulated"


def kink_cost() -> list[tuple[float, int]]:
    from lagesh.analysis.integration import compiled
    from lagesh.models.kernels import flow_kernel

    m = get_model("1dof")
    p = m.defaults(Fz=19000.0, e=0.1, V=100.0)
    n = m.n_states
    a = [float(v) for v in p.as_dict(list(m.parameter_names)).values()]
    out = []
    for dpsi in (0.03, 0.15):
        y0 = np.zeros(n + n * n)
        y0[:n] = m.linearise(p).x
        y0[0] += dpsi
        y0[n:] = np.eye(n).ravel()
        _, status, nfev = compiled.dop853(
            flow_kernel(m.compiled, ()), 1, n, 0, y0, 0.0, 0.0175, np.array([*a, 0.0]), 1e-9,
            1e-12, np.inf, np.empty(0), np.zeros(0, dtype=np.int64), np.empty((0, 0)))
        assert status == compiled.REACHED
        out.append((dpsi, nfev))
    return out


def compile_costs(model: str) -> tuple[tuple[float, float], tuple[float, float]]:
    """((integrator, kernels) cold, (integrator, kernels) warm) in a fresh process each."""
    with tempfile.TemporaryDirectory() as d:
        env = {**os.environ, "NUMBA_CACHE_DIR": os.path.join(d, "numba"),
               "LAGESH_CACHE_DIR": os.path.join(d, "lagesh")}
        out = []
        for _ in range(2):
            r = subprocess.run([sys.executable, "-c", COMPILE, model], env=env, check=True,
                               capture_output=True, text=True, timeout=900)
            a, b = (float(v) for v in r.stdout.split())
            out.append((a, b))
    return out[0], out[1]


def main() -> None:
    fast, slow = shooting()
    print("one period of a 1dof-friction cycle, variational equations, 129 samples of ψ:")
    print(f"  compiled {fast * 1e3:.2f} ms, scipy solve_ivp {slow * 1e3:.1f} ms: "
          f"{slow / fast:.0f}× faster")
    fast, slow, what = simulation()
    print(f"one limit_cycle run of 1dof, Fz = 19 kN, V = 100 m/s ({what}):")
    print(f"  compiled {fast:.3f} s, scipy solve_ivp {slow:.2f} s: {slow / fast:.0f}× faster")
    print("one period of 1dof with its variational equations, rtol 1e-9: right-hand sides "
          + ", ".join(f"{n:,} from ψ* + {d:g} rad" for d, n in kink_cost()))
    print("first compile in a fresh process with empty caches, then with them filled:")
    for model in ("1dof-friction", "dst7", "mlg-dual"):
        (ci, ck), (wi, wk) = compile_costs(model)
        print(f"  {model:14s} integrator {ci:5.1f} s cold, {wi:4.2f} s warm; "
              f"its kernels {ck:5.1f} s cold, {wk:4.2f} s warm")


if __name__ == "__main__":
    main()
