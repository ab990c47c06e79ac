"""Moving a parameter continuously: a slider per tab, and a loop that never queues frames.

:class:`LiveParameter` is a small group — which parameter, a slider over a
sensible range around its value (logarithmic for a parameter that must be
positive: stiffnesses, dampings, inertias, loads), the value with its unit —
that holds a value of its own for this tab. It starts from the Parameters
tab's value and follows changes made there, like the tabs' operating points.
A moved value belongs to its model: on another model (whose k_psi may be
another stiffness altogether) the slider starts from that model's values and
range, and the first model's moved values are back when the tab is.

:class:`LiveLoop` turns a stream of moves into frames: every move replaces
the pending value, and a frame is computed (on the GUI thread, which a
frame's time budget keeps responsive) only for the latest one — stale work
is superseded, never queued. When the slider comes to rest (released, or no
key or wheel step for :data:`REST_MS`) the loop says so once, and the tab
computes the exact result.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from PySide6.QtCore import QObject, Qt, QTimer, Signal
from PySide6.QtGui import QWheelEvent
from PySide6.QtWidgets import QFormLayout, QGroupBox, QHBoxLayout, QLabel, QPushButton, QWidget
from superqt import QDoubleSlider

from lagesh.gui.choices import ChoiceField, wheel_needs_focus
from lagesh.gui.number_text import round_significant
from lagesh.gui.session import Session
from lagesh.models import GearModel, ParameterSpec

if TYPE_CHECKING:  # (the tabs import this module)
    from lagesh.gui.tabs.operating_point import OperatingPoint

#: Slider positions (the slider moves over u ∈ [0, 1] in this many steps).
STEPS = 1000
#: A linear range spans value ± this fraction of |value| (the whole ±1 for a zero value).
LINEAR_SPAN = 1.0
#: A logarithmic range spans value / FACTOR … value × FACTOR.
LOG_FACTOR = 4.0
#: After a key or wheel step, the slider is at rest when nothing moved for this long.
REST_MS = 300
#: Time one live frame may spend computing (the rest of 100 ms is drawing).
COMPUTE_BUDGET_S = 0.05
#: The most grid points the first frame of a live sequence computes, before the cost per
#: point is known: a 25-million-point map previews as quickly as a small one.
FIRST_FRAME_POINTS = 20_000


@dataclass(frozen=True)
class SliderRange:
    """Where a parameter's slider runs: ``lo`` … ``hi``, logarithmically or linearly."""

    lo: float
    hi: float
    log: bool

    def value(self, u: float) -> float:
        """The value at slider position ``u`` ∈ [0, 1]."""
        u = min(1.0, max(0.0, u))
        if self.log:
            return math.exp(math.log(self.lo) + u * (math.log(self.hi) - math.log(self.lo)))
        return self.lo + u * (self.hi - self.lo)

    def position(self, value: float) -> float:
        """The slider position of ``value`` (clipped to the range)."""
        if self.log:
            if value <= 0:
                return 0.0
            u = (math.log(value) - math.log(self.lo)) / (math.log(self.hi) - math.log(self.lo))
        else:
            u = (value - self.lo) / (self.hi - self.lo)
        return min(1.0, max(0.0, u))

    def text(self) -> str:
        return f"{self.lo:.4g} … {self.hi:.4g}{' (log scale)' if self.log else ''}"


#: Units of the quantities that scale (stiffness, damping, load, inertia): their sliders are
#: logarithmic when the value is positive.
SCALING_UNITS = ("N", "kg")


def logarithmic(s: ParameterSpec, value: float) -> bool:
    """Whether ``s`` moves on a log scale around ``value``: a positive value of a parameter
    that must be positive, or of a stiffness, damping, load or inertia."""
    return value > 0 and (s.positive or any(u in s.unit for u in SCALING_UNITS))


def slider_range(s: ParameterSpec, value: float) -> SliderRange:
    """A range around ``value`` inside the parameter's bounds: ×/÷ :data:`LOG_FACTOR` on a
    log scale (see :func:`logarithmic`), else ± :data:`LINEAR_SPAN` |value|."""
    if logarithmic(s, value):
        lo, hi = value / LOG_FACTOR, value * LOG_FACTOR
        if s.maximum is not None and hi >= s.maximum:
            hi = s.maximum * (1 - 1e-6)
        if s.minimum is not None and lo <= s.minimum:
            lo = s.minimum + (value - s.minimum) * 1e-3
        return SliderRange(lo, hi, True)
    half = LINEAR_SPAN * abs(value) if value != 0 else 1.0
    lo, hi = value - half, value + half
    if s.minimum is not None and lo <= s.minimum:
        lo = s.minimum + (value - s.minimum) * 1e-3 if value > s.minimum else s.minimum
    if s.maximum is not None and hi >= s.maximum:
        hi = s.maximum - (s.maximum - value) * 1e-3 if value < s.maximum else s.maximum
    if not lo < hi:  # a value pinned at a bound: at least a small range beside it
        lo, hi = (value, value + half) if s.minimum is None or value > s.minimum else \
            (value - half, value)
    return SliderRange(lo, hi, False)


