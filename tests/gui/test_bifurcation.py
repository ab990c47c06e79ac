"""Bifurcation tab: a small nonlinear sweep drawn and summarised, cancel, validation."""

from __future__ import annotations

import numpy as np
import pytest

from lagesh.analysis.dynamics import limit_cycle as core
from lagesh.analysis.dynamics.limit_cycle import bifurcation
from lagesh.analysis.integration.verdict import SettleRule
from lagesh.analysis.sweep import GridAxis
from lagesh.gui.tabs import bifurcation as tab_module
from lagesh.gui.worker import active_workers
from lagesh.models import GearParameters, get_model
from tests.gui.helpers import choose

POINT = GearParameters(e=0.1325, Fz=10000.0)


@pytest.fixture
def bif(window):
    tab = window.tab("bifurcation")
    window.tab_widget.setCurrentWidget(tab)
    return tab


def small_sweep(ui, tab, n: int = 4, workers: int = 2) -> None:  # type: ignore[no-untyped-def]
    """e = 0.1325 m, Fz = 10000 N, V 60…180 m/s at ``n`` points, runs of at most 3 s."""
    for key, text in (("e", "0.1325"), ("Fz", "10000"), ("sweep_min", "60"),
                      ("sweep_max", "180"), ("sweep_n", str(n)), ("t_max", "3"),
                      ("workers", str(workers))):
        ui.type_into(tab.form[key], text)


def test_defaults_are_the_cli_sweep(bif):
    f = bif.form
    assert bif.sweep.name == "V"
    assert (f.value("sweep_min"), f.value("sweep_max"), f.value("sweep_n")) == (1.0, 200.0, 50)
    rule = SettleRule()
    assert (f.value("psi0"), f.value("t_max"), f.value("tolerance")) == (
        rule.psi0, rule.t_max, rule.tolerance)
    assert f.value("workers") == 2
    assert not bif.point.fields["V"].isEnabled()  # swept: its own value is not used


def test_small_sweep_draws_the_diagram_and_matches_the_core(qtbot, bif, ui, tmp_path):
    small_sweep(ui, bif)
    result = ui.press(bif, bif.run_button)
    rule = SettleRule(psi0=0.1, t_max=3.0)
    expected = bifurcation(get_model("1dof"), POINT, GridAxis("V", 60, 180, 4), rule, workers=1)
    assert list(result.status) == list(expected.status)
    np.testing.assert_allclose(result.amplitude, expected.amplitude, rtol=1e-12)
    assert result.counts()["limit cycle"] >= 1
    (ax,) = [a for a in bif.plot.figure.axes if a.get_xlabel()]
    assert ax.get_xlabel() == "aircraft (rolling) speed V (m/s)"
    assert ax.get_ylabel() == "limit-cycle amplitude of ψ (rad)"
    cycles = [ln for ln in ax.lines if ln.get_label().startswith("limit cycle")]
    (line,) = cycles
    cyc = expected.status == "limit cycle"
    np.testing.assert_allclose(line.get_ydata(), expected.amplitude[cyc], rtol=1e-12)
    crossings = [ln for ln in ax.lines if ln.get_label() == "linear stability change (exact)"]
    assert crossings  # the linear model's exact stability changes are marked
    text = bif.summary.text()
    assert f"limit cycles at {result.counts()['limit cycle']} of 4 points" in text
    assert "Linear model:" in text and "Shimmies between V = 63.12 and 170.1 m/s" in text
    # Export: one line per sweep point with the result's values (the CLI's --csv format).
    ours = tmp_path / "gui.csv"
    ui.export(bif.plot, ours)
    lines = ours.read_text().splitlines()
    assert lines[0].startswith("V,status,amplitude_rad,frequency_hz")
    rows = [line.split(",") for line in lines[1:]]
    assert len(rows) == len(result.points)
    for row, v, p in zip(rows, result.values, result.points):
        assert float(row[0]) == pytest.approx(v, rel=1e-11)
        assert row[1] == p.status
        np.testing.assert_allclose(float(row[2]), p.amplitude, rtol=1e-11, equal_nan=True)


