"""The CLI and the GUI give the same Compare for the same inputs (one application function,
lagesh.app.compare.compare, behind both): the same kinds compared or refused, with the same
reasons, and the same figures of merit."""

from __future__ import annotations

import json
import math

import pytest

from lagesh.app.compare import comparison_document
from lagesh.cli.main import main
from tests.gui.test_models import open_model
from tests.unit.test_app import STUCK_MODEL


def cli(argv: list[str], capsys) -> tuple[int, str, str]:  # type: ignore[no-untyped-def]
    capsys.readouterr()
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def same(a: object, b: object) -> bool:
    """Equal JSON values, NaN equal to NaN."""
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return a == b


def point_options(ctrl) -> list[str]:  # type: ignore[no-untyped-def]
    """--set for every parameter of the tab's operating point (exactly, by repr)."""
    values = ctrl.parameters().scalar_dict()
    return [f"--set={k}={float(v)!r}" for k, v in values.items()]


@pytest.mark.parametrize("model", ["1dof", "2dof"])
def test_the_cli_and_the_gui_compare_alike(qtbot, window, ui, capsys, model):
    ctrl = window.tab(f"controller_{model}")
    window.tab_widget.setCurrentWidget(ctrl)
    ui.type_into(ctrl.form.sub("pid")["kd"], "40")  # an input of its own for one type
    gui = ui.press(ctrl, ctrl.compare_button)
    run = ctrl.run_settings()
    assert run.moment_limit is not None  # (the tab's default: the market's actuator)
    argv = ["compare", "--model", model, *point_options(ctrl), "--kd", "40",
            "--psi0", repr(run.psi0), "--t-end", repr(run.t_end),
            "--moment-limit", repr(run.moment_limit), "--json"]
    code, out, err = cli(argv, capsys)
    assert code == 0, err
    from_cli = json.loads(out)
    from_gui = json.loads(json.dumps(comparison_document(gui, run), allow_nan=True))
    assert [r["kind"] for r in from_cli["controllers"]] == ["lqr", "place", "pid"]
    assert from_cli["refused"] == from_gui["refused"] == {}
    assert same(from_cli, from_gui)
    for kind in ("LQR", "pole placement", "PID"):
        assert f"{kind} settles in" in ctrl.summary.text()


def test_a_plant_no_controller_can_stabilise_is_refused_alike(qtbot, window, dialogs, ui,
                                                               capsys, tmp_path):
    path = tmp_path / "shells-stuck.toml"
    path.write_text(STUCK_MODEL.format(name="shells-stuck"), encoding="utf-8")
    open_model(window, dialogs, path)
    ctrl = window.tab("controller_1dof")
    window.tab_widget.setCurrentWidget(ctrl)
    ctrl.model_field.set_value("shells-stuck")
    with qtbot.waitSignal(ctrl.runner.failed, timeout=60_000):
        ui.click(ctrl.compare_button)
    shown = ctrl.message.text()
    code, out, err = cli(["compare", "--model", str(path), "--t-end", "0.2"], capsys)
    assert code == 2 and out == ""
    line = err.strip()
    assert line.startswith("lagesh compare: error: ") and "\n" not in line
    reason = line.removeprefix("lagesh compare: error: ")
    # LQR is the first type compared and cannot act on the mode either: the same reason
    assert "not stabilisable" in reason and "2 1/s" in reason
    assert reason in shown
