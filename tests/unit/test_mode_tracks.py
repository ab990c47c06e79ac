"""Every mode along a sweep, followed as a continuous curve (lagesh.analysis.stability.mode_tracks).

Tracks are checked against closed forms (two uncoupled oscillators), against
numpy's eigenvalues, against a twice-as-fine sweep, against the exact
crossing search, and against the participation factors of the mode they
claim to be.
"""

from __future__ import annotations

import textwrap

import numpy as np
import pytest
from numpy.testing import assert_allclose

from lagesh.analysis.stability.critical import critical_values
from lagesh.analysis.stability.mode_tracks import (
    MAX_REFINED,
    MAX_VALUES,
    ModeSweep,
    describe_structure,
    mode_tracks,
)
from lagesh.analysis.stability.modes import COORDINATE_NAMES, identify_modes
from lagesh.errors import LageshInputError
from lagesh.models import get_model, state_matrices
from lagesh.plotting.figures import new_figure
from lagesh.plotting.modes import MODE_SWEEP_SIZE, draw_mode_sweep

SPEEDS = np.linspace(1.0, 200.0, 400)
SHIMMY = {"Fz": 10000.0, "e": 0.1325}

TWO_OSCILLATORS = textwrap.dedent("""
    # Two uncoupled oscillators: their eigenvalues are known in closed form.
    [model]
    name = "two-oscillators"
    title = "two uncoupled oscillators"
    states = ["psi", "dpsi", "delta", "ddelta"]
    input = "M"

    [parameters]
    w1 = { default = 300, unit = "rad/s", description = "yaw natural frequency", min = 0 }
    z1 = { default = 0.02, unit = "", description = "yaw damping ratio" }
    w2 = { default = 100, unit = "rad/s", description = "lateral natural frequency", min = 0 }
    z2 = { default = 0.05, unit = "", description = "lateral damping ratio" }

    [equations]
    psi = "dpsi"
    dpsi = "-w1**2*psi - 2*z1*w1*dpsi + M"
    delta = "ddelta"
    ddelta = "-w2**2*delta - 2*z2*w2*ddelta"
""")

TWINS = textwrap.dedent("""
    [model]
    name = "twin-oscillators"
    title = "two identical uncoupled oscillators"
    states = ["psi", "dpsi", "delta", "ddelta"]

    [parameters]
    w = { default = 300, unit = "rad/s", description = "natural frequency", min = 0 }
    z = { default = 0.02, unit = "", description = "damping ratio" }

    [equations]
    psi = "dpsi"
    dpsi = "-w**2*psi - 2*z*w*dpsi"
    delta = "ddelta"
    ddelta = "-w**2*delta - 2*z*w*ddelta"
""")


def sweep(model: str, name: str = "V", values=SPEEDS, **changes) -> ModeSweep:
    m = get_model(model)
    return mode_tracks(m, m.defaults(**changes), name, values)


def numpy_eigenvalues(model: str, name: str, values, **changes) -> np.ndarray:
    m = get_model(model)
    A = m.state_matrices(m.defaults(**changes).replace(**{name: np.asarray(values)}))[0]
    return np.sort_complex(np.linalg.eigvals(A))


def oscillator(w, z):
    return -z * w + 1j * w * np.sqrt(1 - z**2)


@pytest.fixture(scope="module")
def oscillators(tmp_path_factory):
    path = tmp_path_factory.mktemp("models") / "two_oscillators.toml"
    path.write_text(TWO_OSCILLATORS, encoding="utf-8")
    return get_model(str(path))


# --- what is tracked ------------------------------------------------------------


def test_2dof_tracks_all_five_eigenvalues_as_three_modes():
    # 5 states: the yaw and lateral pairs (2 eigenvalues each) and the tyre pole (1).
    r = sweep("2dof")
    assert sorted(t.name for t in r.tracks) == ["lateral", "tyre", "yaw"]
    assert {t.name: t.kind for t in r.tracks} == {"yaw": "oscillatory", "lateral": "oscillatory",
                                                  "tyre": "real"}
    assert np.all(sum(t.eigenvalue_count for t in r.tracks) == 5)
    assert r.ambiguous == () and not r.unanalysable.any()
    assert 40 < np.min(r.track("yaw").frequency_hz) and np.max(r.track("yaw").frequency_hz) < 60
    assert 15 < np.min(r.track("lateral").frequency_hz) < np.max(r.track("lateral").frequency_hz) < 21
    assert describe_structure(r) == "3 modes for all 5 eigenvalues: 2 oscillatory pairs and 1 real pole"