class LiveLoop(QObject):
    """Latest-only frames: :meth:`move` replaces the pending value; :attr:`frame` is called
    for the newest one once the event loop is free; :attr:`rest` once it comes to rest."""

    def __init__(self, frame: Callable[[float], None], rest: Callable[[float], None],
                 parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._frame, self._rest = frame, rest
        self._pending: float | None = None
        self._last: float | None = None
        self._timer = QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.setInterval(0)
        self._timer.timeout.connect(self._run)
        self._rest_timer = QTimer(self)
        self._rest_timer.setSingleShot(True)
        self._rest_timer.setInterval(REST_MS)
        self._rest_timer.timeout.connect(self.settle)
        #: Frames computed, and moves superseded before their frame (for tests and benchmarks).
        self.frames = 0
        self.superseded = 0

    def move(self, value: float, phase: str) -> None:
        """A new value. ``phase``: "drag" (the slider is held: rest comes on release),
        "release" (it was let go: at rest now), or "step" (a key or the wheel: at rest
        when no other step follows within :data:`REST_MS`)."""
        if self._pending is not None:
            self.superseded += 1
        self._pending = value
        if phase == "release":
            self.settle()
            return
        self._timer.start()
        if phase == "drag":
            self._rest_timer.stop()
        else:
            self._rest_timer.start()

    def settle(self) -> None:
        """The value has come to rest: draw its frame if still pending, then ``rest``."""
        self._rest_timer.stop()
        if self._pending is not None and self._pending != self._last:
            self._run()
        self._pending = None
        if self._last is not None:
            self._rest(self._last)

    @property
    def pending(self) -> bool:
        return self._pending is not None

    def _run(self) -> None:
        value, self._pending = self._pending, None
        if value is None:
            return
        self._last = value
        self.frames += 1
        self._frame(value)


class FrameBudget:
    """How coarse a live frame must be to fit :data:`COMPUTE_BUDGET_S`: every ``stride``-th
    grid point in each direction, from the cost per point of the frames so far (the first
    frame, whose cost is not known yet, computes at most ``first_points`` points)."""

    def __init__(self, budget_s: float = COMPUTE_BUDGET_S,
                 first_points: int = FIRST_FRAME_POINTS) -> None:
        self.budget_s = budget_s
        self.first_points = first_points
        self.cost_per_point: float | None = None

    def stride(self, points: int) -> int:
        if self.cost_per_point is None:
            return max(1, math.ceil(math.sqrt(points / self.first_points)))
        return max(1, math.ceil(math.sqrt(points * self.cost_per_point / self.budget_s)))

    def timed(self, points: int, work: Callable[[], object]) -> object:
        """Run ``work`` (computing ``points`` points) and learn its cost."""
        t0 = time.perf_counter()
        out = work()
        cost = (time.perf_counter() - t0) / max(points, 1)
        self.cost_per_point = cost if self.cost_per_point is None else \
            0.5 * self.cost_per_point + 0.5 * cost
        return out


def coarse_text(stride: int) -> str:
    """What a summary says of a frame drawn on every ``stride``-th point ("" for all)."""
    if stride == 1:
        return ""
    nth = {2: "2nd", 3: "3rd"}.get(stride, f"{stride}th")
    return f", every {nth} point in each direction to keep up"


class PointBinding:
    """A slider's values over a tab whose operating point has fields of its own (e, V, Fz):
    such a parameter starts from its field, follows it until moved, and a moved value is
    written into it (so the field always shows what the result used); every other
    parameter starts from the Parameters tab.

    ``live`` and ``loop`` are set by the tab once made (they need :meth:`base`).
    """

    def __init__(self, point: OperatingPoint, session: Session,
                 model: Callable[[], GearModel]) -> None:
        self.point, self.session, self.model = point, session, model
        self.live: LiveParameter | None = None
        self.loop: LiveLoop | None = None

    def base(self, name: str) -> float:
        if name in self.point.active_names():
            f = self.point.fields[name]
            if f.is_valid():
                return float(f.value())
        return self.session.values_for(self.model())[name]

    def others(self) -> dict[str, float]:
        """Moved values of parameters without a field here (those with one are in it)."""
        assert self.live is not None
        return {k: v for k, v in self.live.overrides().items()
                if k not in self.point.active_names()}

    def follow_fields(self) -> None:
        """A field edited here: a value not moved on the slider follows it."""
        live = self.live
        if live is None or self.loop is None or self.loop.pending:
            return
        name = live.name
        if name is not None and name in self.point.active_names() and \
                name not in live.overrides():
            live.follow(name)

    def write_fields(self) -> None:
        """Before a frame: the moved values of the operating point go into its fields."""
        assert self.live is not None
        for name, value in self.live.overrides().items():
            if name in self.point.active_names():
                self.point.fields[name].set_value(round_significant(value, 6))

    def described(self) -> dict[str, tuple[str, str]]:
        assert self.live is not None
        return self.live.described(self.point.active_names())


class LiveSlider(QDoubleSlider):
    """The slider of a :class:`LiveParameter`: in a scrolling settings panel, the mouse
    wheel moves it only once it has the focus (clicked or tabbed into); over it unfocused,
    the wheel scrolls the panel."""

    def __init__(self, orientation: Qt.Orientation, parent: QWidget | None = None) -> None:
        super().__init__(orientation, parent)
        wheel_needs_focus(self)

    def wheelEvent(self, event: QWheelEvent) -> None:
        if not self.hasFocus():
            event.ignore()  # the panel behind scrolls instead
            return
        super().wheelEvent(event)


class LiveParameter(QGroupBox):
    """Which parameter moves, its slider and value: a value of this tab's own.

    ``moved(name, value, phase)`` on every change of the slider, ``phase`` as in
    :meth:`LiveLoop.move`.
    ``candidates()``: the parameters that may move (the fixed ones of the
    tab's model); ``base(name)``: where a parameter starts (the Parameters
    tab's value for the tab's model).
    """

    moved = Signal(str, float, str)

    def __init__(self, title: str, model: Callable[[], GearModel],
                 candidates: Callable[[], Sequence[str]], base: Callable[[str], float],
                 parent: QWidget | None = None) -> None:
        super().__init__(title, parent)
        self._model, self._candidates, self._base = model, candidates, base
        self.setToolTip("Move a parameter continuously: the result follows while you drag, "
                        "and is recomputed exactly when you let go. The value is this tab's "
                        "own; it starts from the Parameters tab and follows its changes.")
        layout = QFormLayout(self)
        names = list(candidates())
        m = model()
        self.choice = ChoiceField(self._options(m, names), names[0] if names else "", "The parameter the slider moves (any parameter that "
                                  "is not an axis of the result). No unit.", self)
        layout.addRow(QLabel("Parameter"), self.choice)
        self.slider = LiveSlider(Qt.Orientation.Horizontal)
        self.slider.setRange(0.0, 1.0)
        self.slider.setSingleStep(1.0 / STEPS)
        self.slider.setPageStep(0.05)
        self.value_label = QLabel()
        self.value_label.setMinimumWidth(110)
        row = QHBoxLayout()
        row.addWidget(self.slider, 1)
        row.addWidget(self.value_label)
        layout.addRow(row)
        self.range_label = QLabel()
        self.range_label.setWordWrap(True)
        self.reset_button = QPushButton("Back to the Parameters tab's value")
        self.reset_button.setToolTip("Forget this tab's own value of the parameter")
        self.reset_button.clicked.connect(self.reset_value)
        layout.addRow(self.range_label)
        layout.addRow(self.reset_button)
        self.range: SliderRange | None = None
        #: This tab's own values of the model it is on, by name: a moved value belongs to
        #: its model (another model with a parameter of the same name has its own).
        self._values: dict[str, float] = {}
        #: The values moved here on the other models, kept for when the tab is back on them.
        self._other_models: dict[str, dict[str, float]] = {}
        self._on_model = m.name
        self._quiet = False
        self.choice.currentIndexChanged.connect(lambda _i: self._picked())
        self.slider.valueChanged.connect(self._slid)
        self.slider.sliderReleased.connect(lambda: self._slid(self.slider.value(), released=True))
        self.refresh()

    def model(self) -> GearModel:
        """The tab's model."""
        return self._model()

    # -- what moves --------------------------------------------------------------
    @property
    def name(self) -> str | None:
        value = self.choice.value() if self.choice.count() else None
        return value if isinstance(value, str) else None

    def overrides(self) -> dict[str, float]:
        """This tab's own values on its model: of every parameter moved here (and not reset
        since)."""
        if self.model().name != self._on_model:
            self.refresh()  # (asked before the tab heard of its new model)
        return dict(self._values)

    def described(self, skip: Sequence[str] = ()) -> dict[str, tuple[str, str]]:
        """The moved value as a result's input (see ``AnalysisTab.result_inputs``), unless
        it is one of ``skip`` (a value a field of the tab holds, described there)."""
        m = self.model()
        return {f"parameter {k}": (k, f"{v:.10g} {m.spec(k).unit}".rstrip())
                for k, v in self.overrides().items() if m.uses(k) and k not in skip}

    def moved_text(self) -> str:
        """``"k_psi = 67830.2"`` for the chosen parameter if it was moved here, else ""."""
        name = self.name
        return f"{name} = {self._values[name]:.6g}" if name in self._values else ""

    def value(self) -> float | None:
        name = self.name
        if name is None:
            return None
        return self._values.get(name, self._base(name))

    def refresh(self) -> None:
        """The tab's model or axes changed: offer its fixed parameters, keep the choice. On
        another model, the values moved on it earlier (none at first) and a range around
        the chosen parameter's value there."""
        names = list(self._candidates())
        m = self.model()
        keep = self.name
        switched = m.name != self._on_model
        if switched:  # the values moved on the other model stay with it
            self._other_models[self._on_model] = self._values
            self._values = self._other_models.pop(m.name, {})
            self._on_model = m.name
        self._values = {k: v for k, v in self._values.items() if k in names}
        self._quiet = True
        try:
            self.choice.set_options(self._options(m, names), fallback=names[0] if names else None)
            if keep in names:
                self.choice.set_value(keep)
        finally:
            self._quiet = False
        # Another parameter, or the same name on another model: a range around its value.
        self._picked(recentre=switched or keep != self.name)

    @staticmethod
    def _options(m: GearModel, names: Sequence[str]) -> list[tuple[str, str]]:
        return [(n, f"{n} — {m.spec(n).description}") for n in names]

    def follow(self, name: str) -> None:
        """The Parameters tab changed ``name``: a value not moved here follows it."""
        if name == self.name and name not in self._values:
            self._picked(recentre=True)

    def forget(self) -> None:
        """Every value moved here, on every model, back to the Parameters tab's (a reset or
        a project opened)."""
        self._values.clear()
        self._other_models.clear()
        self._picked(recentre=True)

    def reset_value(self) -> None:
        name = self.name
        if name is not None and self._values.pop(name, None) is not None:
            self._picked(recentre=True)
            self.moved.emit(name, self._base(name), "release")

    def _picked(self, recentre: bool = True) -> None:
        name = self.name
        enabled = name is not None
        self.slider.setEnabled(enabled)
        self.reset_button.setEnabled(enabled and name in self._values)
        if name is None:
            self.range = None
            self.value_label.setText("")
            self.range_label.setText("This model has no parameter to move here.")
            return
        value = self.value()
        assert value is not None
        s = self.model().spec(name)
        if recentre or self.range is None:
            self.range = slider_range(s, value)
        self._show(value)
        self._quiet = True
        try:
            self.slider.setValue(self.range.position(value))
        finally:
            self._quiet = False
        text = f"Range {self.range.text()} {s.unit}".rstrip()
        m = self.model()
        others = [f"{k} = {v:.6g} {m.spec(k).unit}".rstrip()
                  for k, v in self._values.items() if k != name]
        if others:
            text += ". Also moved here: " + ", ".join(others)
        self.range_label.setText(text)

    def _show(self, value: float) -> None:
        name = self.name
        unit = self.model().spec(name).unit if name else ""
        self.value_label.setText(f"{value:.6g} {unit}".rstrip())
        self.value_label.setToolTip(f"{name} = {value:.10g} {unit}".rstrip())

    def _slid(self, u: float, released: bool = False) -> None:
        if self._quiet or self.range is None or self.name is None:
            return
        value = self.range.value(float(u))
        self._values[self.name] = value
        self.reset_button.setEnabled(True)
        self._show(value)
        phase = "release" if released else ("drag" if self.slider.isSliderDown() else "step")
        self.moved.emit(self.name, value, phase)

    def set_position(self, u: float, held: bool = True) -> None:
        """Move the slider to position ``u`` as a drag would (tests, benchmarks)."""
        if held:
            if not self.slider.isSliderDown():
                self.slider.setSliderDown(True)
            self.slider.setValue(u)
        elif self.slider.isSliderDown():
            self.slider.setValue(u)
            self.slider.setSliderDown(False)  # emits sliderReleased: the value is at rest
        else:
            self.slider.setValue(u)  # as a key or wheel step
