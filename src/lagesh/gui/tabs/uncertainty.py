"""Uncertainty tab: how likely the gear is to shimmy when its parameters are not known exactly.

The same analysis as ``lagesh robust``
(:func:`lagesh.analysis.uncertainty.robust.iter_robust_sweep`), off the GUI
thread with progress and Cancel: for every value of a swept parameter, the
probability of linear instability over the uncertain parameters (scrambled
Sobol' points) with its 95 % Wilson interval, the worst case over the
samples, and the parameters ranked by their Sobol' indices — drawn by
:func:`lagesh.plotting.uncertainty.draw_robust_sweep`.
"""

from __future__ import annotations

import re
from html import escape
from typing import Any

from PySide6.QtWidgets import QWidget

from lagesh.analysis.uncertainty.distributions import (
    ParameterDistribution,
    check_samples,
    check_seed,
    check_variations,
    parse_vary,
)
from lagesh.analysis.uncertainty.robust import (
    DEFAULT_SAMPLES,
    RobustSweep,
    describe_probability,
    iter_robust_sweep,
)
from lagesh.errors import LageshInputError
from lagesh.export import write_robust_csv
from lagesh.gui.fields import FieldError, NumberSpec, TextField
from lagesh.gui.tabs.base import AnalysisTab, TabContext
from lagesh.gui.tabs.labels import add_row
from lagesh.gui.tabs.sweep_fields import ChosenAxis, RangeGrid
from lagesh.models import GearModel, GearParameters
from lagesh.plotting.uncertainty import draw_robust_sweep

#: The issue's example: the thesis's gear with its yaw stiffness and tyre known to ±20 %/±10 %.
DEFAULT_VARY = "k_psi=pm:20%; C_f_alpha=pm:10%"
DEFAULT_SWEEP = (1.0, 200.0, 200)
#: One uncertain parameter: NAME=uniform:LO:HI, NAME=normal:MEAN:SD or NAME=pm:P%.
VARY_ITEM = re.compile(r"^\s*[A-Za-z_][A-Za-z0-9_]*\s*=\s*(uniform|normal|pm):\S+\s*$")


def split_vary(text: str) -> list[str]:
    """The ``NAME=DIST`` items of the field (separated by semicolons or new lines)."""
    return [item.strip() for item in re.split(r"[;\n]", text) if item.strip()]


def _check_vary_text(text: str) -> None:
    items = split_vary(text)
    if not items:
        raise LageshInputError("no uncertain parameter; allowed: NAME=DIST items separated by "
                               "semicolons, DIST uniform:LO:HI, normal:MEAN:SD or pm:P%")
    for item in items:
        if not VARY_ITEM.match(item):
            raise LageshInputError(f"{item!r} is not NAME=DIST; allowed: DIST uniform:LO:HI, "
                                   "normal:MEAN:SD or pm:P% (e.g. k_psi=pm:20%)")


VARY_SPEC = NumberSpec(
    "uncertain parameters", "each uncertain parameter and how it is distributed", "",
    "NAME=DIST items separated by semicolons; DIST uniform:LO:HI, normal:MEAN:SD "
    "(truncated at the parameter's bounds) or pm:P% (uniform ±P % about its value here)",
    check=_check_vary_text)


def _check_samples(value: float) -> None:
    if value != int(value):
        raise LageshInputError(f"samples = {value:g}; allowed: a power of 2")
    check_samples(int(value))


def _check_seed(value: float) -> None:
    if value != int(value):
        raise LageshInputError(f"seed = {value:g}; allowed: a whole number ≥ 0")
    check_seed(int(value))


SAMPLES_SPEC = NumberSpec("samples", "Sobol' points N in each of Saltelli's matrices A and B "
                          "(the probability uses 2N samples per swept value)", "",
                          "a power of 2 from 2 to 4194304", check=_check_samples, integer=True)
SEED_SPEC = NumberSpec("seed", "seed of the scrambled Sobol' points (the same seed, the same "
                       "result)", "", "a whole number ≥ 0", check=_check_seed, integer=True)