@pytest.mark.parametrize(("model", "changes"), [("1dof", {}), ("2dof", SHIMMY), ("dst7", {}),
                                                ("1dof", {"c_psi": 800.0})])
def test_tracks_hold_exactly_the_eigenvalues_of_a(model, changes):
    r = sweep(model, **changes)
    ev = numpy_eigenvalues(model, "V", SPEEDS, **changes)
    scale = np.max(np.abs(ev), axis=1, keepdims=True)
    assert_allclose(r.eigenvalues(), ev, rtol=0, atol=1e-12 * scale.max())
    # ... and those of A built at each sampled point alone (another eigvals call)
    m = get_model(model)
    for k in (0, 57, 123, 399):
        A = m.state_matrices(m.defaults(**changes).replace(V=float(SPEEDS[k])))[0]
        one = np.sort_complex(np.linalg.eigvals(A))
        assert_allclose(r.eigenvalues()[k], one, rtol=0, atol=1e-9 * np.max(np.abs(one)))


def test_tracks_are_continuous_and_the_same_curves_on_a_finer_sweep():
    fine_values = np.linspace(1.0, 200.0, 2 * SPEEDS.size - 1)
    coarse, fine = sweep("2dof", **SHIMMY), sweep("2dof", values=fine_values, **SHIMMY)
    assert [t.name for t in coarse.tracks] == [t.name for t in fine.tracks]
    for c, f in zip(coarse.tracks, fine.tracks):
        assert_allclose(c.poles, f.poles[::2], rtol=1e-12, atol=1e-9)
    # Where the sweep is fine (V ≥ 10 m/s, 0.5 m/s apart) no track jumps more than 3 1/s:
    # far less than the modes' distance from each other (a swap would jump that far).
    fast = coarse.values >= 10
    for t in coarse.tracks:
        assert np.max(np.abs(np.diff(t.poles[fast]))) < 3.0, t.name
    ev = np.stack([t.poles for t in coarse.tracks])[:, fast]
    gaps = np.abs(ev[:, None, :] - ev[None, :, :])
    assert np.min(gaps[~np.eye(len(coarse.tracks), dtype=bool)]) > 90.0


def test_a_coarse_sweep_is_refined_internally_not_mismatched():
    r = sweep("2dof", values=[1.0, 100.0, 200.0])
    fine = sweep("2dof")
    assert r.internal_points > 3
    for t in r.tracks:
        assert_allclose(t.poles[[0, -1]], fine.track(t.name).poles[[0, -1]], rtol=1e-12)


# --- crossing frequencies are not swapped ---------------------------------------


def test_crossing_frequencies_follow_the_closed_form_not_the_sorted_order(oscillators):
    w2 = np.linspace(100.0, 500.0, 201)  # the lateral frequency crosses the yaw one at ~300
    r = mode_tracks(oscillators, oscillators.defaults(), "w2", w2)
    yaw, lateral = r.track("yaw"), r.track("lateral")
    assert_allclose(yaw.poles, oscillator(300.0, 0.02), rtol=1e-12)
    assert_allclose(lateral.poles, oscillator(w2, 0.05), rtol=1e-12)
    high = np.maximum(yaw.frequency_hz, lateral.frequency_hz)  # what sorting would call one mode
    assert np.any(high != yaw.frequency_hz) and np.any(high != lateral.frequency_hz)
    assert r.ambiguous == ()


def test_coincident_eigenvalues_are_reported_not_passed_over(oscillators):
    # Equal damping: at w2 = w1 = 300 rad/s the two pairs coincide exactly.
    w2 = np.linspace(100.0, 500.0, 201)
    r = mode_tracks(oscillators, oscillators.defaults(z2=0.02), "w2", w2)
    assert len(r.ambiguous) == 1 and r.ambiguous[0] == pytest.approx(300.0, abs=1e-6)
    assert_allclose(r.track("yaw").poles, oscillator(300.0, 0.02), rtol=1e-12)
    assert_allclose(r.track("lateral").poles, oscillator(w2, 0.02), rtol=1e-12)


