"""The controller tabs' Envelope: is the gain designed at this point safe over a plane?

The tab designs its controller at its operating point, holds the gain fixed
and maps closed-loop stability over the V–e or V–Fz plane (the planes of the
Stable Region tab), with the open-loop map beside it
(:func:`lagesh.analysis.control.envelope.iter_controller_envelope`); or, for
comparison, a gain-scheduled LQR re-designed at every grid point. The map
runs in the tab's worker (progress per chunk or row, cancellable) and is
drawn with :func:`lagesh.plotting.control.draw_envelope`.
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass

from PySide6.QtWidgets import QFormLayout, QGridLayout, QLabel, QPushButton, QWidget

from lagesh.analysis.axes import GridAxis
from lagesh.analysis.control.envelope import (
    DESTABILISED,
    MAX_ENVELOPE_POINTS,
    REGION_LABELS,
    STABILISED,
    STABLE_BOTH,
    UNSTABLE_BOTH,
    EnvelopeMap,
    iter_controller_envelope,
)
from lagesh.analysis.control.settings import MAX_SCHEDULED_POINTS, ControllerSettings
from lagesh.analysis.stability.maps import check_map_request
from lagesh.errors import LageshInputError, ProjectFileError
from lagesh.gui.fields import FieldError, Form, NumberField
from lagesh.gui.tabs.axes import grid_axis, points_spec, range_spec
from lagesh.gui.tabs.base import field_label, set_field_label
from lagesh.gui.tabs.controller_types import design
from lagesh.gui.tabs.stable_region import (
    DEFAULT_RANGES,
    METHOD_LABELS,
    PLANE_BY_KEY,
    PLANES,
    Plane,
    planes_of,
)
from lagesh.models import MODEL_TITLES, GearParameters, get_model, spec

#: Grid resolution of the envelope (the ranges are the Stable Region tab's). Coarser than
#: its maps: 32 361 points draw in well under a second with a fixed gain and stay within
#: the gain-scheduled LQR's cap.
ENVELOPE_POINTS = {"e": 201, "Fz": 201, "V": 161}
FIXED, SCHEDULED = "fixed", "scheduled-lqr"
GAIN_OPTIONS = [
    (FIXED, "Fixed gain of the type above"),
    (SCHEDULED, "Gain-scheduled LQR (re-designed everywhere)"),
]
SCHEDULED_NOTE = (
    f"A gain-scheduled LQR solves one Riccati equation per grid point (a few seconds per "
    f"thousand points), so its grid is capped at {MAX_SCHEDULED_POINTS:,} points; it uses the "
    "Q and R of the LQR inputs."
)
REGION_ORDER = (STABLE_BOTH, STABILISED, DESTABILISED, UNSTABLE_BOTH)


@dataclass(frozen=True)
class EnvelopeRequest:
    """One envelope map: the design point, the plane and which controller."""

    model: str
    params: GearParameters  #: the design (base) point; fixes every parameter not swept
    x: GridAxis
    y: GridAxis
    kind: str  #: "lqr", "place", "pid" (fixed gain) or "scheduled-lqr"
    settings: ControllerSettings
    method: str  #: "routh" or "eigen"


def envelope_task(req: EnvelopeRequest) -> Generator[float, None, EnvelopeMap]:
    """Worker task: the envelope map (a refused design is reported as such)."""
    yield 0.0
    if req.kind != SCHEDULED:
        design(req.model, req.params, req.settings)  # raises DesignRefused for its editor
    return (yield from iter_controller_envelope(req.model, req.params, req.x, req.y, req.kind,
                                                req.settings, req.method))


def envelope_summary(result: EnvelopeMap) -> str:
    """The summary under the map: where it was designed, and the share of each region."""
    if result.design is None:
        where = "re-designed at every grid point"
    else:
        where = "designed at " + ", ".join(f"{k} = {v:g} {spec(k, result.model).unit}".rstrip()
                                           for k, v in result.base.items())
        if not result.base_in_grid:
            where += " (outside this map)"
    shares = result.region_percent()
    regions = "; ".join(f"{REGION_LABELS[c]} {shares[c]:.1f} %" for c in REGION_ORDER)
    return (
        f"<b>{MODEL_TITLES[result.model]}, {result.label}</b> {where}: closed loop stable "
        f"<b>{result.stable_percent:.2f} %</b> of {result.n_points:,} points, open loop "
        f"{result.open_loop_stable_percent:.2f} %. Regions: {regions}."
    )


class EnvelopeInputs:
    """Plane, ranges, gain (fixed or scheduled), method and the Envelope button.

    The fields live on ``form`` (the tab's "envelope" sub-form), so they are
    validated and saved like every other input. The tab tells it its model
    (:meth:`set_model`): the planes on offer are those the model has.
    """

    BUTTON_TIP = ("Map closed-loop stability over the plane set under “Envelope of the gain”, "
                  "with the gain held fixed, overlaid on the open-loop stable region")

    def __init__(self, form: Form, layout: QFormLayout) -> None:
        self.form = form
        self.model = ""
        self.plane_field = form.choice(
            "plane", [(p.key, p.label) for p in PLANES], default=self.default_plane,
            tooltip="Map plane: speed V on the vertical axis against caster length e or tyre "
                    "load Fz (the planes the model has); the parameters not swept are this "
                    "tab's. No unit.")
        layout.addRow(self._label("Plane", self.plane_field.toolTip()), self.plane_field)
        self.unavailable = QLabel()
        self.unavailable.setWordWrap(True)
        self.unavailable.setStyleSheet("color: #b71c1c;")
        layout.addRow(self.unavailable)
        self.unavailable.hide()

        grid_box = QWidget()
        grid = QGridLayout(grid_box)
        grid.setContentsMargins(0, 0, 0, 0)
        for col, text in enumerate(("", "min", "max", "points")):
            if text:
                grid.addWidget(QLabel(text), 0, col)
        self.range_rows: dict[str, list[QWidget]] = {}
        for row, name in enumerate(("e", "Fz", "V"), start=1):
            lo, hi, _ = DEFAULT_RANGES[name]
            widgets: list[QWidget] = [
                field_label(name),
                form.number(f"{name}_min", range_spec(name, "min", "of the envelope map"), lo),
                form.number(f"{name}_max", range_spec(name, "max", "of the envelope map"), hi),
                form.number(f"{name}_n", points_spec(name, "envelope grid values"), ENVELOPE_POINTS[name]),
            ]
            for col, w in enumerate(widgets):
                grid.addWidget(w, row, col)
            self.range_rows[name] = widgets
        for col in (1, 2, 3):
            grid.setColumnStretch(col, 1)
        layout.addRow(grid_box)

        self.gain_field = form.choice(
            "gain", GAIN_OPTIONS, default=FIXED,
            tooltip="Fixed gain: the controller selected above, designed once at this tab's "
                    "operating point and held fixed over the map. " + SCHEDULED_NOTE + " No unit.")
        layout.addRow(self._label("Gain", self.gain_field.toolTip()), self.gain_field)
        self.method_field = form.choice(
            "method", [(k, METHOD_LABELS[k]) for k in ("routh", "eigen")], default="routh",
            tooltip="Routh-Hurwitz on the closed-loop characteristic polynomial, or its "
                    "eigenvalues (the gain-scheduled closed loop always uses eigenvalues). No unit.")
        layout.addRow(self._label("Method", self.method_field.toolTip()), self.method_field)
        self.points_label = QLabel()
        self.points_label.setWordWrap(True)
        layout.addRow(self.points_label)
        #: Placed by the tab with its other action buttons (always in view).
        self.button = QPushButton("Envelope")
        self.button.setToolTip(self.BUTTON_TIP)

        self.plane_field.currentIndexChanged.connect(lambda _i: self.refresh())
        self.gain_field.currentIndexChanged.connect(lambda _i: self.refresh())
        form.changed.connect(self.refresh)
        self.refresh()

    def default_plane(self) -> str:
        presets = planes_of(self.model) if self.model else PLANES
        return (presets or PLANES)[0].key

    def set_model(self, model: str) -> None:
        """Offer the planes ``model`` has (V–e, V–Fz); its bounds hold the ranges."""
        self.model = model
        presets = planes_of(model)
        if presets:
            self.plane_field.set_options([(p.key, p.label) for p in presets])
        m = get_model(model)
        for name, widgets in self.range_rows.items():
            owner = m if m.uses(name) else None
            set_field_label(widgets[0], name, model=owner)  # type: ignore[arg-type]
            for w, end in zip(widgets[1:3], ("min", "max")):
                assert isinstance(w, NumberField)
                w.set_spec(range_spec(name, end, "of the envelope map", owner))
        self.button.setEnabled(bool(presets))
        self.unavailable.setText("" if presets else
                                 f"The {model} model has neither e nor Fz with V: no plane "
                                 "to map the envelope on.")
        self.unavailable.setVisible(not presets)
        self.button.setToolTip(self.BUTTON_TIP if presets else self.unavailable.text())
        self.refresh()

    def check_settings(self, doc: object, where: str, model: str) -> dict[str, object]:
        checked = self.form.check_settings(doc, where)
        plane = checked.get("plane")
        keys = [p.key for p in planes_of(model)]
        if plane is not None and plane not in keys:
            raise ProjectFileError(f"{where}.plane: {plane!r}; allowed for the {model} model: "
                                   + ", ".join(map(repr, keys)))
        return checked

    @staticmethod
    def _label(text: str, tooltip: str) -> QLabel:
        label = QLabel(text)
        label.setToolTip(tooltip)
        return label

    @property
    def plane(self) -> Plane:
        return PLANE_BY_KEY[self.plane_field.value()]

    @property
    def scheduled(self) -> bool:
        return self.gain_field.value() == SCHEDULED

    def refresh(self) -> None:
        """Show the plane's range rows and the grid size (with the scheduled cap)."""
        p = self.plane
        for name, widgets in self.range_rows.items():
            for w in widgets:
                w.setVisible(name in (p.x, p.y))
        nx, ny = self.form[f"{p.x}_n"], self.form[f"{p.y}_n"]
        text = ""
        if isinstance(nx, NumberField) and isinstance(ny, NumberField) and nx.is_valid() and ny.is_valid():
            n = int(nx.value()) * int(ny.value())
            text = f"{nx.value()} × {ny.value()} = {n:,} points"
            if self.scheduled:
                text += (f" (gain-scheduled LQR: at most {MAX_SCHEDULED_POINTS:,}, one Riccati "
                         "solution each)")
        self.points_label.setText(text)

    def axis(self, name: str) -> GridAxis:
        fields = [self.form[f"{name}_{k}"] for k in ("min", "max", "n")]
        assert all(isinstance(f, NumberField) for f in fields)
        return grid_axis(name, tuple(fields), self.model)  # type: ignore[arg-type]

    def _mark(self, message: str, keys: list[str]) -> FieldError:
        fields = [f for k in keys if isinstance(f := self.form[k], NumberField)]
        for f in fields:
            f.set_error(message)
        return FieldError(message, fields)

    def request(self, model: str, params: GearParameters, settings: ControllerSettings) -> EnvelopeRequest:
        """The map the inputs ask for, checked (marks the fields and raises on a problem)."""
        if not planes_of(model):
            raise LageshInputError(self.unavailable.text() or f"the {model} model has no plane "
                                   "of V and e or Fz to map the envelope on")
        p = self.plane
        x, y = self.axis(p.x), self.axis(p.y)
        n_keys = [f"{p.x}_n", f"{p.y}_n"]
        try:
            check_map_request(x, y)
        except LageshInputError as exc:
            raise self._mark(str(exc), n_keys) from None
        limit, what = ((MAX_SCHEDULED_POINTS, "a gain-scheduled LQR map") if self.scheduled
                       else (MAX_ENVELOPE_POINTS, "an envelope map"))
        if x.n * y.n > limit:
            why = " — it solves one Riccati equation per point" if self.scheduled else ""
            raise self._mark(f"grid of {x.n} × {y.n} = {x.n * y.n:,} points is too large for "
                             f"{what}{why}; allowed: at most {limit:,} points", n_keys)
        kind = SCHEDULED if self.scheduled else settings.kind
        return EnvelopeRequest(model, params, x, y, kind, settings, self.method_field.value())
