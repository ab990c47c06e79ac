"""Test data tab: refine a gear's parameters from its tests (issue 22).

The same fit as ``lagesh fit``: the record files (each with the operating point of
its run) and an optional modal file are read and checked
(:func:`lagesh.app.fit.fit_request`), the free parameters estimated within their
bounds by weighted nonlinear least squares
(:func:`lagesh.analysis.fit.estimate.iter_fit`) off the GUI thread with progress
and Cancel, and the result shown: measured against fitted per record (and the modal
points on the fitted modes, :func:`lagesh.plotting.fit.draw_fit`), the parameter
table with standard errors, 95 % intervals and identifiability, and the residual
rms per record. "Use these values" puts the identifiable estimates into the
Parameters tab.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from PySide6.QtWidgets import QFileDialog, QHBoxLayout, QPushButton, QWidget

from lagesh.analysis.fit.estimate import FitResult
from lagesh.analysis.progress import Work
from lagesh.app.fit import LOSSES, FittedModes, RecordInput, iter_fit_files, write_residuals_csv
from lagesh.errors import LageshInputError
from lagesh.gui.fields import NumberSpec, round_significant
from lagesh.gui.tabs.base import AnalysisTab, TabContext
from lagesh.gui.tabs.labels import add_row, tip_label
from lagesh.gui.tabs.test_data_inputs import (
    FreeTable,
    ModalFile,
    RecordTable,
)
from lagesh.gui.tabs.test_data_results import ParameterTable, draw_result, result_modes, summary
from lagesh.gui.tabs.test_data_settings import check_free_settings, check_record_settings
from lagesh.models import GearModel, GearParameters

CSV_FILTER = "CSV table (*.csv);;All files (*)"
DEFAULT_STARTS = 4
MAX_STARTS = 1000
#: Significant digits of a fitted value put into the Parameters tab.
DIGITS = 6
LOSS_OPTIONS = {"linear": "linear (least squares)", "soft_l1": "soft L1 (robust)",
                "huber": "Huber (robust)"}


def _check_starts(value: float) -> None:
    if not 0 <= value <= MAX_STARTS or value != int(value):
        raise LageshInputError(f"starts = {value:g}; allowed: a whole number from 0 to "
                               f"{MAX_STARTS}")


STARTS_SPEC = NumberSpec("starts", "extra starting points of the optimiser (scrambled Sobol' "
                         "points inside the bounds) besides the Parameters tab's values; the "
                         "best fit is kept", "", f"a whole number from 0 to {MAX_STARTS}",
                         check=_check_starts, integer=True)
LOSS_TOOLTIP = ("How residuals count: linear is plain least squares (the intervals assume it); "
                "soft L1 and Huber weigh outliers less (robust). No unit.")


def iter_fit_and_modes(model: GearModel, params: GearParameters,
                       records: list[RecordInput], free: tuple[str, ...],
                       **options: Any) -> Work[tuple[FitResult, FittedModes | None]]:
    """Worker task: read the files and fit (:func:`~lagesh.app.fit.iter_fit_files`), then
    the fitted modes for the modal points (if any) — all off the GUI thread."""
    result = yield from iter_fit_files(model, params, records, free, **options)
    return result, result_modes(result)


class TestDataTab(AnalysisTab):
    """Records with their operating points, a modal file, the free parameters and bounds;
    Fit → measured vs fitted, the parameter table; Use these values."""

    __test__ = False  # (not a pytest test class, despite its name)

    key = "test_data"
    title = "Test data"
    placeholder = ("Add test records (CSV: t and the model's states), check the parameters "
                   "to estimate and press “Fit”.")
    recompute_hint = "press Fit"

    def __init__(self, ctx: TabContext, parent: QWidget | None = None) -> None:
        super().__init__(ctx, parent)
        self.result: FitResult | None = None
        self.modes: FittedModes | None = None
        self.model_group()

        rec = self.group("Records", RecordTable.TOOLTIP)
        self.records = RecordTable(self.form, self.current_model, self._start_value,
                                   lambda m: m.defaults(**self.session.values_for(m)))
        rec.addRow(self.records.table)
        self.add_button = self._button("Add records…", "Read one or more record files (CSV: "
                                       "header t and state names such as psi, SI units); a file "
                                       "listed already is read again", self.ask_records)
        self.remove_button = self._button("Remove", "Take the selected rows out of the fit",
                                          self.remove_selected)
        self.clear_button = self._button("Clear", "Take every record out", self.records.clear)
        rec.addRow(self._row(self.add_button, self.remove_button, self.clear_button))

        modal = self.group("Modal file (optional)", ModalFile.TOOLTIP)
        self.modal = ModalFile(self.current_model)
        modal.addRow(self.modal.label)
        self.modal_button = self._button("Modal file…", "Read a modal file (CSV: V, "
                                         "frequency_hz, damping_ratio[, mode])", self.ask_modal)
        self.modal_clear_button = self._button("No modal file", "Fit the records only",
                                               lambda: self.set_modal(None))
        modal.addRow(self._row(self.modal_button, self.modal_clear_button))

        free = self.group("Free parameters", FreeTable.TOOLTIP)
        self.free = FreeTable(self.form, lambda n: self.session.values_for(
            self.current_model())[n])
        free.addRow(self.free.table)
        self.session.parameterChanged.connect(lambda name, _v: self.free.follow(name))

        options = self.group("Options")
        self.starts_field = self.form.number("starts", STARTS_SPEC, DEFAULT_STARTS)
        add_row(options, "Starts", self.starts_field, STARTS_SPEC.tooltip)
        self.loss_field = self.form.choice(
            "loss", [(k, LOSS_OPTIONS.get(k, k)) for k in LOSSES], "linear", LOSS_TOOLTIP)
        options.addRow(tip_label("Loss", LOSS_TOOLTIP), self.loss_field)

        run = self.pinned_group("Fit")
        self.fit_button = self.action_button(
            run, "Fit", "Estimate the checked parameters from the records (and modal points): "
            "weighted least squares with exact sensitivities, several starts, noise estimated "
            "from the residuals; intervals and identifiability with the result", self.run)
        self.use_button = self.action_button(
            run, "Use these values", "Put the fitted values of the parameters the data "
            "determine into the Parameters tab (those not identifiable are left as they are)",
            self.use_values)
        self.use_button.setEnabled(False)
        self.parameter_table = ParameterTable()
        # Under the plot, above the summary.
        self.below_plot.insertWidget(self.below_plot.indexOf(self.summary), self.parameter_table)
        self.finish_inputs()
        self.form.changed.connect(lambda: self.records.set_free(self.free.free()))
        self.model_changed(self.model_field.value())

    @staticmethod
    def _button(text: str, tooltip: str, slot: Any) -> QPushButton:
        b = QPushButton(text)
        b.setToolTip(tooltip)
        b.clicked.connect(lambda _checked=False: slot())
        return b

    @staticmethod
    def _row(*widgets: QWidget) -> QWidget:
        row = QWidget()
        layout = QHBoxLayout(row)
        layout.setContentsMargins(0, 0, 0, 0)
        for w in widgets:
            layout.addWidget(w)
        return row

    def _start_value(self, name: str) -> float:
        return self.session.values_for(self.current_model())[name]

    def model_changed(self, model: str) -> None:
        m = self.session.model_named(model)
        kept = [n for n in self.free.free() if m.uses(n)]
        self.free.set_model(m, kept)
        self.records.set_model(m)
        self.modal.reread()
        self.records.set_free(self.free.free())
        self._show_file_problems()

    # -- files -------------------------------------------------------------------------
    def add_records(self, paths: list[str | Path],
                    at: Mapping[str, float] | None = None) -> list[str]:
        """Read the record files ``paths`` (each at ``at``, default: its row's or the
        Parameters tab's values); returns the problems of those that cannot be used (each
        shown in its row; the other records stay as they are)."""
        problems = [p for p in (self.records.add(path, at) for path in paths) if p]
        self.records.set_free(self.free.free())
        self._show_file_problems(problems)
        return problems

    def ask_records(self) -> None:
        paths, _ = QFileDialog.getOpenFileNames(self, "Add test records", "", CSV_FILTER)
        if paths:
            self.add_records(list(paths))

    def remove_selected(self) -> None:
        self.records.remove(self.records.selected())
        self._show_file_problems()

    def set_modal(self, path: str | Path | None) -> str | None:
        """Use the modal file ``path`` (None: none); returns its problem, or None."""
        problem = self.modal.set_path(path)
        self.form.changed.emit()
        self._show_file_problems([problem] if problem else [])
        return problem

    def ask_modal(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Modal file", "", CSV_FILTER)
        if path:
            self.set_modal(path)

    def _show_file_problems(self, fresh: list[str] | None = None) -> None:
        """The latest file problem in the message (and the status bar), or none left."""
        problems = [r.problem for r in self.records.rows if r.problem]
        if self.modal.problem:
            problems.append(self.modal.problem)
        if fresh:
            self.show_problem(fresh[-1])
        elif problems:
            self.show_problem(problems[-1])
        elif self.message.text():
            self._set_message("")

    # -- computing -----------------------------------------------------------------------
    def request(self) -> tuple[tuple[Any, ...], dict[str, Any]]:
        """The fit's arguments, checked (raises :class:`LageshInputError`)."""
        model = self.current_model()
        bounds = self.free.bounds()
        free = tuple(bounds)
        rows = self.records.usable()
        inputs = [RecordInput(str(r.path), self.records.at(r, exclude=free)) for r in rows]
        modal = self.modal.path if self.modal.path is not None and not self.modal.problem \
            else None
        if not inputs and modal is None:
            raise LageshInputError("no data: add a record file (or a modal file) that can be "
                                   "read")
        params = self.session.parameters(model, exclude=free)
        options = {"modal": modal, "bounds": bounds,
                   "starts": int(self.starts_field.value()), "loss": self.loss_field.value()}
        return (model, params, inputs, free), options

    def swept_parameters(self) -> set[str]:
        """The free parameters (estimated) and, with records, their operating points."""
        names = set(self.free.free())
        if self.records.usable():
            names |= set(self.records.names)
        return names

    def result_inputs(self) -> dict[str, tuple[str, str]]:
        """As every tab's, with the files, and only the free parameters' bounds."""
        free = set(self.free.free())
        inputs = {k: v for k, v in super().result_inputs().items()
                  if not (k[:3] in ("lo.", "hi.") and k[3:] not in free)}
        rows = self.records.usable()
        inputs["records"] = ("records", ", ".join(str(r.path) for r in rows) or "none")
        inputs["modal"] = ("modal file", str(self.modal.path) if self.modal.path is not None
                           and not self.modal.problem else "none")
        return inputs

    def run(self) -> None:
        got = self.collect(self.request)
        if got is None:
            return
        args, options = got
        n = len(args[2])
        self.start(iter_fit_and_modes, *args, **options,
                   label=f"fit of {', '.join(args[3])} to {n} record(s)"
                         + (" and modal points" if options["modal"] else ""),
                   on_done=self.show_result)

    def show_result(self, done: tuple[FitResult, FittedModes | None]) -> None:
        result, modes = done
        self.result, self.modes = result, modes
        self.plot.draw(lambda fig: draw_result(fig, result, modes),
                       lambda path: write_residuals_csv(path, result, modes))
        self.parameter_table.show_result(result)
        text = summary(result)
        unused = [r.path.name for r in self.records.rows if r.record is None]
        if unused:
            text += f" Not fitted (cannot be used): {', '.join(unused)}."
        self.summary.setText(text)
        self.use_button.setEnabled(True)
        state = "converged" if result.converged else "did not converge"
        self.feedback.note(f"fit {state}: " + ", ".join(
            f"{n} = {e.value:.4g}" for n, e in result.parameters.items()))
        self.resultShown.emit(result)

    def use_values(self) -> None:
        """The identifiable estimates into the Parameters tab (its model: the fit's)."""
        result = self.result
        if result is None:
            return
        model = result.request.model
        chosen = {n: round_significant(e.value, DIGITS) for n, e in result.parameters.items()
                  if result.identifiable.get(n, (True, ""))[0]}
        left = [n for n in result.parameters if n not in chosen]
        if not chosen:
            self.show_problem("no fitted value to use: the data determine none of "
                              + ", ".join(left))
            return
        try:
            if self.session.model.name != model.name:
                self.session.set_model(model)
            for n, v in chosen.items():
                self.session.set_value(n, v)
        except LageshInputError as exc:
            self.report(exc)
            return
        self.feedback.note("Parameters tab: " + ", ".join(f"{n} = {v:g}" for n, v in
                                                          chosen.items())
                           + (f" (not identifiable, left as they were: {', '.join(left)})"
                              if left else ""))

    # -- project file ------------------------------------------------------------------
    STATIC_KEYS = ("model", "starts", "loss")

    def settings(self) -> dict[str, Any]:
        self.form.settings()  # refuse to save while a field is invalid
        out: dict[str, Any] = {k: self.form.value(k) for k in self.STATIC_KEYS}
        out["records"] = [{"path": str(r.path), "at": self.records.at(r)}
                          for r in self.records.rows]
        out["modal"] = str(self.modal.path) if self.modal.path is not None else ""
        out["free"] = list(self.free.free())
        out["bounds"] = {n: list(b) for n, b in self.free.shown_bounds().items()}
        return out

    def check_settings(self, doc: object, where: str, model: str | None = None) -> dict[str, Any]:
        checked = super().check_settings(doc, where, model)
        assert isinstance(doc, Mapping)  # (the form refused anything else)
        m = self.session.model_named(self.settings_model(checked, model))
        checked["records"], checked["modal"] = check_record_settings(doc, m, where)
        checked["free"], checked["bounds"] = check_free_settings(doc, m, where)
        return checked

    def apply_settings(self, settings: Mapping[str, Any]) -> None:
        static = {k: v for k, v in settings.items() if k in self.STATIC_KEYS}
        super().apply_settings(static)
        self.records.clear()
        self.modal.set_path(None)
        self.model_changed(self.model_field.value())
        self.free.set_free(settings.get("free", []), settings.get("bounds", {}))
        for path, at in settings.get("records", []):
            self.records.add(path, at)
        if settings.get("modal"):
            self.modal.set_path(settings["modal"])
        self.records.set_free(self.free.free())
        self._show_file_problems()

    def snapshot(self) -> dict[str, Any]:
        """As typed: the static fields, the free parameters and bounds, each record's path
        and operating point, the modal file."""
        free = set(self.free.free())
        out = {k: v for k, v in super().snapshot().items() if not k.startswith("record")
               and not (k[:3] in ("lo.", "hi.") and k[3:] not in free)}
        out["records"] = [(str(r.path), {n: f.text() for n, f in r.fields.items()} or r.at)
                          for r in self.records.rows]
        out["modal"] = str(self.modal.path) if self.modal.path is not None else ""
        return out
