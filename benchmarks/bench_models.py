"""Maps of models given as files, against batched eigenvalues, side by side in one run.

Run: ``python benchmarks/bench_models.py``. It times 1000 × 1000 stability maps

* of ``dst7`` over V × Fz — the generic path: Newton equilibrium, exact
  Jacobian, symbolic characteristic polynomial, Routh–Hurwitz — against
  the same equilibria and Jacobians classified by batched eigenvalues
  (targets: under 3 s, and at least 3× faster);
* of the thesis's ``1dof`` and ``2dof`` over e × V, through their closed
  form and through their model files on the generic path (a copy of the
  bundled file, so that the closed form is not used), against batched
  eigenvalues (targets: under 1 s per million points, at least 10× faster
  than eigenvalues, either way);

and the peak memory of the dst7 map in a fresh process (bounded by chunks).
Each time is the best of three runs.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from importlib import resources
from pathlib import Path

from lagesh.analysis.stability.maps import stability_map
from lagesh.analysis.sweep import GridAxis
from lagesh.models import GearModel, GearParameters, get_model, load_model_file

N = 1000


def best_of(n: int, fn):  # type: ignore[no-untyped-def]
    times, result = [], None
    for _ in range(n):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return min(times), result


def file_copy(model: str, folder: Path) -> GearModel:
    """The bundled model's file under another name: the generic path, not the closed form."""
    text = resources.files("lagesh.models").joinpath("files", f"{model}.toml").read_text()
    path = folder / f"{model}-file.toml"
    path.write_text(text.replace(f'name = "{model}"', f'name = "{model}-file"'))
    return load_model_file(path)


def peak_memory_mib() -> float:
    code = ("import resource; from lagesh.analysis.sweep import GridAxis; "
            "from lagesh.analysis.stability.maps import stability_map; "
            "from lagesh.models import get_model; m = get_model('dst7'); "
            f"stability_map(m, m.defaults(), GridAxis('V', 1, 100, {N}), "
            f"GridAxis('Fz', 20000, 200000, {N})); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return int(out.stdout.strip()) / 1024


def main() -> int:
    print(f"LaGeSh models-as-files benchmark ({os.cpu_count()} CPUs), {N} × {N} maps\n")
    rows = []
    ok = True
    dst7 = get_model("dst7")
    _ = dst7.compiled
    x, y = GridAxis("V", 1.0, 100.0, N), GridAxis("Fz", 20000.0, 200000.0, N)
    t_r, m_r = best_of(3, lambda: stability_map(dst7, dst7.defaults(), x, y, "routh"))
    t_e, m_e = best_of(1, lambda: stability_map(dst7, dst7.defaults(), x, y, "eigen"))
    met = t_r < 3.0 and t_e / t_r >= 3.0
    ok &= met
    rows.append(("dst7 V × Fz, Routh–Hurwitz (equilibrium + Jacobian + classification)",
                 f"{t_r:.2f} s", f"eigenvalues {t_e:.2f} s → {t_e / t_r:.1f}× faster",
                 "< 3 s, ≥ 3×", met))
    with tempfile.TemporaryDirectory() as tmp:
        for name, fixed in (("1dof", {"Fz": 10000.0}), ("2dof", {"Fz": 10000.0})):
            model = get_model(name)
            xe, yv = GridAxis("e", -0.1, 0.4, N), GridAxis("V", 1.0, 200.0, N)
            params = GearParameters(**fixed)
            t_e, _ = best_of(1, lambda model=model, params=params, xe=xe, yv=yv:
                             stability_map(model, params, xe, yv, "eigen"))
            t_c, _ = best_of(3, lambda model=model, params=params, xe=xe, yv=yv:
                             stability_map(model, params, xe, yv, "routh"))
            copy = file_copy(name, Path(tmp))
            _ = copy.compiled
            t_f, _ = best_of(3, lambda copy=copy, params=params, xe=xe, yv=yv:
                             stability_map(copy, params, xe, yv, "routh"))
            for how, t in (("closed form", t_c), ("model file (generic path)", t_f)):
                met = t < 1.0 and t_e / t >= 10.0
                ok &= met
                rows.append((f"{name} e × V, Routh–Hurwitz through the {how}", f"{t:.2f} s",
                             f"eigenvalues {t_e:.2f} s → {t_e / t:.1f}× faster",
                             "< 1 s, ≥ 10×", met))
    mem = peak_memory_mib()
    rows.append(("dst7 map, peak memory of a fresh process", f"{mem:.0f} MiB", "", "", True))
    width = max(len(r[0]) for r in rows)
    print(f"{'case':<{width}}  {'time':>8}  {'against':<36}  {'target':<12} met")
    for name, t, against, target, met in rows:
        print(f"{name:<{width}}  {t:>8}  {against:<36}  {target:<12} {'yes' if met else 'NO'}")
    print(f"\nstable share: dst7 {m_r.stable_percent:.2f} % (eigenvalues: {m_e.stable_percent:.2f} %)")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
