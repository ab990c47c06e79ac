"""`lagesh continuation` against AUTO-07p on the same branches, side by side in one run.

Run: ``.venv/bin/python benchmarks/bench_continuation_auto.py [--repeats N]``. Issue 21's two
branches, each timed as whole processes, back to back (lagesh, lagesh --no-search, AUTO-07p,
then again, ``--repeats`` times; the best of each is reported):

* ``dst7`` (phi = 0.2456 rad, Fz = 60 kN): the torsional branch from the Hopf point at
  9.77 m/s to the one at 55.78 m/s (sweep V 5…98.6 m/s; AUTO: NTST = 200, stopped where it
  reaches the second Hopf point, which it flags LP);
* ``1dof-friction`` (e = 0.1325 m, Fz = 10 kN, M_f = 5 Nm): the branch through both folds
  (sweep V 1…200 m/s; AUTO: the cross-check's NTST = 50, stopped at the BP it flags past
  the second Hopf point).

AUTO-07p (Debian's ``auto-07p``, with gfortran) is used for this benchmark only — never a
dependency of LaGeSh. Its model is written here from the model's own expressions (sympy's
Fortran printer, shared subexpressions computed once; ``scripts/auto07p/gear.f90`` for 1dof-friction, as in the cross-check); its
time is the whole ``auto-07p`` process: compiling the model, the equilibrium branch to the
Hopf point, the periodic branch by collocation (NCOL = 4). Where AUTO-07p is not
installed the lagesh side still runs and the table says so.

"Cycles" counts the cycles drawn: AUTO's are its converged collocation solutions; lagesh's
are its branch's points (converged by Newton, plus those filled in between by a chord
correction to the same equations, see ``branch.DENSE_TOL``).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import sympy as sp

from lagesh.models import get_model

ROOT = Path(__file__).resolve().parents[1]
LAGESH = [sys.executable, "-m", "lagesh"]


@dataclass(frozen=True)
class Case:
    label: str
    model: str
    sets: dict[str, float]
    sweep: tuple[float, float]
    v_start: float  #: AUTO's equilibrium branch starts here (below the Hopf point)
    hopf: int  #: which HB AUTO's periodic branch starts from (0: the first)
    ntst: int  #: AUTO's mesh intervals
    stop: str  #: AUTO's stop label: where its periodic branch reaches the other Hopf point


CASES = (
    Case("dst7 torsional branch 9.77–55.78 m/s", "dst7", {"phi": 0.2456, "Fz": 60000.0},
         (5.0, 98.6), 5.0, 0, 200, "LP1"),
    Case("1dof-friction M_f = 5, both folds", "1dof-friction",
         {"e": 0.1325, "Fz": 10000.0, "M_f": 5.0}, (1.0, 200.0), 30.0, 0, 50, "BP1"),
)


def _d(v: float) -> str:
    """A double-precision Fortran literal."""
    s = repr(float(v))
    return s.replace("e", "d") if "e" in s else s + "d0"


def fortran_model(case: Case) -> tuple[str, int]:
    """FUNC/STPNT for AUTO-07p from the model's expressions: PAR(1) = V, the rest fixed."""
    m = get_model(case.model)
    c = m.compiled
    p = m.defaults().replace(**case.sets, V=case.v_start)
    values = p.as_dict(list(m.parameter_names))
    x_eq = m.linearise(p).x
    exprs = [c.expressions[s].replace(  # merge() needs both branches real
        lambda e: e.is_Piecewise,
        lambda e: sp.Piecewise(*[(sp.Float(v) if v.is_Number else v, k) for v, k in e.args]))
        for s in c.states]
    # Shared subexpressions once (as a hand-written model would), then F(i).
    temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("w_"))
    lines = []
    for sym, e in temps:
        lines += sp.fcode(e, assign_to=str(sym), standard=95, source_format="free").splitlines()
    for i, e in enumerate(reduced, 1):
        lines += sp.fcode(e, assign_to=f"F({i})", standard=95,
                          source_format="free").splitlines()
    lines = [ln for ln in lines if not ln.lower().startswith("parameter")]
    temp_decl = (f"  DOUBLE PRECISION :: {', '.join(str(t) for t, _ in temps)}\n"
                 if temps else "")
    fixed = [nm for nm in m.parameter_names if nm != "V"]
    decl = "\n".join(f"  DOUBLE PRECISION, PARAMETER :: {nm} = {_d(values[nm])}" for nm in fixed)
    states = "\n".join(f"  {s} = U({i})" for i, s in enumerate(c.states, 1))
    start = "\n".join(f"  U({i}) = {_d(v)}" for i, v in enumerate(x_eq, 1))
    n = len(c.states)
    return f"""! {m.title}, written for AUTO-07p by benchmarks/bench_continuation_auto.py
SUBROUTINE FUNC(NDIM,U,ICP,PAR,IJAC,F,DFDU,DFDP)
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM, ICP(*), IJAC
  DOUBLE PRECISION, INTENT(IN) :: U(NDIM), PAR(*)
  DOUBLE PRECISION, INTENT(OUT) :: F(NDIM)
  DOUBLE PRECISION, INTENT(INOUT) :: DFDU(NDIM,NDIM), DFDP(NDIM,*)
  DOUBLE PRECISION :: {", ".join(c.states)}, V, {c.input or "u_in"}
  DOUBLE PRECISION, PARAMETER :: pi = 3.1415926535897932d0
{temp_decl}{decl}
{states}
  V = PAR(1)
  {c.input or "u_in"} = 0d0
{chr(10).join("  " + ln for ln in lines)}
END SUBROUTINE FUNC

SUBROUTINE STPNT(NDIM,U,PAR,T)
  IMPLICIT NONE
  INTEGER, INTENT(IN) :: NDIM
  DOUBLE PRECISION, INTENT(INOUT) :: U(NDIM),PAR(*)
  DOUBLE PRECISION, INTENT(IN) :: T
  PAR(1) = {_d(case.v_start)}
{start}
END SUBROUTINE STPNT

SUBROUTINE BCND
END SUBROUTINE BCND
SUBROUTINE ICND
END SUBROUTINE ICND
SUBROUTINE FOPT
END SUBROUTINE FOPT
SUBROUTINE PVLS
END SUBROUTINE PVLS
""", n


