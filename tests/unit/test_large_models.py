"""Gear-sized models (10, 20, 40 states) whose eigenvalues are known by construction:
every map method is right at every point off the boundary, or refused in one line.

"Off the boundary": not ``ConstructedModel.near_boundary(rtol=1e-3)`` — no mode's real
part within 1e-3 of its frequency of zero.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lagesh.analysis.progress import run
from lagesh.analysis.stability.certified import CERTIFIED_MIN_STATES, iter_certified_grid
from lagesh.analysis.stability.maps import quick_stability_map, stability_map
from lagesh.analysis.stability.study import StudyAxis, parameter_study
from lagesh.analysis.stability.trust import RouthUntrusted, routh_trust_for
from lagesh.analysis.stability.verdict import grid_stability
from lagesh.analysis.sweep import GridAxis
from lagesh.analysis.uncertainty.distributions import parse_vary
from lagesh.analysis.uncertainty.probability_map import probability_map
from lagesh.analysis.uncertainty.robust import robust_sweep, sample_matrices
from lagesh.cli.main import main
from lagesh.models import load_model_file
from tests.support.constructed import ConstructedModel, constructed_model

X_AXIS = "e=-0.3:0.3:{n}"
Y_AXIS = "V=0:200:{n}"


def axes(n: int) -> tuple[GridAxis, GridAxis]:
    return GridAxis("e", -0.3, 0.3, n), GridAxis("V", 0.0, 200.0, n)


def truth(cm: ConstructedModel, x: GridAxis, y: GridAxis, shift: float = 0.0):
    """(stable, decidable) over the grid: decidable = not near the boundary (1e-3)."""
    E, V = np.meshgrid(x.values, y.values)
    return cm.stable(V + shift, E), ~cm.near_boundary(V + shift, E, rtol=1e-3)


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("large_models")


_loaded: dict[tuple[int, int], tuple[ConstructedModel, object, Path]] = {}


def model(folder: Path, n: int, seed: int):
    key = (n, seed)
    if key not in _loaded:
        cm = constructed_model(n, seed, name=f"large{n}s{seed}")
        path = cm.write(folder)
        _loaded[key] = (cm, load_model_file(path), path)
    return _loaded[key]


def shifted_model(folder: Path, n: int, seed: int):
    """The constructed model with V replaced by V + k (a third parameter, for studies and
    uncertain parameters): its eigenvalues at (V, e, k) are those of the original at
    (V + k, e)."""
    cm = constructed_model(n, seed, name=f"shifted{n}s{seed}")
    text = cm.text().replace("*V", "*(V + k)").replace(
        'e = { default', 'k = { default = 0.0, unit = "m/s", description = "speed shift", '
        'min = -1e6, max = 1e6 }\ne = { default', 1)
    path = folder / f"{cm.name}.toml"
    path.write_text(text)
    return cm, load_model_file(path), path


CASES = [(10, 0), (10, 4), (20, 0), (20, 1), pytest.param(40, 0, marks=pytest.mark.slow)]


@pytest.mark.parametrize(("n", "seed"), CASES)
def test_every_map_method_is_right_or_refused(folder, n, seed):
    cm, m, _ = model(folder, n, seed)
    x, y = axes(200 if n < 40 else 96)
    want, decidable = truth(cm, x, y)
    assert decidable.mean() > 0.9 and 0.05 < want.mean() < 0.95  # a map worth testing
    for method in ("eigen", None):
        got = stability_map(m, m.defaults(), x, y, method)
        assert got.method == "eigen"
        wrong = np.count_nonzero((got.stable != want) & decidable)
        assert wrong == 0, f"{method}: {wrong} points wrong"
        assert np.all(got.unstable_roots >= 0)
    note = stability_map(m, m.defaults(), x, y).extras["method_note"]
    assert note == f"method: eigen (Routh–Hurwitz not trustworthy for {n} states)"
    with pytest.raises(RouthUntrusted, match=f"not trustworthy for this {n}-state model"):
        stability_map(m, m.defaults(), x, y, "routh")


def test_certified_counts_of_unstable_roots_are_the_known_ones(folder):
    cm, m, _ = model(folder, 20, 1)
    x, y = axes(200)
    got = stability_map(m, m.defaults(), x, y, "eigen")
    E, V = np.meshgrid(x.values, y.values)
    s = cm.real_parts(V, E) / cm.omega
    clear = np.all(np.abs(s) > 1e-3, axis=-1)  # no mode near the axis: the count is known
    count = 2 * np.sum(s > 0, axis=-1)
    assert np.array_equal(got.unstable_roots[clear], count[clear])
    exact = got.extras["max_real_exact"]
    assert got.extras["certified"]["eigen_points"] == int(exact.sum()) < exact.size // 5
    # max_real: exact (to rounding) where eigenvalues were computed, NaN elsewhere
    known = cm.real_parts(V, E).max(axis=-1)
    np.testing.assert_allclose(got.max_real[exact], known[exact], rtol=1e-6, atol=1e-6)
    assert np.all(np.isnan(got.max_real[~exact]))


@pytest.mark.parametrize(("n", "seed"), [(4, 3), (6, 0), (8, 1)])
def test_small_models_keep_routh_where_it_is_trustworthy(folder, n, seed):
    cm, m, _ = model(folder, n, seed)
    x, y = axes(120)
    assert routh_trust_for(m, m.defaults(), x, y).trusted
    want, decidable = truth(cm, x, y)
    for method in ("routh", None, "eigen"):
        got = stability_map(m, m.defaults(), x, y, method)
        assert got.method == (method or "routh")
        assert np.count_nonzero((got.stable != want) & decidable) == 0
        assert "method_note" not in got.extras


def test_untrusted_by_conditioning_is_refused_with_the_reason(folder, monkeypatch):
    """At ≤ 8 states the rule is the sampled check: a polynomial whose roots move by more
    than TRUST_RTOL of their size under coefficient rounding is refused."""
    from lagesh.analysis.stability import trust

    _, m, _ = model(folder, 8, 1)
    x, y = axes(50)
    monkeypatch.setattr(trust, "COEFFICIENT_EPS", 1e-3)  # as if the coefficients were poor
    monkeypatch.setattr(trust, "_cache", type(trust._cache)())
    verdict = routh_trust_for(m, m.defaults(), x, y)
    assert not verdict.trusted and verdict.samples > 0
    assert "too badly conditioned" in verdict.reason and "use --method eigen" in verdict.reason
    got = stability_map(m, m.defaults(), x, y)
    assert got.method == "eigen" and "badly conditioned" in got.extras["method_note"]


def one_line_refusal(capsys, argv: list[str]) -> str:
    assert main(argv) == 2
    _, err = capsys.readouterr()
    assert "Traceback" not in err and err.count("\n") == 1, err
    return err


@pytest.mark.parametrize("n", [10, 20])
def test_cli_map_methods(folder, capsys, n):
    cm, _, path = model(folder, n, 0)
    grid = ["--x", X_AXIS.format(n=60), "--y", Y_AXIS.format(n=60)]
    err = one_line_refusal(capsys, ["map", "--model", str(path), *grid, "--method", "routh"])
    assert f"Routh–Hurwitz is not trustworthy for this {n}-state model" in err
    assert "use --method eigen" in err and len(err) < 260
    assert main(["map", "--model", str(path), *grid]) == 0
    out = capsys.readouterr().out
    assert "eigen map" in out and f"method: eigen (Routh–Hurwitz not trustworthy for {n} states)" in out
    x, y = axes(60)
    want, decidable = truth(cm, x, y)
    printed = float(out.split("points stable")[0].split(": ")[-1].split(" %")[0])
    assert abs(printed - 100 * want.mean()) <= 100 * (~decidable).mean() + 0.01
    assert main(["map", "--model", str(path), *grid, "--method", "eigen", "--json"]) == 0
    import json

    data = json.loads(capsys.readouterr().out)
    assert data["method"] == "eigen" and data["boundary"] is None
    assert "no exact boundary curves" in data["boundary_note"]


def test_cli_study_methods(folder, capsys):
    _, _, path = shifted_model(folder, 20, 0)
    grid = ["--x", X_AXIS.format(n=40), "--y", Y_AXIS.format(n=40), "--rows", "k=0,30"]
    err = one_line_refusal(capsys, ["study", "--model", str(path), *grid, "--method", "routh"])
    assert "not trustworthy for this 20-state model" in err
    assert main(["study", "--model", str(path), *grid]) == 0
    out = capsys.readouterr().out
    assert "eigen study" in out and "not trustworthy for 20 states" in out


def test_quick_map_of_a_large_model_uses_eigenvalues(folder):
    cm, m, _ = model(folder, 20, 0)
    x, y = axes(80)
    preview = quick_stability_map(m, m.defaults(), x, y)
    assert preview.extras["preview"] is True and preview.method == "eigen"
    assert "not trustworthy" in preview.extras["method_note"]
    want, decidable = truth(cm, x, y)
    assert np.count_nonzero((preview.stable != want) & decidable) == 0
    # a coarse frame (fewer points than the blocks pay off for): batched eigenvalues
    x, y = axes(24)
    coarse = quick_stability_map(m, m.defaults(), x, y)
    want, decidable = truth(cm, x, y)
    assert coarse.method == "eigen" and coarse.extras["preview"] is True
    assert np.count_nonzero((coarse.stable != want) & decidable) == 0


def test_study_of_a_large_model(folder):
    cm, m, _ = shifted_model(folder, 20, 1)
    x, y = axes(60)
    study = parameter_study(m, m.defaults(), x, y, StudyAxis("k", (0.0, 40.0)))
    assert study.method == "eigen" and "20 states" in study.method_note
    for (k,), row in zip([(0.0,), (40.0,)], study.maps):
        want, decidable = truth(cm, x, y, shift=k)
        assert np.count_nonzero((row[0].stable != want) & decidable) == 0
    with pytest.raises(RouthUntrusted):
        parameter_study(m, m.defaults(), x, y, StudyAxis("k", (0.0,)), method="routh")


def test_robust_sweep_and_probability_map_of_a_large_model(folder):
    cm, m, _ = shifted_model(folder, 20, 0)
    p = m.defaults(e=0.1)
    varied = (parse_vary("k=uniform:-20:20", m, p),)
    sweep = GridAxis("V", 0.0, 200.0, 21)
    N = 32
    r = robust_sweep(m, p, sweep, varied, samples=N, seed=3)
    XA, XB = sample_matrices(varied, N, 3)
    k = np.concatenate([XA[:, 0], XB[:, 0]])  # the 2N samples behind each probability
    V = sweep.values[:, None] + k[None, :]
    E = np.full_like(V, 0.1)
    stable = cm.stable(V, E)
    near = cm.near_boundary(V, E, rtol=1e-3)
    clear = ~near.any(axis=1)
    assert clear.sum() >= 10
    np.testing.assert_array_equal(r.unstable[clear], (~stable).sum(axis=1)[clear])
    worst = cm.real_parts(V, E).max(axis=-1).max(axis=1)
    np.testing.assert_allclose(r.worst_real, worst, rtol=1e-7, atol=1e-7)
    # the probability over a plane
    x, y = GridAxis("e", -0.3, 0.3, 12), GridAxis("V", 0.0, 200.0, 12)
    pm = probability_map(m, p, x, y, varied, samples=8, seed=1)
    assert pm.deterministic.method == "eigen"
    from lagesh.analysis.uncertainty.distributions import sobol_points

    ks = varied[0].values(sobol_points(1, 8, 1)[:, 0])
    Eg, Vg = np.meshgrid(x.values, y.values)
    Vs = Vg[..., None] + ks
    Es = np.broadcast_to(Eg[..., None], Vs.shape)
    ok = ~cm.near_boundary(Vs, Es, rtol=1e-3).any(axis=-1)
    expected = (~cm.stable(Vs, Es)).sum(axis=-1)
    np.testing.assert_array_equal(pm.unstable[ok], expected[ok])


def nonlinear_text(n: int, seed: int, name: str) -> str:
    """A model whose A depends nonlinearly on V and e (V², V·e, 1/(1 + V/50), sin(V/40)·
    cos(5e), a log that is not finite below V = 20: no linearisation there) and whose eigenvectors turn with them:
    the certified blocks' linear model has a remainder, and Gershgorin off-diagonals."""
    rng = np.random.default_rng(seed)
    cm = constructed_model(n, seed)
    A3 = rng.standard_normal((n, n)) * 2e-4
    A4 = rng.standard_normal((n, n)) * 2e-6
    A5 = rng.standard_normal((n, n)) * 0.3
    A6 = rng.standard_normal((n, n)) * 0.8
    lines = cm.text().replace(f'name = "{cm.name}"', f'name = "{name}"').split("\n")
    start = lines.index("[equations]") + 1
    lines = lines[:start]
    for i in range(n):
        c = [float(v) for j in range(n) for v in (cm.A0[i, j], cm.A1[i, j], cm.A2[i, j],
                                                  A3[i, j], A4[i, j], A5[i, j], 0.01 * A5[j, i],
                                                  A6[i, j])]
        terms = [f"({c[8 * j]!r} + {c[8 * j + 1]!r}*V + {c[8 * j + 2]!r}*e"
                 f" + {c[8 * j + 3]!r}*V*e + {c[8 * j + 4]!r}*V**2"
                 f" + {c[8 * j + 5]!r}/(1 + V/50) + {c[8 * j + 6]!r}*log(V - 20)"
                 f" + {c[8 * j + 7]!r}*sin(V/40)*cos(5*e))*x{j}"
                 for j in range(n)]
        lines.append(f'x{i} = "' + " + ".join(terms) + '"')
    text = "\n".join(lines) + "\n"
    return text.replace("V = { default = 50.0", "V = { default = 120.0")