def test_modes_coincident_everywhere_are_reported_with_bounded_work(tmp_path):
    # Two identical oscillators: a double pair at every value, which no step resolves.
    path = tmp_path / "twins.toml"
    path.write_text(TWINS, encoding="utf-8")
    m = get_model(str(path))
    w = np.linspace(100.0, 500.0, 50)
    r = mode_tracks(m, m.defaults(), "w", w)
    assert len(r.ambiguous) > 40 and r.internal_points <= MAX_REFINED * w.size
    lam = oscillator(w, 0.02)
    expected = np.sort_complex(np.stack([lam, lam, lam.conj(), lam.conj()], axis=1))
    assert_allclose(r.eigenvalues(), expected, rtol=1e-9)
    assert describe_structure(r) == "2 modes for all 4 eigenvalues: 2 oscillatory pairs"


def test_dst7_fore_aft_mode_crosses_yaw_and_lateral_without_a_swap():
    # Fore-aft bending (k_beta) is decoupled from the rest in the linearisation: its
    # frequency passes through the yaw (9.4 Hz) and lateral (11.7 Hz) ones.
    k_beta = np.linspace(6e5, 3e6, 200)
    r = sweep("dst7", "k_beta", k_beta)
    names = {t.name for t in r.tracks}
    assert names == {"yaw", "lateral", "fore-aft", "tyre"}
    fa, yaw, lat = (r.track(n).frequency_hz for n in ("fore-aft", "yaw", "lateral"))
    assert fa[0] < yaw[0] < lat[0] and yaw[-1] < lat[-1] < fa[-1]
    assert np.ptp(yaw) < 0.1 and np.ptp(lat) < 0.1
    m = get_model("dst7")
    A = np.broadcast_to(m.state_matrices(m.defaults().replace(k_beta=k_beta))[0], (200, 7, 7))
    for k in range(0, 200, 7):
        modes = identify_modes(A[k], m.coordinates, m.states)
        for name, coord in (("fore-aft", "beta"), ("yaw", "psi"), ("lateral", "delta")):
            pole = r.track(name).poles[k]
            nearest = min(modes, key=lambda md: abs(md.pole - pole))
            assert nearest.coordinate == coord and abs(nearest.pole - pole) < 1e-9 * abs(pole)


def test_veering_modes_are_named_by_their_characters_in_order():
    # Lateral stiffness: the lateral mode rises through the yaw one; coupled, the two
    # curves veer, so the curve that starts as one mode ends as the other.
    r = sweep("2dof", "k_delta", np.linspace(1e5, 1e8, 300))
    assert sorted(t.name for t in r.tracks) == ["lateral→yaw", "tyre", "yaw→lateral"]


def test_a_pair_that_splits_into_real_poles_keeps_every_eigenvalue():
    # Heavy yaw damping: the yaw pair meets the real axis (c_psi ≈ 1070 Nm s/rad).
    c = np.linspace(20.0, 2000.0, 400)
    r = sweep("1dof", "c_psi", c)
    yaw = r.track("yaw")
    assert yaw.kind == "mixed" and yaw.oscillatory[0] and not yaw.oscillatory[-1]
    split = int(np.argmin(yaw.oscillatory))
    assert 1000 < c[split] < 1100
    assert np.all(sum(t.eigenvalue_count for t in r.tracks) == 3)
    assert len(r.tracks) == 3  # never more tracks than states
    assert_allclose(r.eigenvalues(), numpy_eigenvalues("1dof", "c_psi", c), atol=1e-9)
    assert np.all(yaw.damping_ratio[~yaw.oscillatory & yaw.exists] == 1.0)
    assert "a pair splits into two real poles" in describe_structure(r)


# --- stability changes -------------------------------------------------------------


@pytest.mark.parametrize("model", ["1dof", "2dof"])
@pytest.mark.parametrize("changes", [SHIMMY, {"e": 0.1325}, {}])
def test_yaw_damping_changes_sign_exactly_where_critical_values_cross(model, changes):
    r = sweep(model, **changes)
    m = get_model(model)
    crit = critical_values(m, m.defaults(**changes), "V", 1.0, 200.0)
    zeta = r.track("yaw").damping_ratio
    flips = np.flatnonzero(np.sign(zeta[:-1]) != np.sign(zeta[1:]))
    holding = np.searchsorted(SPEEDS, [c.value for c in crit.crossings]) - 1
    assert list(flips) == list(holding)
    assert [c.value for c in r.changes] == [c.value for c in crit.crossings]
    assert all(c.mode == "yaw" and c.kind == "hopf" for c in r.changes)
    assert len(r.changes) == (0 if not changes else 2)
    for c in r.changes:  # at the crossing the yaw pole sits on the axis at the Hopf frequency
        k = int(np.searchsorted(SPEEDS, c.value))
        assert_allclose(r.track("yaw").frequency_hz[k - 1:k + 1], c.frequency_hz, rtol=0.01)