AUTO_SCRIPT = """\
eq = run('gear', c='gear')
hb = eq('HB')
print('HB', [h['PAR(1)'] for h in hb])
po = run(hb[{hopf}], IPS=2, ICP=[1, 11], ISW=1, NMX=2000, NTST={ntst}, NCOL=4, DS=0.05,
         DSMAX=1.0, ISP=2, UZSTOP={{1: [{lo}, {hi}]}}, STOP=['{stop}'])
n = 0
for line in open('fort.7'):
    cols = line.split()
    if len(cols) >= 10 and cols[0] != '0' and cols[1].lstrip('-').isdigit():
        n += 1
        if cols[2] == '5':
            print('LP', cols[4])
print('CYCLES', n)
"""

C_GEAR = """NDIM={n}, IPS=1, IRS=0, ILP=1
ICP=[1]
NTST=50, NCOL=4, IAD=3, ISP=1, ISW=1, IPLT=0, NBC=0, NINT=0
NMX=400, NPR=100, MXBF=10, IID=2, ITMX=8, ITNW=5, NWTN=3, JAC=0
EPSL=1e-08, EPSU=1e-08, EPSS=1e-06
DS=0.5, DSMIN=1e-05, DSMAX=2.0, IADS=1
THL={{11: 0.0}}, THU={{}}
UZSTOP={{1: [{lo}, {hi}]}}
"""


def auto_dir(case: Case) -> Path:
    d = Path(tempfile.mkdtemp(prefix="bench_auto_"))
    if case.model == "1dof-friction":
        # The cross-check's model (e = 0.1325, Fz = 10 kN, PAR(2) = M_f), started at V = 30.
        (d / "gear.f90").write_text((ROOT / "scripts/auto07p/gear.f90").read_text()
                                    .replace("PAR(2) = 2d0", f"PAR(2) = {case.sets['M_f']}d0"))
        n = 3
    else:
        src, n = fortran_model(case)
        (d / "gear.f90").write_text(src)
    lo, hi = case.sweep
    (d / "c.gear").write_text(C_GEAR.format(n=n, lo=lo, hi=hi))
    (d / "bench.auto").write_text(AUTO_SCRIPT.format(hopf=case.hopf, lo=lo, hi=hi, ntst=case.ntst,
                                                       stop=case.stop))
    return d


def run_auto(case: Case, d: Path) -> tuple[float, float, int, str]:
    """(whole process s, AUTO's own "Total Time" of its runs s, cycles, folds)."""
    for f in d.glob("fort.*"):
        f.unlink()
    for f in d.glob("gear.[oe]*"):
        f.unlink()
    t0 = time.perf_counter()
    out = subprocess.run(["auto-07p", "bench.auto"], check=False, cwd=d, capture_output=True, text=True,
                         timeout=600)
    t = time.perf_counter() - t0
    m = re.search(r"CYCLES (\d+)", out.stdout)
    folds = re.findall(r"^LP (\S+)", out.stdout, re.MULTILINE)
    compute = sum(float(v) for v in re.findall(r"Total Time\s+(\S+)", out.stdout))
    return t, compute, int(m.group(1)) if m else 0, ", ".join(f"{float(v):.4f}" for v in folds)


def _branch_summary(data: dict) -> tuple[int, str]:
    branches = [b for b in data["branches"] if b.get("from_hopf") is not None]
    b = max(branches, key=lambda b: len(b["points"]))
    folds = ", ".join(f"{s['value']:.4f}" for s in b["special"] if s["kind"] == "fold")
    return len(b["points"]), folds


