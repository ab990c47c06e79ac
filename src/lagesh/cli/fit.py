"""``lagesh fit``: estimate chosen parameters of a model from test records and modal points.

The work is :mod:`lagesh.app.fit`'s (the Test data tab calls the same); this
module parses the shell's options — above all ``--record FILE --at NAME=VALUE
...``, where each ``--at`` belongs to the ``--record`` before it — and prints.
The core is imported when the command runs, so that ``lagesh --help`` stays fast.
"""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING, Any

from lagesh.cli.common import add_json, add_model, add_parameters, drive, emit_json, parameters_from
from lagesh.errors import LageshInputError

if TYPE_CHECKING:  # annotations only
    from lagesh.analysis.fit.estimate import FitResult
    from lagesh.app.fit import FittedModes

LOSSES = ("linear", "soft_l1", "huber", "cauchy")  # lagesh.analysis.fit.estimate.LOSSES (not imported at start-up)
DEFAULT_STARTS = 4

RECORD_HELP = (
    "a test run: CSV with a header row t,<state>,... (e.g. t,psi), SI units (s, rad, m), any "
    "sample rate (repeatable, one per run). Its operating point is given by the --at options "
    "that follow it, up to the next --record: --record a.csv --at V=30 --record b.csv --at V=60 "
    "--at Fz=60000")


class RecordAction(argparse.Action):
    """``--record FILE``: start a new record (its --at options follow)."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        records = list(getattr(namespace, self.dest, None) or [])
        records.append((str(values), []))
        setattr(namespace, self.dest, records)


class AtAction(argparse.Action):
    """``--at NAME=VALUE``: an operating-point value of the latest ``--record``."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        records = list(getattr(namespace, "records", None) or [])
        if not records:
            parser.error(f"--at {values} comes before any --record; give --record FILE first, "
                         "then the --at options of that run")
        path, at = records[-1]
        records[-1] = (path, [*at, str(values)])
        namespace.records = records


def _record_inputs(args: argparse.Namespace) -> list[Any]:
    from lagesh.app.fit import RecordInput, parse_at

    out = []
    for path, texts in args.records:
        at: dict[str, float] = {}
        for text in texts:
            name, value = parse_at(text, args.model)
            if name in at:
                raise LageshInputError(f"--record {path}: --at {name} is given twice; give each "
                                       "operating-point value once per record")
            at[name] = value
        out.append(RecordInput(path, at))
    return out


def fit_command(args: argparse.Namespace) -> int:
    from lagesh.analysis.fit.estimate import iter_fit
    from lagesh.app.fit import (
        check_save_project,
        fit_request,
        fitted_columns,
        fitted_modes,
        parse_bounds,
        parse_free,
        save_fit_project,
        write_residuals_csv,
    )

    model = args.model
    if args.save_project:
        check_save_project(args.save_project, model)
    params = parameters_from(args)
    free = parse_free(args.free, model)
    bounds: dict[str, tuple[float, float]] = {}
    for text in args.bounds:
        name, rng = parse_bounds(text, model)
        if name in bounds:
            raise LageshInputError(f"--bounds {name} is given twice; give each once")
        bounds[name] = rng
    if args.starts < 0:
        raise LageshInputError(f"--starts {args.starts}; allowed: an integer ≥ 0")
    req = fit_request(model, params, _record_inputs(args), free, modal=args.modal,
                      bounds=bounds, starts=args.starts, loss=args.loss, seed=args.seed)
    samples = sum(r.samples for r in req.records)
    result = drive(iter_fit(req), f"fit of {len(free)} parameters to {samples:,} samples")
    modes = fitted_modes(result) if req.modal else None
    if args.csv:
        write_residuals_csv(args.csv, result, modes)
    if args.png:
        from lagesh.plotting.figures import new_figure, save_figure
        from lagesh.plotting.fit import draw_fit, fit_figure_size

        fig = new_figure(*fit_figure_size(result))
        fitted = {r.name: fitted_columns(result, r) for r in req.records}
        draw_fit(fig, result, fitted, modes.sweep if modes else None,
                 [m.track for m in modes.matches] if modes else ())
        save_figure(fig, args.png)
    if args.save_project:
        save_fit_project(result, args.save_project)
    if args.json:
        doc = result.document()
        doc.setdefault("model", model.name)
        doc.setdefault("free", list(free))
        if modes is not None:
            doc.setdefault("modal_matches", [
                {"V": m.point.V, "mode": m.track, "measured_frequency_hz": m.point.frequency_hz,
                 "fitted_frequency_hz": _finite(m.frequency_hz),
                 "measured_damping_ratio": m.point.damping_ratio,
                 "fitted_damping_ratio": _finite(m.damping_ratio)} for m in modes.matches])
        emit_json(doc)
        return 0
    _print_result(result, modes)
    if args.save_project:
        print(f"fitted values saved in {args.save_project}")
    return 0


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _num(x: float, digits: int = 5) -> str:
    return f"{x:.{digits}g}" if math.isfinite(x) else "n/a"