def test_sweep_of_another_parameter(qtbot, bif, ui):
    choose(bif.sweep.choice, "e")
    assert bif.point.fields["V"].isEnabled() and not bif.point.fields["e"].isEnabled()
    assert (bif.form.value("sweep_min"), bif.form.value("sweep_max")) == (-0.1, 0.4)
    for key, text in (("V", "120"), ("Fz", "10000"), ("sweep_min", "0.1"), ("sweep_max", "0.15"),
                      ("sweep_n", "3"), ("t_max", "3"), ("workers", "1")):
        ui.type_into(bif.form[key], text)
    result = ui.press(bif, bif.run_button)
    assert result.sweep == GridAxis("e", 0.1, 0.15, 3)
    assert result.fixed["V"] == 120.0 and result.fixed["Fz"] == 10000.0
    assert "caster length (trail) e (m)" in bif.plot.figure.axes[0].get_xlabel()


class Recorder:
    """Wraps the core's sweep generator: counts simulated points and notes when it is closed."""

    def __init__(self, monkeypatch, count_points: bool) -> None:  # type: ignore[no-untyped-def]
        self.points = 0
        self.closed = False
        real_point, real_sweep = core._run_point, core.iter_bifurcation

        def run_point(*args):  # type: ignore[no-untyped-def]
            self.points += 1
            return real_point(*args)

        def sweep(*args, **kwargs):  # type: ignore[no-untyped-def]
            try:
                return (yield from real_sweep(*args, **kwargs))
            finally:
                self.closed = True

        if count_points:  # in-process runs only: worker processes cannot unpickle a closure
            monkeypatch.setattr(core, "_run_point", run_point)
        monkeypatch.setattr(tab_module, "iter_bifurcation", sweep)


@pytest.mark.parametrize("workers", [1, 2])
def test_cancel_stops_the_sweep(qtbot, bif, ui, monkeypatch, workers):
    rec = Recorder(monkeypatch, count_points=workers == 1)
    # Enough points that the sweep cannot end before the click (a compiled run is ~0.05 s).
    n = 400 if workers == 1 else 12
    small_sweep(ui, bif, n=n, workers=workers)
    shown = []
    bif.resultShown.connect(shown.append)
    with qtbot.waitSignal(bif.runner.progressed, timeout=60_000):
        ui.click(bif.run_button)
    with qtbot.waitSignal(bif.runner.cancelled, timeout=5000):
        ui.click(bif.progress.cancel_button)
    assert not bif.runner.busy and bif.progress.label.text() == "Ready"
    # The sweep generator is closed (which cancels queued points), not left to the collector.
    qtbot.waitUntil(lambda: rec.closed, timeout=60_000)
    qtbot.waitUntil(lambda: active_workers() == 0, timeout=30_000)
    if workers == 1:  # in-process: the points not yet started never ran
        assert rec.points < n
    assert shown == [] and bif.result is None and not bif.plot.has_plot


@pytest.mark.parametrize(
    ("key", "text", "allowed"),
    [
        ("psi0", "1", "0 < |psi0| ≤ π/4"),
        ("psi0", "0", "0 < |psi0| ≤ π/4"),
        ("t_max", "0.5", "t_max = 0.5 s"),
        ("tolerance", "0.7", "0 < tolerance < 0.5"),
        ("sweep_n", "1", "from 2 to 2000"),
        ("sweep_n", "5000", "from 2 to 2000"),
        ("workers", "0", "from 1 to 64"),
    ],
)
def test_bad_settings_are_marked_and_nothing_runs(qtbot, bif, ui, key, text, allowed):
    ui.type_into(bif.form[key], text)
    assert bif.form[key].property("invalid") is True
    assert allowed in bif.message.text()
    ui.click(bif.run_button)
    assert not bif.runner.busy and bif.result is None


def test_positive_only_sweep_range_is_refused_at_run(qtbot, bif, ui):
    ui.type_into(bif.form["sweep_min"], "0")
    ui.click(bif.run_button)
    assert not bif.runner.busy
    assert "V range starts at 0; allowed: a finite number > 0 (m/s)" in bif.message.text()
    assert bif.form["sweep_min"].property("invalid") is True


