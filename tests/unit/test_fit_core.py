"""The fit's core (lagesh.analysis.fit): bad data refused, exact sensitivities, a
noise-free fit recovering the truth, confounded parameters reported and separated."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lagesh.analysis.fit import FitRequest, Record, fit, read_modal, read_record
from lagesh.analysis.fit.sensitivity import Run, Sensitivities, SensitivityParts
from lagesh.errors import LageshInputError
from lagesh.models import get_model

T = np.arange(600) * 5e-4  # 0.3 s at 2 kHz


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def _csv(t, psi):
    return "t,psi\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, psi))


@pytest.fixture(scope="module")
def one():
    return get_model("1dof")


@pytest.mark.parametrize(("rows", "match"), [
    (lambda t, y: (t[::-1], y), "row 3: t = .* earlier than the row before"),
    (lambda t, y: (np.r_[t[:5], t[4], t[6:]], y), "row 7: t = .* repeated"),
    (lambda t, y: (t, np.r_[y[:3], np.nan, y[4:]]), "row 5, column psi: 'nan'"),
    (lambda t, y: (t, y * 180 / np.pi * 50), "column psi: .* implausible for an angle"),
    (lambda t, y: (t[:10], y[:10]), "10 samples; allowed: at least 20"),
    (lambda t, y: (t[:30] * 0.1, y[:30]), "allowed: at least one period"),
])
def test_bad_records_are_refused_naming_the_row_or_column(tmp_path, one, rows, match):
    t, y = rows(T, 0.01 * np.cos(300 * T))
    p = _write(tmp_path, "r.csv", _csv(t, y))
    with pytest.raises(LageshInputError, match=match):
        read_record(p, one, {"V": 30.0})


def test_unknown_column_and_bad_operating_point_refused(tmp_path, one):
    p = _write(tmp_path, "r.csv", "t,yaw\n" + "".join(f"{a},0\n" for a in T))
    with pytest.raises(LageshInputError, match="column 'yaw' .* allowed columns: t, psi"):
        read_record(p, one, {"V": 30.0})
    good = _write(tmp_path, "g.csv", _csv(T, 0.01 * np.cos(300 * T)))
    with pytest.raises(LageshInputError, match="V = -30 is out of range"):
        read_record(good, one, {"V": -30.0})
    with pytest.raises(LageshInputError, match="'Vx' is not a parameter"):
        read_record(good, one, {"Vx": 30.0})


def test_bad_modal_files_refused(tmp_path, one):
    p = _write(tmp_path, "m.csv", "V,frequency_hz,damping_ratio\n30,50,5\n")
    with pytest.raises(LageshInputError, match="row 2, column damping_ratio: 5; .*not percent"):
        read_modal(p, one)
    p = _write(tmp_path, "m.csv", "V,freq,damping_ratio\n30,50,0.05\n")
    with pytest.raises(LageshInputError, match="column 'freq' is unknown"):
        read_modal(p, one)
    p = _write(tmp_path, "m.csv", "V,frequency_hz,damping_ratio,mode\n30,50,0.05,yaw\n")
    assert read_modal(p, one)[0].mode == "yaw"


@pytest.mark.parametrize(("name", "free", "x0"), [
    ("1dof", ("k_psi", "c_psi", "sigma", "C_m_alpha"), [0.02, 0.0, 0.0]),
    ("2dof", ("k_psi", "c_delta", "sigma", "lg"), [0.02, 0.0, 0.01, 0.0, 0.0]),
])
def test_sensitivities_match_central_differences(name, free, x0):
    m = get_model(name)
    parts = SensitivityParts(m, free)
    p = m.defaults(V=40.0)
    runs = [Run(T, tuple(float(v) for v in p.as_dict().values()), tuple(range(m.n_states)))]
    sens = Sensitivities(parts, runs)
    theta = np.array([float(p.as_dict()[k]) for k in free])
    x0 = np.array([x0])
    (_y, S), = sens.evaluate(theta, x0)
    for a in range(len(free)):
        h = 1e-5 * abs(theta[a])
        tp, tm = theta.copy(), theta.copy()
        tp[a] += h
        tm[a] -= h
        fd = (sens.evaluate(tp, x0, False)[0][0] - sens.evaluate(tm, x0, False)[0][0]) / (2 * h)
        an = S[:, :, m.n_states + a]
        np.testing.assert_allclose(an, fd, rtol=0, atol=2e-6 * np.abs(an).max())
    h = 1e-7
    xp, xm = x0.copy(), x0.copy()
    xp[0, 1] += h
    xm[0, 1] -= h
    fd = (sens.evaluate(theta, xp, False)[0][0] - sens.evaluate(theta, xm, False)[0][0]) / (2 * h)
    np.testing.assert_allclose(S[:, :, 1], fd, rtol=0, atol=2e-6 * np.abs(S[:, :, 1]).max())


def _records(m, truth, cases, psi0=0.01, noise=0.0, seed=1):
    """Independent data: scipy's solve_ivp on the model's plain f, tight tolerances."""
    rng = np.random.default_rng(seed)
    out = []
    for k, at in enumerate(cases):
        f = m.scalar_rhs(m.defaults(**truth, **at))
        s = solve_ivp(f, (0, T[-1]), [psi0, 0, 0], t_eval=T,
                      method="DOP853", rtol=1e-12, atol=1e-14)
        out.append(Record(f"r{k}", T, {"psi": s.y[0] + noise * psi0 *
                                        rng.standard_normal(T.size)}, dict(at)))
    return tuple(out)


def test_noise_free_fit_recovers_the_truth(one):
    truth = {"k_psi": 80000.0, "c_psi": 40.0}
    recs = _records(one, truth, [{"V": 20.0}, {"V": 50.0}])
    res = fit(FitRequest(one, one.defaults(), ("k_psi", "c_psi"), {}, recs, starts=0))
    assert res.converged, res.message
    for k, v in truth.items():
        assert res.parameters[k].value == pytest.approx(v, rel=1e-6)
        assert res.identifiable[k][0]
    doc = res.document()
    assert set(doc["parameters"]) == set(truth) and doc["converged"]


def test_confounded_tyre_derivatives_are_named_then_separated_by_a_second_e(one):
    truth = {"C_m_alpha": -2.0, "C_f_alpha": 20.0}
    free = ("C_m_alpha", "C_f_alpha")
    bounds = {"C_m_alpha": (-6.0, 2.0), "C_f_alpha": (5.0, 60.0)}
    one_e = _records(one, truth, [{"V": 30.0, "e": 0.05}, {"V": 60.0, "e": 0.05}],
                     psi0=1e-3, noise=1e-2)
    res = fit(FitRequest(one, one.defaults(), free, bounds, one_e, starts=0))
    assert not res.identifiable["C_m_alpha"][0] and not res.identifiable["C_f_alpha"][0]
    assert res.unidentified == ("C_m_alpha − 0.05·C_f_alpha",)
    assert "only C_m_alpha − 0.05·C_f_alpha is determined" in res.identifiable["C_f_alpha"][1]
    assert res.parameters["C_f_alpha"].interval == "bounds"
    two_e = one_e + _records(one, truth, [{"V": 40.0, "e": 0.2}], psi0=1e-3, noise=1e-2,
                             seed=2)
    res = fit(FitRequest(one, one.defaults(), free, bounds, two_e, starts=0))
    assert res.identifiable["C_m_alpha"][0] and res.identifiable["C_f_alpha"][0], res.message
    for k, v in truth.items():
        lo, hi = res.parameters[k].ci95
        assert lo < v < hi


def test_requests_that_cannot_be_fitted_are_refused(one):
    recs = _records(one, {}, [{"V": 30.0}])
    with pytest.raises(LageshInputError, match="not a parameter"):
        fit(FitRequest(one, one.defaults(), ("k_zeta",), {}, recs))
    with pytest.raises(LageshInputError, match="LO < HI"):
        fit(FitRequest(one, one.defaults(), ("k_psi",), {"k_psi": (2e5, 1e5)}, recs))
    with pytest.raises(LageshInputError, match="outside the model's bounds"):
        fit(FitRequest(one, one.defaults(), ("sigma",), {"sigma": (-1.0, 1.0)}, recs))
    with pytest.raises(LageshInputError, match="no data"):
        fit(FitRequest(one, one.defaults(), ("k_psi",), {}))
    with pytest.raises(LageshInputError, match="free and also fixed"):
        fit(FitRequest(one, one.defaults(), ("V",), {}, recs))


def test_noise_free_modal_points_recover_the_truth(one):
    import math

    from lagesh.analysis.fit import ModalPoint

    truth = one.defaults(k_psi=80000.0, c_psi=40.0)
    pts = []
    for V in (20.0, 40.0, 60.0, 80.0, 100.0):
        A, _ = one.state_matrices(one.bind({**truth.as_dict(), "V": V}))
        ev = np.linalg.eigvals(np.asarray(A, dtype=float).reshape(3, 3))
        lam = ev[np.argmax(ev.imag)]
        pts.append(ModalPoint(V, lam.imag / (2 * math.pi), -lam.real / abs(lam),
                              "yaw" if V > 50 else None))
    res = fit(FitRequest(one, one.defaults(), ("k_psi", "c_psi"), {}, modal=tuple(pts)))
    assert res.converged, res.message
    assert res.parameters["k_psi"].value == pytest.approx(80000.0, rel=1e-9)
    assert res.parameters["c_psi"].value == pytest.approx(40.0, rel=1e-9)