#: lagesh in one process: the model compiled first (its sympy functions — the flow's f, J and
#: ∂f/∂V lambdified once per model and swept parameter, by constructing a Flow — and its numba
#: kernels, loaded from the cache folder, and the compiled integrator's machine code), then
#: only the continuation timed — what AUTO's "Total Time" counts: its run, not its start or
#: the compiling and linking of its model.
IN_PROCESS = """
import json, sys, time
import lagesh.analysis.integration.compiled
from lagesh.analysis.dynamics.continuation import DEFAULT_SEARCH, continuation
from lagesh.analysis.dynamics.shooting import Flow
from lagesh.models import get_model
case = json.loads(sys.argv[1])
m = get_model(case["model"])
p = m.defaults(**case["sets"])
Flow(m, p, "V")
t0 = time.perf_counter()
r = continuation(m, p, "V", *case["sweep"], search=DEFAULT_SEARCH if case["search"] else None)
seconds = time.perf_counter() - t0
print(json.dumps({"seconds": seconds, "result": r.as_dict()}))
"""


#: What a lagesh process costs before its continuation: Python started, the continuation's
#: imports (numpy, scipy, sympy, numba, lagesh), the model compiled as in IN_PROCESS.
START_ONLY = IN_PROCESS.split("t0 = time.perf_counter()")[0]


def start_up(case: Case) -> float:
    """Seconds of a process that only starts, imports and compiles ``case``'s model."""
    spec = json.dumps({"model": case.model, "sets": case.sets, "sweep": list(case.sweep),
                       "search": False})
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", START_ONLY, spec], capture_output=True, text=True,
                   timeout=600, check=True)
    return time.perf_counter() - t0


def run_lagesh(case: Case, search: bool) -> tuple[float, float, int, str]:
    """(whole process s of the CLI, the continuation's own s in one process, cycles, folds)."""
    lo, hi = case.sweep
    cmd = LAGESH + ["continuation", "--model", case.model, "--sweep", f"V={lo}:{hi}", "--json"]
    for k, v in case.sets.items():
        cmd += ["--set", f"{k}={v}"]
    if not search:
        cmd.append("--no-search")
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=True)
    t = time.perf_counter() - t0
    n, folds = _branch_summary(json.loads(out.stdout))
    spec = json.dumps({"model": case.model, "sets": case.sets, "sweep": list(case.sweep),
                       "search": search})
    inner = subprocess.run([sys.executable, "-c", IN_PROCESS, spec], capture_output=True,
                           text=True, timeout=600, check=True)
    compute = json.loads(inner.stdout)["seconds"]
    return t, compute, n, folds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    have_auto = shutil.which("auto-07p") is not None and shutil.which("gfortran") is not None
    if not have_auto:
        print("AUTO-07p (auto-07p and gfortran) is not installed: timing lagesh only.")
    rows = []
    for case in CASES:
        d = auto_dir(case) if have_auto else None
        best: dict[str, tuple[float, float, int, str]] = {}
        starts = []
        for _ in range(args.repeats):
            starts.append(start_up(case))
            runs = {"lagesh": lambda c=case: run_lagesh(c, True),
                    "lagesh --no-search": lambda c=case: run_lagesh(c, False)}
            if d is not None:
                runs["AUTO-07p"] = lambda c=case, dd=d: run_auto(c, dd)
            for name, fn in runs.items():
                r = fn()
                if name not in best:
                    best[name] = r
                else:  # the best of each figure
                    old = best[name]
                    best[name] = (min(old[0], r[0]), min(old[1], r[1]), r[2], r[3])
        rows.append((case, best, min(starts)))
        if d is not None:
            shutil.rmtree(d, ignore_errors=True)
    print("| branch | run | whole process (s) | the continuation itself (s) | cycles | folds (m/s) "
          "| lagesh/AUTO: whole process | lagesh/AUTO: continuation |")
    print("|---|---|---|---|---|---|---|---|")
    for case, best, _ in rows:
        auto = best.get("AUTO-07p")
        for name, (t, c, n, folds) in best.items():
            if auto is None or name == "AUTO-07p":
                ratios = " | "
            else:
                ratios = f"{t / auto[0]:.2f} | {c / auto[1]:.2f}"
            print(f"| {case.label} | {name} | {t:.2f} | {c:.2f} | {n} | {folds or '–'} | {ratios} |")
        if auto is None:
            print(f"| {case.label} | AUTO-07p | not installed | | | | | |")
    print(f"(best of {args.repeats}, back to back; the machine's load as it was. The continuation "
          "itself: AUTO's own 'Total Time'; lagesh's continuation() in one process after the "
          "model is compiled)")
    for case, _, start in rows:
        print(f"{case.label}: a lagesh process that only starts, imports and compiles the model "
              f"takes {start:.2f} s (best of {args.repeats})")


if __name__ == "__main__":
    main()