def _print_result(result: FitResult, modes: FittedModes | None) -> None:
    from lagesh.plotting.fit import state_unit

    req = result.request
    m = req.model
    samples = sum(r.samples for r in req.records)
    data = [(f"{len(req.records)} record{'s' if len(req.records) != 1 else ''} "
            f"({samples:,} samples)")] if req.records else []
    if req.modal:
        data.append(f"{len(req.modal)} modal point{'s' if len(req.modal) != 1 else ''}")
    state = "converged" if result.converged else "NOT converged"
    print(f"{m.title}: fit of {', '.join(req.free)} to {' and '.join(data)} — {state}"
          + (f" ({result.message})" if result.message else ""))
    rows = []
    for name, e in result.parameters.items():
        unit = m.spec(name).unit
        lo, hi = e.ci95
        interval = (f"[{_num(lo, 6)}, {_num(hi, 6)}]" if math.isfinite(lo) and math.isfinite(hi)
                    else "none")
        rows.append((name, _num(e.value, 6), _num(e.std_error, 3), interval, e.interval, unit))
    head = ("parameter", "value", "std error", "95 % interval", "interval", "unit")
    widths = [max(len(h), *(len(r[j]) for r in rows)) for j, h in enumerate(head)]
    print("  " + "  ".join(f"{h:<{w}}" for h, w in zip(head, widths)).rstrip())
    for r in rows:
        print("  " + "  ".join(f"{c:<{w}}" for c, w in zip(r, widths)).rstrip())
    print("identifiability:")
    for name, (ok, reason) in result.identifiable.items():
        print(f"  {name}: {'identifiable' if ok else 'NOT identifiable'}"
              + (f" — {reason}" if reason else ""))
    for combo in result.unidentified:
        print(f"  not determined by these data: {combo}")
    print("residual rms:")
    for rec in req.records:
        keys = [(rec.name, next(iter(rec.columns)))] if len(rec.columns) == 1 else \
            [(f"{rec.name}:{c}", c) for c in rec.columns]
        for key, column in keys:
            unit = state_unit(column)
            rms = result.residual_rms.get(key, math.nan)
            noise = result.noise.get(key, math.nan)
            print(f"  {key} ({_at(rec.at, m)}): {_num(rms, 4)} {unit}".rstrip()
                  + f" (noise σ estimated {_num(noise, 3)} {unit})".replace(" )", ")"))
    for key, unit in (("modal:frequency_hz", "Hz"), ("modal:damping_ratio", "")):
        if key in result.residual_rms:
            print(f"  {key}: {_num(result.residual_rms[key], 4)} {unit}".rstrip()
                  + f" (noise σ estimated {_num(result.noise.get(key, math.nan), 3)} {unit})"
                  .replace(" )", ")"))
    if modes is not None:
        print("modal points against the fitted modes:")
        for match in modes.matches:
            p = match.point
            print(f"  V = {p.V:g} m/s: measured {p.frequency_hz:.4g} Hz, ζ = "
                  f"{p.damping_ratio:.4g}; fitted {match.track or 'no mode'} "
                  f"{_num(match.frequency_hz, 4)} Hz, ζ = {_num(match.damping_ratio, 4)}")


def _at(at: dict[str, float], model: Any) -> str:
    return ", ".join(f"{k} = {v:g} {model.spec(k).unit}".rstrip() for k, v in at.items())


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "fit", help="estimate parameters from test records and modal points",
        description="Estimate the --free parameters of a model from measured time histories "
                    "(--record, each at its operating point --at) and modal points (--modal), "
                    "by weighted nonlinear least squares with exact sensitivities, several "
                    "starts inside the bounds and the noise level estimated from the "
                    "residuals. Prints each estimate with its standard error and 95 % "
                    "interval (linearised, or profile likelihood where that is unreliable), "
                    "which parameters the data cannot determine, and the residuals. The "
                    "initial state of each record is estimated with the parameters. "
                    "Order matters: each --at belongs to the --record before it.")
    add_model(p)
    p.add_argument("--record", dest="records", action=RecordAction, default=[],
                   metavar="FILE", help=RECORD_HELP)
    p.add_argument("--at", action=AtAction, metavar="NAME=VALUE",
                   help="an operating-point value of the --record before it (repeatable), "
                        "e.g. --at V=30 --at Fz=60000; the other parameters are the fixed ones")
    p.add_argument("--modal", metavar="FILE",
                   help="measured modes: CSV with columns V,frequency_hz,damping_ratio and an "
                        "optional mode (e.g. yaw), matched to the fitted model's modes along V "
                        "(by name, else the nearest frequency)")
    p.add_argument("--free", action="append", required=True, metavar="NAME,NAME,...",
                   help="the parameters to estimate, e.g. --free k_psi,c_psi,sigma; the others "
                        "stay at the model's values, the project's (--params) or --set")
    p.add_argument("--bounds", action="append", default=[], metavar="NAME=LO:HI",
                   help="search bounds of a free parameter (repeatable), e.g. --bounds "
                        "c_psi=1:500; default: a range around its value within what it allows")
    add_parameters(p)
    p.add_argument("--starts", type=int, default=DEFAULT_STARTS, metavar="N",
                   help=f"extra starting points inside the bounds (a Sobol' set, --seed), tried "
                        f"when the fit from the given values is doubtful: not converged, or "
                        f"residuals above the records' own noise (default {DEFAULT_STARTS})")
    p.add_argument("--loss", choices=LOSSES, default="linear",
                   help="least-squares loss: linear (default), or soft_l1, huber, cauchy, which "
                        "weigh outliers less")
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="seed of the starting points (default 0)")
    p.add_argument("--csv", metavar="FILE",
                   help="write the residuals: record,signal,t,V,measured,fitted,residual")
    p.add_argument("--png", metavar="FILE",
                   help="save measured against fitted per record and the modal points on the "
                        "fitted modes (.png, .svg or .pdf)")
    p.add_argument("--save-project", metavar="FILE",
                   help="write the fitted model's parameters into this project file (an "
                        "existing project of the same model keeps its other settings)")
    add_json(p)
    p.set_defaults(func=fit_command)

