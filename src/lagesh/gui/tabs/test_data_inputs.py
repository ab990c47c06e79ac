"""The Test data tab's inputs: the record files with their operating points, the modal file,
and the free parameters with their bounds.

Every value typed here is a field of the tab's :class:`~lagesh.gui.fields.Form` (added
and removed as rows come and go, like the Parameters tab's), so the tab's messages,
its out-of-date note and the window's "modified" mark see them like any other field.
A file is read as it is added (:func:`~lagesh.analysis.fit.data.read_record`, on the
GUI thread: test records are small), and again when the fit starts; a file that cannot
be used shows the core's one-line message in its own row and is not fitted.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from itertools import count
from pathlib import Path

from PySide6.QtCore import QObject, Qt, Signal
from PySide6.QtGui import QColor
from PySide6.QtWidgets import (
    QAbstractItemView,
    QHeaderView,
    QLabel,
    QTableWidget,
    QTableWidgetItem,
)

from lagesh.analysis.fit.data import ModalPoint, Record, read_modal, read_record
from lagesh.analysis.fit.problem import default_bounds
from lagesh.errors import LageshError
from lagesh.gui.fields import CheckField, FieldError, Form, NumberField, NumberSpec
from lagesh.gui.session import carries
from lagesh.gui.tabs.base import PROBLEM_STYLE
from lagesh.models import GearModel, GearParameters

#: The parameters a record's operating point sets, of those its model has (V first).
OPERATING_NAMES = ("V", "e", "Fz")
BAD_COLOUR = QColor("#b71c1c")
ROW_HEIGHT = 26


def read_problem(exc: BaseException, path: Path) -> str:
    """The one line a file that cannot be used shows."""
    if isinstance(exc, LageshError):
        return str(exc)
    if isinstance(exc, OSError):
        return f"{path.name}: cannot be read ({exc.strerror or exc})"
    raise exc


def _table(columns: Iterable[str]) -> QTableWidget:
    names = list(columns)
    table = QTableWidget(0, len(names))
    table.setHorizontalHeaderLabels(names)
    table.verticalHeader().setVisible(False)
    table.verticalHeader().setDefaultSectionSize(ROW_HEIGHT)
    table.setSelectionMode(QAbstractItemView.SelectionMode.NoSelection)
    table.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
    table.setVerticalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
    table.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
    header = table.horizontalHeader()
    header.setSectionResizeMode(0, QHeaderView.ResizeMode.Stretch)
    for j in range(1, len(names)):
        header.setSectionResizeMode(j, QHeaderView.ResizeMode.Fixed)
    return table


def _fit_height(table: QTableWidget, least_rows: int = 1) -> None:
    """The table as tall as its rows (the input column scrolls, not the table)."""
    rows = max(table.rowCount(), least_rows)
    table.setFixedHeight(table.horizontalHeader().sizeHint().height()
                         + rows * ROW_HEIGHT + 2 * table.frameWidth() + 2)


@dataclass
class RecordRow:
    """One record file: its path, its operating point (fields, or the values kept while
    the file cannot be used) and what reading it gave."""

    id: int
    path: Path
    at: dict[str, float]
    record: Record | None = None
    problem: str | None = None
    fields: dict[str, NumberField] = field(default_factory=dict)

    def key(self, name: str) -> str:
        return f"record{self.id}.{name}"


class RecordTable(QObject):
    """The record files, one row each: the file's name and its operating point."""

    #: Rows came or went, or a file was read again (the form's ``changed`` is emitted too).
    rowsChanged = Signal()

    TOOLTIP = ("The test records (CSV: header t and the model's state names, SI units), one "
               "per row, each with the operating point of its run; every other parameter "
               "comes from the Parameters tab. A file that cannot be used shows why in its "
               "row and is not fitted.")

    def __init__(self, form: Form, model: Callable[[], GearModel],
                 start_value: Callable[[str], float],
                 params: Callable[[GearModel], GearParameters]) -> None:
        """``model()``: the tab's model; ``start_value(name)``: where a new row's operating
        point starts; ``params(model)``: the other parameters (the period check)."""
        super().__init__(form)
        self.form = form
        self._start_value = start_value
        self._params = params
        self._ids = count(1)
        self.rows: list[RecordRow] = []
        self.names: tuple[str, ...] = ()
        self.table = _table(["File"])
        self.table.setToolTip(self.TOOLTIP)
        self.table.setSelectionMode(QAbstractItemView.SelectionMode.ExtendedSelection)
        self.table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self._set_columns(model())

    # -- the rows -------------------------------------------------------------------
    def add(self, path: str | Path, at: Mapping[str, float] | None = None) -> str | None:
        """Add (or read again, if listed) the record file ``path`` at ``at`` (default: the
        row's values, else the Parameters tab's); returns the file's problem, or None."""
        p = Path(path)
        row = next((r for r in self.rows if r.path == p), None)
        if row is None:
            row = RecordRow(next(self._ids), p, {})
            self.rows.append(row)
        values = {n: self._start_value(n) for n in self.names}
        values.update(self._row_values(row))
        if at:
            self._drop_fields(row)
            values.update({k: float(v) for k, v in at.items()})
        row.at = values
        self._read(row)
        self._show()
        return row.problem

    def remove(self, rows: Iterable[int]) -> None:
        """Take out the rows at the given indexes."""
        drop = set(rows)
        for k in sorted(drop, reverse=True):
            if 0 <= k < len(self.rows):
                row = self.rows.pop(k)
                self._drop_fields(row)
        self._show()

    def clear(self) -> None:
        self.remove(range(len(self.rows)))

    def set_model(self, model: GearModel) -> None:
        """Show the operating point of ``model`` and read every file again for it (a value
        shared with the previous model stays)."""
        old = self._current_model
        self._set_columns(model)
        for row in self.rows:
            kept = self._row_values(row)
            self._drop_fields(row)  # (their texts were of the other model)
            row.at = {n: kept[n] if n in kept and old.uses(n) and
                      carries(old.spec(n), model.spec(n)) else self._start_value(n)
                      for n in self.names}
        for row in self.rows:
            self._read(row)
        self._show()

    def selected(self) -> list[int]:
        """The indexes of the selected rows."""
        return sorted({i.row() for i in self.table.selectionModel().selectedRows()})

    def usable(self) -> list[RecordRow]:
        """The rows whose file was read."""
        return [r for r in self.rows if r.record is not None]

    def at(self, row: RecordRow, exclude: Iterable[str] = ()) -> dict[str, float]:
        """The row's operating point (checked; raises :class:`FieldError`)."""
        skip = set(exclude)
        return {n: v for n, v in self._row_values(row, check=True).items() if n not in skip}

    def set_free(self, free: Iterable[str]) -> None:
        """A free parameter's operating-point fields have no say (the fit estimates it)."""
        names = set(free)
        for row in self.rows:
            for n, f in row.fields.items():
                f.setEnabled(n not in names)

    # -- internals -------------------------------------------------------------------
    def _set_columns(self, model: GearModel) -> None:
        self._current_model = model
        self.names = tuple(n for n in OPERATING_NAMES if model.uses(n))
        labels = ["File"] + [f"{n} ({model.spec(n).unit})" if model.spec(n).unit else n
                             for n in self.names]
        self.table.setColumnCount(len(labels))
        self.table.setHorizontalHeaderLabels(labels)
        header = self.table.horizontalHeader()
        header.setSectionResizeMode(0, QHeaderView.ResizeMode.Stretch)
        for j, n in enumerate(self.names, start=1):
            header.setSectionResizeMode(j, QHeaderView.ResizeMode.Fixed)
            self.table.setColumnWidth(j, 64)
            item = self.table.horizontalHeaderItem(j)
            s = model.spec(n)
            item.setToolTip(f"{n}: {s.description} of each run ({s.unit or 'no unit'})")

    def _row_values(self, row: RecordRow, check: bool = False) -> dict[str, float]:
        """The row's operating point: its fields' values (``check``: raise
        :class:`FieldError` for an invalid one, else keep the last valid value)."""
        if check and row.fields:
            self.form.values([row.key(n) for n in row.fields])  # raises, marking the field
        out = dict(row.at)
        out.update({n: float(f.value()) for n, f in row.fields.items() if f.is_valid()})
        return out

    def _read(self, row: RecordRow) -> None:
        try:
            m = self._current_model
            row.record = read_record(row.path, m, row.at, params=self._params(m))
            row.problem = None
        except (LageshError, OSError) as exc:
            row.record, row.problem = None, read_problem(exc, row.path)

    def _drop_fields(self, row: RecordRow) -> dict[str, str]:
        """Take the row's fields out of the form (the table deletes the widgets); returns
        their texts as typed."""
        texts = {}
        for n, f in row.fields.items():
            texts[n] = f.text()
            if f.is_valid():
                row.at[n] = float(f.value())
            self.form.remove(row.key(n))
        row.fields = {}
        return texts

    def _show(self) -> None:
        """Rebuild the table: a fresh field per operating-point cell (holding the text
        typed before), or the file's problem across the row."""
        model = self._current_model
        typed = {row.id: self._drop_fields(row) for row in self.rows}
        self.table.clearSpans()
        self.table.setRowCount(0)  # (deletes the old cell widgets)
        self.table.setRowCount(len(self.rows))
        for k, row in enumerate(self.rows):
            name = QTableWidgetItem(row.path.name)
            self.table.setItem(k, 0, name)
            if row.problem is not None or row.record is None:
                name.setForeground(BAD_COLOUR)
                name.setToolTip(f"{row.path}\n⚠ {row.problem}\nNot fitted: fix the file and "
                                "add it again, or remove it.")
                msg = QLabel(f"⚠ {row.problem}")
                msg.setStyleSheet(PROBLEM_STYLE)
                msg.setToolTip(str(row.problem))
                if len(self.names) > 1:
                    self.table.setSpan(k, 1, 1, len(self.names))
                if self.names:
                    self.table.setCellWidget(k, 1, msg)
                continue
            rec = row.record
            name.setToolTip(f"{row.path}\n{rec.t.size} samples over {rec.t[-1] - rec.t[0]:g} s "
                            f"of {', '.join(rec.columns)}")
            for j, n in enumerate(self.names, start=1):
                s = model.spec(n)
                spec = NumberSpec(f"{n} of {row.path.name}", f"{s.description} of this run",
                                  s.unit, s.allowed, s.check)
                start = row.at.get(n, self._start_value(n))
                f = NumberField(spec, start)
                if n in typed[row.id]:
                    f.set_text(typed[row.id][n])
                self.form.add(row.key(n), f, start)
                row.fields[n] = f
                self.table.setCellWidget(k, j, f)
        _fit_height(self.table)
        self.rowsChanged.emit()
        self.form.changed.emit()

    def check_table(self) -> None:
        """Raise :class:`FieldError` if an operating point is invalid."""
        for row in self.usable():
            self.at(row)


