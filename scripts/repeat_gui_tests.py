"""Run the GUI test suite N times, each in a fresh process, and report crashes.

A crash is a run that ended by a signal (segfault, abort) or with a status
pytest never uses for failing tests; failing tests are reported separately.
Usage::

    QT_QPA_PLATFORM=offscreen .venv/bin/python scripts/repeat_gui_tests.py 10 [PYTEST ARGS...]

Exit status: 0 if no run crashed or failed, 1 otherwise.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

#: pytest's own exit codes: 0 passed, 1 tests failed, 2 interrupted, 3 internal error,
#: 4 usage error, 5 no tests collected.
PYTEST_CODES = {0: "passed", 1: "tests failed", 2: "interrupted", 3: "internal error",
                4: "usage error", 5: "no tests collected"}


def describe(code: int) -> str:
    if code < 0:
        try:
            return f"CRASH: killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"CRASH: killed by signal {-code}"
    if code in PYTEST_CODES:
        return PYTEST_CODES[code]
    return f"CRASH: exit status {code}"


def main(argv: list[str]) -> int:
    if not argv or not argv[0].isdigit() or int(argv[0]) < 1:
        sys.stderr.write("usage: repeat_gui_tests.py N [PYTEST ARGS...] (N ≥ 1 runs)\n")
        return 2
    runs, extra = int(argv[0]), argv[1:] or ["tests/gui"]
    env = dict(os.environ, QT_QPA_PLATFORM=os.environ.get("QT_QPA_PLATFORM", "offscreen"))
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *extra]
    crashes = failures = 0
    for k in range(1, runs + 1):
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
        what = describe(proc.returncode)
        tail = proc.stdout.strip().splitlines()[-1:] or [""]
        print(f"run {k:>3}/{runs}: {what:<28} {time.perf_counter() - t0:6.1f} s  {tail[0]}",
              flush=True)
        if what.startswith("CRASH"):
            crashes += 1
            sys.stdout.write(proc.stderr[-3000:])
        elif proc.returncode != 0:
            failures += 1
    print(f"{runs} runs: {crashes} crashed, {failures} had failing tests, "
          f"{runs - crashes - failures} passed")
    return 0 if crashes == failures == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
