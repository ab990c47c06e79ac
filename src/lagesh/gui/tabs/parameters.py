"""Parameters tab: the gear's parameter table, the starting values of every other tab."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QAbstractItemView,
    QComboBox,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from lagesh.errors import LageshInputError, ProjectFileError
from lagesh.gui.fields import NumberField, parameter_spec, parse_number, round_significant
from lagesh.gui.tabs.base import MODEL_TOOLTIP, Tab, TabContext, model_options
from lagesh.models import PARAMETER_SPECS, GearParameters, derived_K, model_parameters

COLUMNS = ("Parameter", "Description", "Unit", "Value")
INTRO = (
    "The gear's parameters (SI units). They are the starting values of the other tabs: "
    "a change here is copied into their fields. 2-DOF shows the lateral parameters too."
)


class ParametersTab(Tab):
    """Table of parameter, description, unit and value, with a 1-DOF / 2-DOF selector."""

    key = "parameters"
    title = "Parameters"

    def __init__(self, ctx: TabContext, parent: QWidget | None = None) -> None:
        super().__init__(ctx, parent)
        intro = QLabel(INTRO)
        intro.setWordWrap(True)

        self.model_field = self.form.choice("model", model_options(), default="1dof",
                                            tooltip=MODEL_TOOLTIP + " Shows that model's parameters.")
        self.model_field.edited.connect(lambda: self.session.set_model(self.model_field.value()))
        self.session.modelChanged.connect(self._on_session_model)

        self.defaults_button = QPushButton("Restore defaults")
        self.defaults_button.setToolTip("Set every parameter back to its default value (DESIGN.md §1)")
        self.defaults_button.clicked.connect(self.restore_defaults)
        self.derive_k_button = QPushButton("K from Fz")
        self.derive_k_button.setToolTip(
            "Set K = −0.15·a²·C_f_alpha·Fz (Nm²/rad), its physical origin. "
            "K otherwise stays fixed when Fz changes, as in the published maps."
        )
        self.derive_k_button.clicked.connect(self.derive_k)

        top = QHBoxLayout()
        model_label = QLabel("Model")
        model_label.setToolTip(MODEL_TOOLTIP)
        top.addWidget(model_label)
        # In this row the selector has room: show the whole model name.
        self.model_field.setSizeAdjustPolicy(QComboBox.SizeAdjustPolicy.AdjustToContents)
        top.addWidget(self.model_field)
        top.addStretch(1)
        top.addWidget(self.derive_k_button)
        top.addWidget(self.defaults_button)

        self.table = QTableWidget(len(PARAMETER_SPECS), len(COLUMNS))
        self.table.setHorizontalHeaderLabels(COLUMNS)
        self.table.verticalHeader().setVisible(False)
        self.table.setSelectionMode(QAbstractItemView.SelectionMode.NoSelection)
        self.table.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        self.table.setFocusPolicy(Qt.FocusPolicy.NoFocus)
        self.fields: dict[str, NumberField] = {}
        self._rows: dict[str, int] = {}
        for row, s in enumerate(PARAMETER_SPECS):
            self._rows[s.name] = row
            for col, text in enumerate((s.name, s.description, s.unit)):
                item = QTableWidgetItem(text)
                item.setToolTip(f"{s.name}: {s.description} ({s.unit})")
                self.table.setItem(row, col, item)
            field = self.form.number(s.name, parameter_spec(s.name), default=s.default)
            field.edited.connect(lambda n=s.name: self._on_edited(n))
            self.fields[s.name] = field
            self.table.setCellWidget(row, 3, field)
        header = self.table.horizontalHeader()
        header.setSectionResizeMode(0, QHeaderView.ResizeMode.ResizeToContents)
        header.setSectionResizeMode(1, QHeaderView.ResizeMode.Stretch)
        header.setSectionResizeMode(2, QHeaderView.ResizeMode.ResizeToContents)
        header.setSectionResizeMode(3, QHeaderView.ResizeMode.Fixed)
        self.table.setColumnWidth(3, 180)
        self.table.verticalHeader().setDefaultSectionSize(30)
        self.session.parameterChanged.connect(self._on_session_value)

        layout = QVBoxLayout(self)
        layout.addWidget(intro)
        layout.addLayout(top)
        layout.addWidget(self.table, 1)
        layout.addWidget(self.message)
        self._show_model_rows(self.session.model)

    # -- binding to the session -----------------------------------------------
    def _on_edited(self, name: str) -> None:
        field = self.fields[name]
        error = field.error()
        if error is None:
            self.session.set_value(name, field.value())
        else:
            self.session.set_problem(name, error)

    def _on_session_value(self, name: str, value: float) -> None:
        field = self.fields[name]
        if parse_number(field.text()) != value or not field.is_valid():
            field.set_value(value)

    def _on_session_model(self, model: str) -> None:
        self.model_field.set_value(model)
        self._show_model_rows(model)

    def _show_model_rows(self, model: str) -> None:
        used = {s.name for s in model_parameters(model)}
        for name, row in self._rows.items():
            self.table.setRowHidden(row, name not in used)

    # -- actions --------------------------------------------------------------
    def restore_defaults(self) -> None:
        self.session.reset(GearParameters(), self.session.model)
        self.form.changed.emit()

    def derive_k(self) -> None:
        try:
            values = self.form.values(["a", "C_f_alpha", "Fz"])
        except LageshInputError as exc:
            self.report(exc)
            return
        # Ten significant digits: −270, not the −270.00000000000006 of the product's rounding.
        k = round_significant(float(derived_K(values["a"], values["C_f_alpha"], values["Fz"])), 10)
        self.session.set_value("K", k)
        self.fields["K"].set_value(k)
        self.form.changed.emit()
        self.feedback.note(f"K = {k:g} Nm²/rad from a, C_f_alpha and Fz")

    # -- project file ---------------------------------------------------------
    # The values themselves travel as the project's "parameters"; the tab keeps the model.
    def settings(self) -> dict[str, Any]:
        self.form.values()  # refuse to save while a field is invalid
        return {"model": self.session.model}

    def check_settings(self, doc: object, where: str) -> dict[str, Any]:
        if not isinstance(doc, Mapping):
            raise ProjectFileError(f"{where} must be an object, got {type(doc).__name__}")
        out = {}
        if "model" in doc:
            try:
                self.model_field.check_value(doc["model"])
            except LageshInputError as exc:
                raise ProjectFileError(f"{where}.model: {exc}") from None
            out["model"] = doc["model"]
        return out

    def apply_settings(self, settings: Mapping[str, Any]) -> None:
        self.session.set_model(settings.get("model", "1dof"))
        self._on_session_model(self.session.model)
        for name, field in self.fields.items():
            field.set_value(self.session.value(name))
        self._set_message("")
