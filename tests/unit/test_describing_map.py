"""Describing-function maps (issue 21, item 3, over a plane): the map's prediction at its grid
points against the sweep's at the same points (same method, another vectorisation), against
the simulated amplitude map, the isola of 1dof-friction M_f = 20 Nm as a bistable region, and
the refusals."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lagesh.analysis.dynamics.describing import DescribingSettings
from lagesh.analysis.dynamics.describing_map import (
    DECAYS,
    NO_MODE,
    STABLE_CYCLE,
    UNSTABLE_ONLY,
    describing_map,
    iter_describing_map,
)
from lagesh.analysis.dynamics.describing_sweep import describing
from lagesh.analysis.sweep import GridAxis
from lagesh.cli.main import main
from lagesh.errors import LageshInputError
from lagesh.models import get_model

SETTINGS = DescribingSettings(amplitudes=40)  # fewer amplitudes: faster, the same method


def _sweep_largest_stable(model, params, x: GridAxis, y: GridAxis, settings):  # type: ignore[no-untyped-def]
    """The sweep's prediction along y at every x value: (largest stable amplitude, its
    frequency, smallest unstable amplitude), (ny, nx) each, NaN where none."""
    out = np.full((3, y.n, x.n), np.nan)
    for c, xv in enumerate(x.values):
        r = describing(model, params.replace(**{x.name: float(xv)}), y.name, y.values, settings)
        for row, p in enumerate(r.points):
            stable = [cy for cy in p.cycles if cy.stable]
            unstable = [cy.amplitude for cy in p.cycles if not cy.stable]
            if stable:
                big = max(stable, key=lambda cy: cy.amplitude)
                out[0, row, c], out[1, row, c] = big.amplitude, big.frequency_hz
            if unstable:
                out[2, row, c] = min(unstable)
    return out


@pytest.mark.parametrize("name, extra", [("1dof", {}), ("1dof-friction", {"M_f": 5.0})])
def test_map_equals_the_sweep_at_its_grid_points(name, extra):
    model = get_model(name)
    params = model.defaults(Fz=10000.0, **extra)
    x, y = GridAxis("e", 0.1, 0.16, 3), GridAxis("V", 60, 180, 7)
    m = describing_map(model, params, x, y, SETTINGS)
    amp, freq, thr = _sweep_largest_stable(model, params, x, y, SETTINGS)
    assert np.array_equal(np.isnan(m.amplitude), np.isnan(amp))
    assert np.array_equal(np.isnan(m.unstable_amplitude), np.isnan(thr))
    assert np.isfinite(amp).sum() >= 10  # cycles at most points: the comparison is not empty
    # the same method: equal to the refinement's tolerance (1e-7 relative; measured ≤ 2.0e-7
    # on 1dof, 8.4e-9 on 1dof-friction: a chunk's crossings are refined together)
    np.testing.assert_allclose(m.amplitude, amp, rtol=1e-6)
    np.testing.assert_allclose(m.frequency_hz, freq, rtol=1e-7)
    np.testing.assert_allclose(m.unstable_amplitude, thr, rtol=1e-6)
    assert set(np.unique(m.code)) <= {STABLE_CYCLE, UNSTABLE_ONLY, DECAYS}
    if extra:  # subcritical: unstable cycles below the stable ones, bistable beside the Hopf
        assert np.isfinite(thr).any() and m.bistable.any()
        assert np.all(m.unstable_amplitude[np.isfinite(thr) & np.isfinite(amp)]
                      < m.amplitude[np.isfinite(thr) & np.isfinite(amp)])
    else:  # supercritical: a stable cycle exactly where the equilibrium is unstable
        assert not m.bistable.any() and np.isnan(thr).all()
        assert np.array_equal(m.n_stable > 0, ~m.linear_stable)


@pytest.mark.slow
def test_map_against_the_simulated_amplitude_map():
    """Where the simulated amplitude map settles on a cycle, the predicted amplitude is within
    1 % and the frequency within 0.01 % of it; where it decays, none is predicted. Measured on
    this grid: amplitude ≤ 0.22 %, frequency ≤ 0.002 % (a 4 × 4 grid e 0.08–0.2 m, V 70–160
    m/s, nearer the Hopf curve: ≤ 0.68 % and ≤ 0.003 %; the simulation's amplitude is max ψ of
    a settled window, settled to the rule's tolerance, the prediction the first harmonic)."""
    from lagesh.analysis.dynamics.amplitude_map import amplitude_map
    from lagesh.analysis.integration.verdict import DECAYED, LIMIT_CYCLE

    model = get_model("1dof")
    params = model.defaults(Fz=10000.0)
    x, y = GridAxis("e", 0.1, 0.16, 3), GridAxis("V", 50, 140, 3)
    sim = amplitude_map(model, params, x, y, workers=1)
    pred = describing_map(model, params, x, y)
    cycle = sim.code == LIMIT_CYCLE
    assert cycle.sum() >= 5 and (sim.code == DECAYED).sum() >= 2
    assert np.array_equal(cycle, np.isfinite(pred.amplitude))
    assert np.all(pred.code[sim.code == DECAYED] == DECAYS)
    da = abs(pred.amplitude[cycle] / sim.amplitude[cycle] - 1)
    df = abs(pred.frequency_hz[cycle] / sim.frequency_hz[cycle] - 1)
    assert da.max() < 0.01 and df.max() < 1e-4


def test_the_isola_of_friction_20_is_a_bistable_region():
    """1dof-friction, M_f = 20 Nm, Fz = 10 kN: the equilibrium is stable everywhere, and
    continuation (and AUTO-07p) find the band V 70.02–148.02 m/s bistable at e = 0.1325 m
    (README). The map's bistable region contains every grid point of that band and ends
    within one grid step (2 m/s) of it."""
    model = get_model("1dof-friction")
    params = model.defaults(Fz=10000.0, M_f=20.0)
    x, y = GridAxis("e", 0.1325, 0.1425, 2), GridAxis("V", 64, 154, 46)
    m = describing_map(model, params, x, y)
    assert m.linear_stable.all()  # no Hopf point: an isola
    V = y.values
    inside = (V >= 70.0237) & (V <= 148.016)
    bistable = m.bistable[:, 0]
    assert bistable[inside].all()
    assert not bistable[(V < 70.0237 - 2) | (V > 148.016 + 2)].any()
    assert np.all(m.unstable_amplitude[inside, 0] < m.amplitude[inside, 0])


def test_progress_and_cancel():
    model = get_model("1dof")
    x, y = GridAxis("e", 0.1, 0.2, 2), GridAxis("V", 80, 120, 2)
    gen = iter_describing_map(model, model.defaults(Fz=10000.0), x, y, SETTINGS)
    fractions = []
    try:
        while True:
            fractions.append(next(gen))
    except StopIteration as stop:
        result = stop.value
    assert fractions == sorted(fractions) and fractions[-1] == 1.0 and len(fractions) > 10
    assert result.code.shape == (2, 2)
    gen = iter_describing_map(model, model.defaults(Fz=10000.0), x, y, SETTINGS)
    next(gen), next(gen)
    gen.close()  # a cancel: the generator (and the one it drives) stops at once
    with pytest.raises(StopIteration):
        next(gen)


def test_core_refuses_non_scalar_fixed_parameters():
    model = get_model("1dof")
    with pytest.raises(LageshInputError, match="must be scalars"):
        describing_map(model, model.defaults(Fz=np.array([1e4, 2e4])),
                       GridAxis("e", 0.1, 0.2, 2), GridAxis("V", 80, 120, 2))


# -- the CLI ------------------------------------------------------------------------------
def test_cli_text_json_csv_png(tmp_path: Path, capsys):
    args = ["describing-map", "--model", "1dof-friction", "--set", "Fz=10000", "--set",
            "M_f=5", "--x", "e=0.1:0.16:2", "--y", "V=60:140:3", "--amplitudes",
            "0.001:0.3:30"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "limit cycles by describing function" in out and "bistable (equilibrium stable" in out
    csv_path, png = tmp_path / "m.csv", tmp_path / "m.png"
    assert main([*args, "--json", "--csv", str(csv_path), "--png", str(png)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["x"]["name"] == "e" and len(doc["status"]) == 3 and len(doc["status"][0]) == 2
    assert doc["amplitude_range"] == [0.001, 0.3] and doc["bistable_points"] >= 1
    lines = csv_path.read_text().splitlines()
    assert lines[0].startswith("e,V,status,amplitude_rad") and len(lines) == 1 + 6
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize("extra, message", [
    (["--x", "e=0:0.3:3", "--y", "e=0:0.3:3"], "different parameters"),
    (["--x", "e=0:0.3:600", "--y", "V=1:200:500"], "at most 250,000 points"),
    (["--x", "nope=0:1:3", "--y", "V=1:200:3"], "nope"),
    (["--x", "e=0:0.3", "--y", "V=1:200:3"], "NAME=MIN:MAX:N"),
    (["--x", "e=0:0.3:3", "--y", "V=1:200:3", "--amplitudes", "0.1:0.01:10"], "0 < LO < HI"),
    (["--x", "e=0:0.3:3", "--y", "V=1:200:3", "--samples", "3"], "16 to 4096"),
    (["--x", "e=0:0.3:3", "--y", "V=-5:10:3"], "V range starts"),
])
def test_cli_bad_input_is_one_line_exit_2(extra, message, capsys):
    assert main(["describing-map", "--model", "1dof", *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


def test_no_oscillatory_mode_is_no_prediction():
    """Where the linearisation has real eigenvalues only (1dof, Fz = 19 kN, e = −0.3 m,
    V ≈ 252–258 m/s) there is no oscillation to follow: said so, never a cycle."""
    model = get_model("1dof")
    params = model.defaults(Fz=19000.0)
    x, y = GridAxis("e", -0.3, -0.2, 2), GridAxis("V", 240, 270, 7)
    m = describing_map(model, params, x, y, SETTINGS)
    A, _ = model.state_matrices(params.replace(e=x.values[None, :], V=y.values[:, None]))
    real_only = ~(np.linalg.eigvals(A).imag > 1e-9).any(-1)
    assert real_only.any() and (~real_only).any()
    assert np.array_equal(m.code == NO_MODE, real_only)
    assert np.isnan(m.amplitude[real_only]).all() and not m.predicted[real_only].any()
    assert "no oscillatory mode" in m.counts_text()


@pytest.mark.slow
def test_workers_give_the_same_arrays():
    """Two worker processes (two chunks of 260 points) give the arrays of one process (one
    chunk of 520): the verdicts equal, the amplitudes to the refinement's tolerance (a
    chunk's crossings are refined together until all have converged: measured ≤ 1.1e-9)."""
    model = get_model("1dof")
    params = model.defaults(Fz=10000.0)
    x, y = GridAxis("e", 0.1, 0.16, 4), GridAxis("V", 60, 180, 130)  # 520 points: 2 chunks
    one = describing_map(model, params, x, y, SETTINGS)
    two = describing_map(model, params, x, y, SETTINGS, workers=2)
    assert two.notes["chunks"] >= 2 and two.notes["workers"] == 2
    np.testing.assert_array_equal(one.code, two.code)
    np.testing.assert_allclose(one.amplitude, two.amplitude, rtol=1e-8)