def test_certified_map_equals_batched_eigenvalues_where_it_matters(folder):
    """On a model nonlinear in its parameters, with a region without a linearisation, the
    certified map gives the batched eigenvalues' verdict and unstable-root count at every
    point whose eigenvalues are off a 1e-6 band of the axis."""
    n = 12
    assert n >= CERTIFIED_MIN_STATES
    path = folder / "nonlinear12.toml"
    path.write_text(nonlinear_text(n, 5, "nonlinear12"))
    m = load_model_file(path)
    x, y = GridAxis("e", -0.3, 0.3, 160), GridAxis("V", 0.0, 200.0, 150)
    cert = run(iter_certified_grid(m, m.defaults(), x, y))
    grid = m.defaults().replace(e=x.values[None, :], V=y.values[:, None])
    with np.errstate(all="ignore"):
        ref = grid_stability(m, grid, "eigen")
        A = m.state_matrices(grid)[0]
        ok = np.all(np.isfinite(A), axis=(-2, -1))
        ev = np.linalg.eigvals(np.where(ok[..., None, None], A, 0.0))
    band = np.min(np.abs(ev.real) / np.maximum(np.abs(ev), 1e-300), axis=-1) <= 1e-6
    off = ~band | ~ok
    assert (~ok).sum() > 100 and 0.05 < ref.stable[ok].mean() < 0.95
    assert np.array_equal(cert.stable[off], ref.stable[off])
    assert np.array_equal(cert.unstable_roots[off], ref.unstable_roots[off])
    assert np.all(cert.unstable_roots[~ok] == -1)
    # blocks decided a share of the points by the bound alone (the rest, near lightly damped
    # modes that the nonlinear coupling moves, got their eigenvalues)
    assert sum(cert.certified.values()) > 0.1 * cert.stable.size
    np.testing.assert_allclose(cert.max_real[cert.exact & ok], ref.max_real[cert.exact & ok],
                               rtol=1e-9, atol=1e-9)


def test_boundary_of_a_large_model_is_refused_and_the_map_keeps(folder):
    from lagesh.analysis.stability.boundary import map_boundary, stability_boundary

    _, m, _ = model(folder, 20, 0)
    x, y = axes(40)
    with pytest.raises(RouthUntrusted, match="no exact boundary curves"):
        stability_boundary(m, m.defaults(), x, y)
    b = map_boundary(stability_map(m, m.defaults(), x, y))
    assert b.curves == () and "not trustworthy for this 20-state model" in b.problem
    assert b.summary()["problem"] == b.problem