def test_dst7_changes_are_attributed_to_the_mode_that_crosses():
    r = sweep("dst7")
    assert [(c.mode, c.direction) for c in r.changes] == [
        ("lateral", "stabilising"), ("yaw", "destabilising"), ("yaw", "stabilising")]
    for c in r.changes:
        k = int(np.searchsorted(r.values, c.value))
        re = r.track(c.mode).real
        assert np.sign(re[k - 1]) != np.sign(re[k])


def test_a_model_file_gives_the_same_tracks_as_the_closed_form():
    path = "tests/unit/model_files/design_1dof.toml"
    from_file, closed = sweep(path, **SHIMMY), sweep("1dof", **SHIMMY)
    assert [t.name for t in from_file.tracks] == [t.name for t in closed.tracks]
    for a, b in zip(from_file.tracks, closed.tracks):
        assert_allclose(a.poles, b.poles, rtol=1e-9)
    assert [c.value for c in from_file.changes] == pytest.approx([c.value for c in closed.changes],
                                                                 rel=1e-9)


# --- refused requests ----------------------------------------------------------------


@pytest.mark.parametrize(("name", "values", "says"), [
    ("V", [100.0], "at least 2 values"),
    ("V", [1.0, 3.0, 2.0], "strictly increasing"),
    ("V", [1.0, np.nan], "finite"),
    ("V", [0.0, 100.0], "V range starts at 0"),
    ("speed", [1.0, 2.0], "speed"),
    ("k_delta", [1.0, 2.0], "k_delta is not a parameter of the 1dof model"),
    ("V", np.linspace(1, 200, MAX_VALUES + 1), f"at most {MAX_VALUES}"),
])
def test_bad_sweeps_are_refused(name, values, says):
    with pytest.raises(LageshInputError, match=says):
        sweep("1dof", name, values)


# --- the figure --------------------------------------------------------------------


def test_the_figure_draws_every_mode_and_marks_the_changes():
    r = sweep("2dof", **SHIMMY)
    fig = new_figure(*MODE_SWEEP_SIZE)
    damping, frequency, locus = draw_mode_sweep(fig, r).axes
    # One legend for the three panels, under them (inside a panel it would hide crossings).
    assert damping.get_legend() is None and locus.get_legend() is None
    (legend,) = fig.legends
    texts = [t.get_text() for t in legend.get_texts()]
    assert texts[:2] == ["yaw", "lateral"] and "stability change (exact)" in texts
    assert "tyre" in texts and texts.count("yaw") == 1
    assert "(m/s)" in frequency.get_xlabel() and "Hz" in frequency.get_ylabel()
    assert "1/s" in locus.get_xlabel() and "rad/s" in locus.get_ylabel()
    assert len(fig.axes) == 4  # the three panels and the colour bar
    assert fig.axes[-1].get_ylabel() == "aircraft (rolling) speed V (m/s)"
    labels = [t.get_text() for t in damping.texts]
    assert len(labels) == 2 and all(lab.endswith("yaw") for lab in labels)
    fig.canvas.draw()


def test_batched_naming_agrees_with_identify_modes_at_every_value():
    # The names come from participation factors computed for every value at once; at each
    # value they must be what identify_modes says of the pole there.
    m = get_model("dst7")
    params = m.defaults()
    values = np.linspace(5.0, 95.0, 31)
    result = mode_tracks(get_model("dst7"), params, "V", values)
    A, _ = state_matrices("dst7", params.replace(V=values))
    for k in range(0, values.size, 5):
        modes = identify_modes(A[k], m.coordinates, m.states)
        for t in result.tracks:
            if "→" in t.name or np.isnan(t.poles[k]):
                continue
            nearest = min(modes, key=lambda md: abs(md.pole - t.poles[k]))
            assert COORDINATE_NAMES.get(nearest.coordinate, nearest.coordinate) == \
                t.name.split(" ")[0]
