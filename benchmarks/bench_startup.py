"""Whole-process start-up time of the command line, median of several runs.

Run: ``python benchmarks/bench_startup.py [RUNS]`` (default 7 runs each). Each
case is a fresh process, timed from launch to exit, so it includes the
interpreter, every import and the work. Beside the commands it times

* the bare interpreter (``python -c pass``): the floor no command can beat;
* importing everything the commands can use (matplotlib, scipy's integrators
  and optimisers, python-control): roughly what every command paid when
  the parser imported all command modules eagerly.

Target (issue 8): ``lagesh poles --json`` and ``lagesh --help`` under 0.5 s.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

LAGESH = [sys.executable, "-m", "lagesh"]
CASES: list[tuple[str, list[str], float | None]] = [
    ("python -c pass (interpreter floor)", [sys.executable, "-c", "pass"], None),
    ("lagesh --help", [*LAGESH, "--help"], 0.5),
    ("lagesh poles --json", [*LAGESH, "poles", "--json"], 0.5),
    ("lagesh critical --json", [*LAGESH, "critical", "--json"], None),
    ("lagesh map 100×100 --json", [*LAGESH, "map", "--x", "e=-0.1:0.4:100", "--y",
                                   "V=1:200:100", "--json"], None),
    ("import all heavy dependencies", [sys.executable, "-c",
                                       ("import matplotlib.figure, scipy.integrate, "
                                       "scipy.optimize, control")], None),
]


def median_seconds(cmd: list[str], runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       cwd=Path(__file__).resolve().parent.parent)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv: list[str]) -> int:
    runs = int(argv[0]) if argv else 7
    print(f"LaGeSh start-up, whole process, median of {runs} runs\n")
    results = [(name, median_seconds(cmd, runs), target) for name, cmd, target in CASES]
    floor = results[0][1]
    print(f"{'case':<40} {'median':>9} {'vs floor':>9}  target")
    ok = True
    for name, t, target in results:
        verdict = ""
        if target is not None:
            met = t < target
            ok &= met
            verdict = f"< {target:g} s {'met' if met else 'MISSED'}"
        print(f"{name:<40} {t:>7.3f} s {t / floor:>8.1f}×  {verdict}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
