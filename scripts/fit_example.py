"""Write the README's example test records: three drum runs of the thesis's 1-DOF gear.

    .venv/bin/python scripts/fit_example.py FOLDER [PSI0]

Each record is LaGeSh's nonlinear simulation of a kick (ψ0 = PSI0, default 0.05 rad) at
V = 20, 40 and 80 m/s with k_psi = 1.1e5 Nm/rad, c_psi = 45 Nm s/rad and
sigma = 0.32 m (the "true" gear; the model's defaults are 1e5, 50, 0.3),
sampled every 1 ms for 0.4 s, with Gaussian noise of 2e-4 rad (seed 1):
``run_V20.csv`` … with the header ``t,psi``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from lagesh.analysis.dynamics.simulation import simulate
from lagesh.models import get_model

TRUE = {"k_psi": 1.1e5, "c_psi": 45.0, "sigma": 0.32}
SPEEDS = (20.0, 40.0, 80.0)
NOISE = 2e-4  # rad


def main() -> None:
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "fit_example")
    psi0 = float(sys.argv[2]) if len(sys.argv) > 2 else 0.05
    folder.mkdir(parents=True, exist_ok=True)
    m = get_model("1dof")
    rng = np.random.default_rng(1)
    for V in SPEEDS:
        sim = simulate(m, m.defaults(**TRUE, V=V), psi0=psi0, t_end=0.4, nonlinear=True)
        t = sim.t[::2]
        psi = sim.state("psi")[::2] + rng.normal(0.0, NOISE, t.size)
        path = folder / f"run_V{V:g}.csv"
        np.savetxt(path, np.column_stack([t, psi]), delimiter=",", header="t,psi",
                   comments="", fmt="%.10g")
        print(path)


if __name__ == "__main__":
    main()
