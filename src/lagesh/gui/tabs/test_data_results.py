"""The Test data tab's results: the parameter table, the summary and the figure.

The figure is :func:`lagesh.plotting.fit.draw_fit` (the CLI's ``--png``): measured
against fitted per record and signal, and the modal points on the fitted modes; the
table shows each free parameter's estimate, standard error, 95 % interval (and how it
was obtained) and whether the data determine it, with the reason.
"""

from __future__ import annotations

import math
from html import escape

from matplotlib.figure import Figure
from PySide6.QtGui import QColor
from PySide6.QtWidgets import QAbstractItemView, QTableWidget, QTableWidgetItem

from lagesh.analysis.fit.estimate import FitResult
from lagesh.app.fit import FittedModes, fitted_columns, fitted_modes
from lagesh.gui.tabs.tables import keep_columns_fitted
from lagesh.plotting.fit import draw_fit
from lagesh.plotting.plot import Plot

COLUMNS = ("Parameter", "Value", "Std error", "95 % interval", "Identifiable")
COLUMN_TIPS = (
    "The estimated parameter and its unit",
    "The estimate (the value \u201cUse these values\u201d puts into the Parameters tab)",
    "Standard error of the estimate (linearised, from the weighted residuals' Jacobian)",
    ("95 % confidence interval: linearised (value ± t·std error), profile likelihood where "
     "the linearised one is unreliable, or the bound range for a parameter the data cannot "
     "determine"),
    ("Whether these data determine the parameter; if not, why (the combination they do "
     "determine)"),
)
NOT_IDENTIFIABLE = QColor("#b71c1c")
#: Rows of the parameter table in view before it scrolls.
VISIBLE_ROWS = 3


def _number(x: float, spread: float = math.nan) -> str:
    """``x`` to 4 significant digits, or — with ``spread`` (its standard error) — to as
    many as show the standard error's first two (so an interval's ends differ)."""
    if not math.isfinite(x):
        return "—"
    digits = 4
    if math.isfinite(spread) and spread > 0 and x != 0:
        digits = max(digits, min(15, math.floor(math.log10(abs(x) / spread)) + 2))
    exp = math.floor(math.log10(abs(x))) if x != 0 else 0
    if -4 <= exp < 15:  # fixed point: 1.1e+05 would hide the digits that matter
        return f"{x:.{max(0, digits - 1 - exp)}f}"
    return f"{x:.{digits}g}"


class ParameterTable(QTableWidget):
    """One row per free parameter of a fit."""

    def __init__(self) -> None:
        super().__init__(0, len(COLUMNS))
        self.setHorizontalHeaderLabels(COLUMNS)
        for j, tip in enumerate(COLUMN_TIPS):
            self.horizontalHeaderItem(j).setToolTip(tip)
        self.setToolTip("The fitted parameters: estimate, standard error, 95 % interval and "
                        "identifiability (hover a row for the reason in full)")
        self.verticalHeader().setVisible(False)
        self.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        self.setSelectionMode(QAbstractItemView.SelectionMode.NoSelection)
        rows = self.verticalHeader().defaultSectionSize()
        self.setFixedHeight(self.horizontalHeader().sizeHint().height()
                            + VISIBLE_ROWS * rows + 2 * self.frameWidth() + 2)
        keep_columns_fitted(self)

    def show_result(self, result: FitResult | None) -> None:
        self.setRowCount(0)
        if result is None:
            return
        model = result.request.model
        self.setRowCount(len(result.parameters))
        for k, (name, e) in enumerate(result.parameters.items()):
            ok, why = result.identifiable.get(name, (True, ""))
            unit = model.spec(name).unit
            lo, hi = e.ci95
            interval = (f"[{_number(lo, e.std_error)}, {_number(hi, e.std_error)}] "
                        f"({e.interval})")
            cells = (f"{name} ({unit})" if unit else name, _number(e.value, e.std_error),
                     _number(e.std_error), interval, "yes" if ok else f"no — {why}")
            tip = (f"{name} = {e.value:.6g} {unit}, std error {_number(e.std_error)}, 95 % "
                   f"interval {interval}.\n" + ("Identifiable" if ok else "Not identifiable")
                   + (f": {why}" if why else ""))
            for j, text in enumerate(cells):
                item = QTableWidgetItem(text)
                item.setToolTip(tip)
                if not ok:
                    item.setForeground(NOT_IDENTIFIABLE)
                self.setItem(k, j, item)
        keep_columns_fitted(self)


def draw_result(fig: Figure, result: FitResult, modes: FittedModes | None) -> Plot:
    """The fit's figure in ``fig`` (as the CLI's ``--png``)."""
    fitted = {r.name: fitted_columns(result, r) for r in result.request.records}
    tracks = [m.track for m in modes.matches] if modes is not None else []
    return draw_fit(fig, result, fitted, modes.sweep if modes is not None else None, tracks)


def result_modes(result: FitResult) -> FittedModes | None:
    """The fitted modes with the measured points matched (None without modal points)."""
    return fitted_modes(result) if result.request.modal else None


def summary(result: FitResult) -> str:
    """The text under the plot: convergence, residual rms per record, what the data cannot
    separate."""
    req = result.request
    state = ("converged" if result.converged else
             "<b style='color:#b71c1c'>did NOT converge</b>")
    rms = ", ".join(f"{escape(k)} {v:.3g}" for k, v in result.residual_rms.items())
    data = f"{len(req.records)} record(s)" + (f", {len(req.modal)} modal point(s)"
                                              if req.modal else "")
    text = (f"<b>{escape(req.model.title)}</b>: fit of {escape(', '.join(req.free))} to {data} "
            f"{state} ({escape(result.message)}). <b>Residual rms</b>: {rms or '—'}.")
    bad = [n for n, (ok, _why) in result.identifiable.items() if not ok]
    if bad:
        text += (f" <b>Not identifiable</b> from these data: {escape(', '.join(bad))}"
                 + (f" — only {escape('; '.join(result.unidentified))} is determined"
                    if result.unidentified else "") + ".")
    return text