# --- continued branches ----------------------------------------------------------------


def test_continuation_draws_the_branches_and_a_click_shows_a_cycle(qtbot, bif, ui, tmp_path):
    from lagesh.analysis.dynamics.continuation import continuation

    small_sweep(ui, bif)
    result = ui.press(bif, bif.continue_button)
    expected = continuation(get_model("1dof"), POINT, "V", 60.0, 180.0)
    assert [h.value for h in result.hopf] == pytest.approx([h.value for h in expected.hopf])
    assert [h.criticality for h in result.hopf] == ["supercritical", "supercritical"]
    (ax,) = [a for a in bif.plot.figure.axes if a.get_xlabel()]
    labels = [ln.get_label() for ln in ax.lines]
    assert "stable cycles (continuation)" in labels and "Hopf, supercritical" in labels
    assert "supercritical" in bif.summary.text() and "not bistable" in bif.summary.text()
    # A click on a continued cycle opens it over one period, with its multipliers.
    branch = next(b for b in result.branches if b.repeats is None)
    c = branch.points[len(branch.points) // 2]
    ui.click_data_point(bif, c.value, c.amplitude)
    dialog = bif.cycle_dialog
    assert dialog is not None and dialog.isVisible() and dialog.orbit.cycle is c
    assert f"{c.value:.6g}" in dialog.windowTitle() and "Stable" in dialog.windowTitle()
    a1, a2 = [a for a in dialog.plot.figure.axes if a.get_xlabel()]
    assert a1.get_xlabel() == "time over one period (ms)" and a2.get_xlabel().startswith("Re μ")
    ui.export(dialog.plot, tmp_path / "cycle.csv")
    header = (tmp_path / "cycle.csv").read_text().splitlines()[0]
    assert header == "t,psi,dpsi,y1"
    # A click far from every cycle opens nothing new.
    assert bif.pick_cycle(0.0, 0.0) is None


def test_sweep_and_continuation_of_the_same_gear_are_drawn_together(qtbot, bif, ui, tmp_path):
    small_sweep(ui, bif)
    ui.press(bif, bif.run_button)
    ui.press(bif, bif.continue_button)
    (ax,) = [a for a in bif.plot.figure.axes if a.get_xlabel()]
    labels = [ln.get_label() for ln in ax.lines]
    assert any(lab.startswith("limit cycle") for lab in labels)  # the simulation sweep …
    assert "stable cycles (continuation)" in labels  # … and the continuation over it
    assert "Continuation:" in bif.summary.text() and "limit cycles at" in bif.summary.text()
    ui.export(bif.plot, tmp_path / "c.csv")
    assert (tmp_path / "c.csv").read_text().startswith(
        "from_hopf,from_period_doubling,period_multiple,kind,V,")
    # Another gear: the continuation no longer matches, and is dropped from the picture.
    ui.type_into(bif.form["e"], "0.14")
    ui.press(bif, bif.run_button)
    (ax,) = [a for a in bif.plot.figure.axes if a.get_xlabel()]
    assert "stable cycles (continuation)" not in [ln.get_label() for ln in ax.lines]
    assert bif.continued is None and "Continuation:" not in bif.summary.text()


def test_continuation_finds_the_bistable_stretch_of_a_gear_with_friction(qtbot, bif, ui):
    choose(bif.model_field, "1dof-friction")
    bif.session.set_model("1dof-friction")
    bif.session.set_value("M_f", 2.0)
    small_sweep(ui, bif)
    result = ui.press(bif, bif.continue_button)
    assert [h.criticality for h in result.hopf if 60 <= h.value <= 180] == ["subcritical"] * 2
    assert result.bistable
    text = bif.summary.text()
    assert "bistable — stable, but a large disturbance shimmies" in text and "fold at" in text
    (ax,) = [a for a in bif.plot.figure.axes if a.get_xlabel()]
    assert "unstable cycles (continuation)" in [ln.get_label() for ln in ax.lines]