class ModalFile(QObject):
    """The optional modal file (V, frequency_hz, damping_ratio[, mode]) and what it holds."""

    TOOLTIP = ("Measured modes (CSV: V, frequency_hz, damping_ratio and optionally mode): "
               "fitted alongside the records, each point matched to the nearest mode of the "
               "fitted model at its V. Optional.")

    def __init__(self, model: Callable[[], GearModel]) -> None:
        super().__init__()
        self._model = model
        self.path: Path | None = None
        self.points: tuple[ModalPoint, ...] = ()
        self.problem: str | None = None
        self.label = QLabel("none")
        self.label.setWordWrap(True)
        self.label.setToolTip(self.TOOLTIP)

    def set_path(self, path: str | Path | None) -> str | None:
        """Use the modal file ``path`` (None: none); returns its problem, or None."""
        self.path = None if path in (None, "") else Path(path)  # type: ignore[arg-type]
        self.reread()
        return self.problem

    def reread(self) -> None:
        self.points, self.problem = (), None
        if self.path is not None:
            try:
                self.points = read_modal(self.path, self._model())
            except (LageshError, OSError) as exc:
                self.problem = read_problem(exc, self.path)
        self._show()

    def _show(self) -> None:
        if self.path is None:
            self.label.setText("none")
            self.label.setStyleSheet("")
            self.label.setToolTip(self.TOOLTIP)
        elif self.problem is not None:
            self.label.setText(f"{self.path.name}: ⚠ {self.problem}")
            self.label.setStyleSheet(PROBLEM_STYLE)
            self.label.setToolTip(f"{self.path}\n⚠ {self.problem}\nNot fitted.")
        else:
            self.label.setText(f"{self.path.name}: {len(self.points)} point(s)")
            self.label.setStyleSheet("")
            self.label.setToolTip(f"{self.path}\n{self.TOOLTIP}")