class UncertaintyTab(AnalysisTab):
    """Model, swept parameter, uncertain parameters and their distributions, samples; Run."""

    key = "uncertainty"
    title = "Uncertainty"
    placeholder = "Press “Run” for the probability of shimmy under uncertain parameters."
    recompute_hint = "press Run"

    def __init__(self, ctx: TabContext, parent: QWidget | None = None) -> None:
        super().__init__(ctx, parent)
        self.result: RobustSweep | None = None
        self.model_group()

        sweep = self.group("Sweep", "The probability is computed at each value of this "
                           "parameter; every parameter neither swept nor uncertain comes from "
                           "the Parameters tab.")
        self.sweep = ChosenAxis(self.form, "sweep", "swept", "V", "of the uncertainty sweep",
                                model=self.current_model, start=DEFAULT_SWEEP)
        add_row(sweep, "Parameter", self.sweep.choice)
        self.ranges = RangeGrid("Sweep range", "The swept parameter runs from min to max over "
                                "the given number of evenly spaced values.", [self.sweep])
        self.inputs.addWidget(self.ranges)

        unc = self.group("Uncertain parameters",
                         "How each uncertain parameter is distributed. pm:P% is uniform ±P % "
                         "about the parameter's value in the Parameters tab.")
        self.vary_field = TextField(VARY_SPEC, DEFAULT_VARY)
        self.form.add("vary", self.vary_field, DEFAULT_VARY)
        add_row(unc, "Vary", self.vary_field)
        self.samples_field = self.form.number("samples", SAMPLES_SPEC, DEFAULT_SAMPLES)
        add_row(unc, "Samples N", self.samples_field, SAMPLES_SPEC.tooltip)
        self.seed_field = self.form.number("seed", SEED_SPEC, 0)
        add_row(unc, "Seed", self.seed_field, SEED_SPEC.tooltip)

        run = self.pinned_group("Run")
        self.run_button = self.action_button(
            run, "Run", "Probability of linear instability, worst case and Sobol' indices at "
            "every swept value", self.run)
        self.finish_inputs()
        self.model_changed(self.model_field.value())

    def model_changed(self, model: str) -> None:
        self.sweep.set_model(self.session.model_named(model))
        self.ranges.refresh()

    def check_settings(self, doc: object, where: str, model: str | None = None) -> dict[str, Any]:
        checked = super().check_settings(doc, where, model)
        self.sweep.check_settings(
            checked, self.session.model_named(self.settings_model(checked, model)), where)
        return checked

    # -- computing -----------------------------------------------------------------
    def varied(self, model: GearModel, params: GearParameters) -> list[ParameterDistribution]:
        """The uncertain parameters, checked for ``model`` (marks the field on a problem)."""
        try:
            varied = [parse_vary(item, model, params)
                      for item in split_vary(self.vary_field.value())]
            check_variations(varied, excluded=[self.sweep.name])
        except FieldError:
            raise
        except LageshInputError as exc:
            self.vary_field.set_error(str(exc))
            raise FieldError(str(exc), [self.vary_field]) from None
        return varied

    def request(self) -> tuple[Any, ...]:
        model = self.current_model()
        sweep = self.sweep.axis(model)
        params = self.session.parameters(model, exclude={sweep.name})
        varied = self.varied(model, params)
        samples, seed = int(self.samples_field.value()), int(self.seed_field.value())
        return model, params, sweep, varied, samples, seed

    def swept_parameters(self) -> set[str]:
        return {self.sweep.name}

    def run(self) -> None:
        args = self.collect(self.request)
        if args is None:
            return
        sweep, varied, samples = args[2], args[3], args[4]
        self.start(iter_robust_sweep, *args,
                   label=f"uncertainty sweep, {sweep.n} values × {samples * (len(varied) + 2):,} "
                         "samples",
                   on_done=self.show_result)

    def show_result(self, result: RobustSweep) -> None:
        self.result = result
        self.plot.draw(lambda fig: draw_robust_sweep(fig, result),
                       lambda path: write_robust_csv(path, result))
        p = result.probability
        k = int(p.argmax())
        ranking = ", ".join(f"{s.name} {s.first_order:.3g}" for s in result.sensitivity
                            if s.first_order == s.first_order)  # (NaN: undefined)
        self.summary.setText(
            f"<b>{result.model.title}</b>, {len(result.varied)} uncertain parameter(s), "
            f"{result.n_probability:,} samples per value: {escape(describe_probability(result))}. "
            f"Largest probability <b>{p[k]:.4g}</b> at {result.name} = {result.values[k]:.4g} "
            f"{result.unit}. <b>What drives it</b> (Sobol' first-order index, variance-weighted "
            f"over the sweep): {ranking or 'undefined (the verdict never varies)'}.")
        self.feedback.note(f"uncertainty sweep done: largest probability {p[k]:.3g}")
        self.resultShown.emit(result)
