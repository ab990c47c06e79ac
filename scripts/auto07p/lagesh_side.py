"""LaGeSh's side of the AUTO-07p cross-check (``cross_check.auto`` beside this file).

Run: ``.venv/bin/python scripts/auto07p/lagesh_side.py`` — prints the same lines as
``auto-07p cross_check.auto``: the Hopf points, the folds of cycles of 1dof-friction at
M_f = 2 Nm, and the cycles at V = 100 and 150 m/s (here exactly at those speeds, by
Newton from the continued branch), for M_f = 2 and for the plain 1dof (M_f = 0).
"""

from __future__ import annotations

from lagesh.analysis.dynamics.continuation import continuation
from lagesh.models import get_model


def main() -> None:
    m = get_model("1dof-friction")
    for mf in (2.0, 0.0):
        p = m.defaults().replace(e=0.1325, Fz=10000.0, M_f=mf)
        r = continuation(m, p, "V", 1.0, 200.0)
        print(f"M_f = {mf}: Hopf at V =", [round(h.value, 9) for h in r.hopf])
        rows = [(sp.value, "LP", sp.amplitude, sp.period)
                for b in r.relevant_branches for sp in b.special if sp.kind == "fold"]
        rows += [(V, "UZ", c.amplitude, c.period) for V in (100.0, 150.0)
                 for c in r.cycles_at(V)]
        for V, kind, amp, period in sorted(rows):
            print(f"  {kind} at V = {V:.6f}: max psi = {amp:.6f} rad, period = {period:.7f} s")


if __name__ == "__main__":
    main()