class FreeTable(QObject):
    """Every parameter of the model, each with a check box (estimate it) and its bounds."""

    TOOLTIP = ("Check the parameters to estimate from the data; each stays within its "
               "bounds (defaults: a factor of 10 either side of its value in the Parameters "
               "tab, within what the parameter allows; they follow that value until the "
               "parameter is checked). Unchecked ones are fixed at their values in the "
               "Parameters tab.")

    def __init__(self, form: Form, value: Callable[[str], float]) -> None:
        super().__init__(form)
        self.form = form
        self._value = value
        self.table = _table(["Free", "Lower", "Upper"])
        self.table.setToolTip(self.TOOLTIP)
        for j, tip in ((1, "the lowest value the fit may give each free parameter"),
                       (2, "the highest value the fit may give each free parameter")):
            self.table.setColumnWidth(j, 86)
            self.table.horizontalHeaderItem(j).setToolTip(tip)
        self.table.horizontalHeaderItem(0).setToolTip(self.TOOLTIP)
        self.checks: dict[str, CheckField] = {}
        self.lows: dict[str, NumberField] = {}
        self.highs: dict[str, NumberField] = {}

    def set_model(self, model: GearModel, free: Iterable[str] = ()) -> None:
        """One row per parameter of ``model``, the named ones checked."""
        chosen = set(free)
        for name in list(self.checks):
            for key in (f"free.{name}", f"lo.{name}", f"hi.{name}"):
                self.form.remove(key)
        self.checks, self.lows, self.highs = {}, {}, {}
        self._shown = model
        self.table.setRowCount(0)
        self.table.setRowCount(len(model.parameters))
        for k, s in enumerate(model.parameters):
            unit = s.unit or "no unit"
            check = CheckField(s.name, s.name in chosen,
                               f"{s.name}: {s.description} ({unit}) — check to estimate it "
                               "from the data")
            self.form.add(f"free.{s.name}", check, False)
            lo, hi = default_bounds(s, self._value(s.name))
            fields = []
            for which, v, store in (("lower", lo, self.lows), ("upper", hi, self.highs)):
                spec = NumberSpec(f"{s.name} {which} bound",
                                  f"the {'lowest' if which == 'lower' else 'highest'} value the "
                                  f"fit may give {s.name}, {s.description}", s.unit, s.allowed,
                                  s.check)
                f = NumberField(spec, v)
                self.form.add(f"{'lo' if which == 'lower' else 'hi'}.{s.name}", f, v)
                store[s.name] = f
                fields.append(f)
            self.checks[s.name] = check
            self.table.setCellWidget(k, 0, check)
            self.table.setCellWidget(k, 1, fields[0])
            self.table.setCellWidget(k, 2, fields[1])
        _fit_height(self.table)

    def follow(self, name: str) -> None:
        """The value of ``name`` changed in the Parameters tab: if it is not free, its
        bounds are the defaults about the new value (a free one's stay as set)."""
        check = self.checks.get(name)
        if check is not None and not check.value():
            lo, hi = default_bounds(self._shown.spec(name), self._value(name))
            self.lows[name].set_value(lo)
            self.highs[name].set_value(hi)

    def free(self) -> tuple[str, ...]:
        """The checked parameters, in the model's order."""
        return tuple(n for n, c in self.checks.items() if c.value())

    def set_free(self, names: Iterable[str], bounds: Mapping[str, tuple[float, float]] = {},
                 ) -> None:
        chosen = set(names)
        for n, c in self.checks.items():
            c.set_value(n in chosen)
        for n, (lo, hi) in bounds.items():
            if n in self.lows:
                self.lows[n].set_value(lo)
                self.highs[n].set_value(hi)

    def bounds(self) -> dict[str, tuple[float, float]]:
        """The bounds of the free parameters, checked (raises :class:`FieldError`, marking
        the fields)."""
        free = self.free()
        if not free:
            raise FieldError("no free parameter: check at least one parameter to estimate",
                             [next(iter(self.checks.values()))] if self.checks else [])
        out = {}
        for n in free:
            lo = self.form.values([f"lo.{n}"])[f"lo.{n}"]
            hi = self.form.values([f"hi.{n}"])[f"hi.{n}"]
            if not lo < hi:
                message = f"{n}: the lower bound must be below the upper, got {lo:g} ≥ {hi:g}"
                self.highs[n].set_error(message)
                raise FieldError(message, [self.highs[n]])
            out[n] = (float(lo), float(hi))
        return out

    def shown_bounds(self) -> dict[str, tuple[float, float]]:
        """Every free parameter's bounds as they are (for the project file; may raise)."""
        return {n: (float(self.lows[n].value()), float(self.highs[n].value()))
                for n in self.free()}
