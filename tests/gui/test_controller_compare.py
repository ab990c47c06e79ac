"""Controller tabs: Compare — the three types at the same point, same start and actuator."""

from __future__ import annotations

import numpy as np
import pytest

from lagesh.analysis.control.merit import compare_controllers
from lagesh.models import get_model
from lagesh.plotting.control import merit_rows


@pytest.fixture(params=["1dof", "2dof"])
def ctrl(request, window):
    tab = window.tab(f"controller_{request.param}")
    window.tab_widget.setCurrentWidget(tab)
    return tab


def table_text(table) -> tuple[list[str], list[list[str]]]:  # type: ignore[no-untyped-def]
    heads = [table.horizontalHeaderItem(j).text() for j in range(table.columnCount())]
    rows = [[table.item(i, j).text() for j in range(table.columnCount())]
            for i in range(table.rowCount())]
    return heads, rows


def test_compare_tabulates_the_core_s_comparison(qtbot, ctrl, ui):
    ui.type_into(ctrl.form.sub("pid")["kd"], "40")  # each type with its own inputs
    ui.type_into(ctrl.moment_limit_field, "2000")
    cmp = ui.press(ctrl, ctrl.compare_button)
    settings = [ctrl.editors[k].controller_settings() for k in ("lqr", "place", "pid")]
    expected = compare_controllers(get_model(ctrl.model), ctrl.point.parameters(ctrl.plant), settings,
                                   psi0=0.1, t_end=1.0, moment_limit=2000.0)
    assert [m.kind for m in cmp.merits] == ["lqr", "place", "pid"]
    assert cmp.merits == expected.merits
    assert cmp.responses[2].design.settings["kd"] == 40.0
    for got, want in zip(cmp.responses, expected.responses):
        np.testing.assert_allclose(got.design.gain, want.design.gain, rtol=1e-12)

    assert ctrl.merit_table.isVisible()
    assert table_text(ctrl.merit_table) == merit_rows(expected)
    heads, rows = table_text(ctrl.merit_table)
    assert [r[0] for r in rows] == ["LQR", "pole placement", "PID"]
    assert any("(limit)" in r[heads.index("peak |M|")] for r in rows)  # LQR needs > 2000 Nm

    top, bottom = ctrl.plot.figure.axes
    assert [ln.get_label() for ln in top.lines] == ["without controller", "LQR", "pole placement", "PID"]
    for ln, resp in zip(top.lines[1:], cmp.responses):
        np.testing.assert_allclose(ln.get_ydata(), resp.closed_loop.state("psi"))
    assert top.get_ylabel() == "yaw angle ψ (rad)" and bottom.get_ylabel() == "moment M (Nm)"
    assert bottom.get_xlabel() == "time t (s)"
    delivered = [ln for ln in bottom.lines if "peak" in ln.get_label()]
    assert len(delivered) == 3
    assert max(np.abs(ln.get_ydata()).max() for ln in delivered) <= 2000.0 * (1 + 1e-9)
    assert "limit ±2000 Nm" in [ln.get_label() for ln in bottom.lines]
    for m in expected.merits:
        assert f"{m.label} settles in" in ctrl.summary.text()
    for kind in ("LQR", "pole placement", "PID"):
        assert f"{kind}:" in ctrl.gain_label.text()


def test_compare_data_export_and_the_table_goes_with_the_view(qtbot, ctrl, tmp_path, ui):
    ui.press(ctrl, ctrl.compare_button)
    ui.export(ctrl.plot, tmp_path / "compare.csv")
    head = (tmp_path / "compare.csv").read_text().splitlines()[0]
    assert head == "t,psi_without_controller,psi_lqr,M_lqr,psi_place,M_place,psi_pid,M_pid"
    ui.press(ctrl, ctrl.view_buttons["start"])
    assert not ctrl.merit_table.isVisible()
