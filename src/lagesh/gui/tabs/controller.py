"""1-DOF and 2-DOF Controller tabs: design a shimmy controller and look at it.

A tab designs the selected controller type (see :mod:`controller_types`) at
its operating point and simulates the same start without and with it. The
views — Start, Roots, Moment — are entries of :data:`CONTROLLER_VIEWS`, each
a button drawing the shared result with a :mod:`lagesh.plotting` function;
a new view is a new entry.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray
from PySide6.QtWidgets import QHBoxLayout, QLabel, QPushButton, QStackedWidget, QWidget

from lagesh.analysis.control import (
    MARKET_MOMENT,
    ControlledResponse,
    ControllerSettings,
    controlled_response,
    design_controller,
)
from lagesh.export import write_table
from lagesh.gui.tabs.base import AnalysisTab, OperatingPoint, TabContext
from lagesh.gui.tabs.controller_types import (
    CONTROLLER_BY_KEY,
    CONTROLLER_TYPES,
    ControllerEditor,
    gain_text,
)
from lagesh.gui.tabs.stability import PSI0_SPEC, T_END_SPEC
from lagesh.gui.worker import one_step
from lagesh.models import MODEL_TITLES, GearParameters
from lagesh.plotting import draw_controlled_response, draw_moment, draw_poles

Columns = tuple[list[str], list[NDArray[Any]]]


def _pad(values: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """``values`` extended with NaN to length ``n`` (an open loop that diverged stops early)."""
    out = np.full(n, np.nan)
    out[: min(n, values.size)] = values[:n]
    return out


def _start_columns(resp: ControlledResponse) -> Columns:
    cl, ol = resp.closed_loop, resp.open_loop
    n = cl.t.size
    return (["t", "psi_without_controller", "psi_with_controller", "M"],
            [cl.t, _pad(ol.state("psi"), n), cl.state("psi"), resp.moment])


def _roots_columns(resp: ControlledResponse) -> Columns:
    d = resp.design
    poles = np.concatenate([d.open_loop_poles, d.closed_loop_poles])
    closed = np.r_[np.zeros(d.open_loop_poles.size, int), np.ones(d.closed_loop_poles.size, int)]
    return ["closed_loop", "re", "im"], [closed, poles.real, poles.imag]


def _moment_columns(resp: ControlledResponse) -> Columns:
    return ["t", "M"], [resp.closed_loop.t, resp.moment]


@dataclass(frozen=True)
class ControllerView:
    """One button of a controller tab: how it draws the result and exports its data."""

    key: str
    button: str
    tooltip: str
    draw: Callable[[Figure, ControlledResponse], None]
    columns: Callable[[ControlledResponse], Columns]


CONTROLLER_VIEWS: tuple[ControllerView, ...] = (
    ControllerView("start", "Start", "ψ(t) from ψ0 without and with the controller, on one plot",
                   lambda fig, r: draw_controlled_response(fig.add_subplot(), r), _start_columns),
    ControllerView("roots", "Roots", "Open-loop (×) and closed-loop (○) poles on the complex plane",
                   lambda fig, r: draw_poles(fig.add_subplot(), r.design), _roots_columns),
    ControllerView("moment", "Moment",
                   f"Actuator moment M(t) with its peak marked and the ±{MARKET_MOMENT:.0f} Nm "
                   "that actuators on the market deliver",
                   lambda fig, r: draw_moment(fig.add_subplot(), r, MARKET_MOMENT),
                   _moment_columns),
)
VIEW_BY_KEY = {v.key: v for v in CONTROLLER_VIEWS}


@dataclass(frozen=True)
class ControllerRequest:
    """Everything one design-and-simulate needs (equal requests share one result)."""

    controller: ControllerSettings
    model: str
    params: GearParameters
    psi0: float
    t_end: float


def design_and_respond(req: ControllerRequest) -> ControlledResponse:
    """Worker task body: design the controller, then run the open and closed loop."""
    design = design_controller(req.model, req.params, req.controller)
    return controlled_response(design, psi0=req.psi0, t_end=req.t_end)


class ControllerTab(AnalysisTab):
    """Controller type, its parameters, operating point, ψ0 and run time; Start, Roots, Moment."""

    model: ClassVar[str]
    placeholder = "Press “Start”, “Roots” or “Moment”."

    def __init__(self, ctx: TabContext, parent: QWidget | None = None) -> None:
        super().__init__(ctx, parent)
        self.response: ControlledResponse | None = None
        self.view: ControllerView | None = None
        self._cached: tuple[ControllerRequest, ControlledResponse] | None = None

        box = self.group("Controller")
        self.type_field = self.form.choice(
            "controller", [(c.key, c.label) for c in CONTROLLER_TYPES], default=CONTROLLER_TYPES[0].key,
            tooltip="Controller type. " + " ".join(f"{c.label}: {c.description}"
                                                   for c in CONTROLLER_TYPES) + " No unit.")
        type_label = QLabel("Type")
        type_label.setToolTip(self.type_field.toolTip())
        box.addRow(type_label, self.type_field)
        self.editors: dict[str, ControllerEditor] = {}
        self.editor_stack = QStackedWidget()
        for c in CONTROLLER_TYPES:
            editor = c.editor(self.form.subform(c.key), self.model)
            self.editors[c.key] = editor
            self.editor_stack.addWidget(editor)
        box.addRow(self.editor_stack)
        self.type_field.currentIndexChanged.connect(self._show_editor)

        point = self.group("Operating point", OperatingPoint.TOOLTIP)
        self.point = OperatingPoint(self.form, self.session, point)

        run = self.group("Initial state and run time")
        self.psi0_field = self.form.number("psi0", PSI0_SPEC, 0.1)
        label = QLabel("ψ0 (rad)")
        label.setToolTip(PSI0_SPEC.tooltip)
        run.addRow(label, self.psi0_field)
        self.t_end_field = self.form.number("t_end", T_END_SPEC, 1.0)
        label = QLabel("run time (s)")
        label.setToolTip(T_END_SPEC.tooltip)
        run.addRow(label, self.t_end_field)

        views = self.group("Show")
        self.view_buttons: dict[str, QPushButton] = {}
        row = QHBoxLayout()
        for v in CONTROLLER_VIEWS:
            b = QPushButton(v.button)
            b.setToolTip(v.tooltip)
            b.clicked.connect(lambda _checked=False, key=v.key: self.show_view(key))
            row.addWidget(b)
            self.view_buttons[v.key] = b
        views.addRow(row)
        self.finish_inputs()

        self.gain_label = QLabel("Gain K: press a button to design the controller.")
        self.gain_label.setWordWrap(True)
        self.below_plot.insertWidget(1, self.gain_label)

    @property
    def editor(self) -> ControllerEditor:
        return self.editors[self.type_field.value()]

    def _show_editor(self) -> None:
        self.editor_stack.setCurrentWidget(self.editor)

    def set_point(self, model: str, values: Mapping[str, float]) -> None:
        """Take an operating point from elsewhere (a click on a stability map)."""
        self.point.set_values(values)
        self.form.changed.emit()
        where = ", ".join(f"{k} = {v:.6g}" for k, v in values.items())
        self.summary.setText(f"Point taken from the map: {where}. Press Start, Roots or Moment.")

    def request(self) -> ControllerRequest:
        v = self.form.values(["psi0", "t_end"])
        controller = self.editor.controller_settings()
        params = self.point.parameters(self.model)
        return ControllerRequest(controller, self.model, params, v["psi0"], v["t_end"])

    def show_view(self, key: str) -> None:
        """Design (if the inputs changed) and draw the view ``key`` ("start", "roots", "moment")."""
        view = VIEW_BY_KEY[key]
        req = self.collect(self.request)
        if req is None:
            return
        if self._cached is not None and self._cached[0] == req:
            self._draw(view, self._cached[1])
            return
        ctype = CONTROLLER_BY_KEY[req.controller.kind]
        self.start(one_step, design_and_respond, req, label=f"{ctype.label} design and simulation",
                   on_done=lambda resp: self._on_response(req, view, resp))

    def _on_response(self, req: ControllerRequest, view: ControllerView,
                     resp: ControlledResponse) -> None:
        self._cached = (req, resp)
        self._draw(view, resp)

    def _draw(self, view: ControllerView, resp: ControlledResponse) -> None:
        self.response, self.view = resp, view
        header, columns = view.columns(resp)
        self.plot.draw(lambda fig: view.draw(fig, resp),
                       lambda path: write_table(path, header, columns))
        d = resp.design
        gains = ", ".join(gain_text(s, k) for s, k in zip(d.state_names, d.gain))
        self.gain_label.setText(f"<b>Gain K</b> (M = −K·x) — {gains}")
        ol = "stable" if d.open_loop_stable else "unstable"
        cl_colour = "#1b5e20" if d.closed_loop_stable else "#b71c1c"
        cl = "stable" if d.closed_loop_stable else "UNSTABLE"
        within = "within" if resp.peak_moment <= MARKET_MOMENT else "ABOVE"
        self.summary.setText(
            f"<b>{MODEL_TITLES[d.model]}, {d.label}:</b> open loop {ol} "
            f"(largest real part {d.open_loop_poles.real.max():+.4g} 1/s), closed loop "
            f"<span style='color:{cl_colour}'><b>{cl}</b></span> "
            f"(largest real part {d.closed_loop_poles.real.max():+.4g} 1/s). "
            f"Peak actuator moment <b>{resp.peak_moment:.0f} Nm</b> at "
            f"{1000 * resp.peak_time:.1f} ms — {within} the {MARKET_MOMENT:.0f} Nm actuators "
            f"on the market deliver."
        )
        self.feedback.note(f"{self.title}: {view.button} drawn")
        self.resultShown.emit(resp)

    def apply_settings(self, settings: Mapping[str, Any]) -> None:
        super().apply_settings(settings)
        self._show_editor()


class OneDofControllerTab(ControllerTab):
    key = "controller_1dof"
    title = "1-DOF Controller"
    model = "1dof"


class TwoDofControllerTab(ControllerTab):
    key = "controller_2dof"
    title = "2-DOF Controller"
    model = "2dof"
