"""Beyond the thesis: critical, study and bifurcation commands."""

from __future__ import annotations

import argparse
import math

from lagesh.analysis.critical import critical_values, describe_unstable_intervals, parse_range
from lagesh.analysis.limit_cycle import SettleRule, bifurcation
from lagesh.analysis.maps import GridAxis
from lagesh.analysis.stability import METHODS
from lagesh.analysis.study import StudyAxis, parameter_study, study_table
from lagesh.cli.common import add_json, add_model, add_parameters, emit_json, parameters_from
from lagesh.export import write_bifurcation_csv, write_table
from lagesh.models import MODEL_TITLES, SPECS
from lagesh.plotting import new_figure, save_figure
from lagesh.plotting.beyond import draw_bifurcation, draw_study, study_figure_size

DEFAULT_CRITICAL_SWEEP = "V=1:200"
DEFAULT_BIFURCATION_SWEEP = "V=1:200:50"
DEFAULT_STUDY = {"x": "e=-0.1:0.4:501", "y": "V=1:200:400", "rows": "k_psi=100000,75000,50000,25000"}


def _value(x: float) -> str:
    return f"{x:.9g}"


def critical_command(args: argparse.Namespace) -> int:
    name, lo, hi = parse_range(args.sweep)
    result = critical_values(args.model, parameters_from(args), name, lo, hi)
    if args.json:
        emit_json(result.as_dict() | {"summary": describe_unstable_intervals(result)})
        return 0
    unit = result.unit
    print(f"{MODEL_TITLES[result.model]}, {name} from {lo:g} to {hi:g} {unit}: "
          + describe_unstable_intervals(result))
    for c in result.crossings + result.mode_crossings:
        freq = f"{c.frequency_hz:7.3f} Hz" if c.kind == "hopf" else "   (real root)"
        print(f"  {name} = {_value(c.value):>12} {unit}  {c.kind:<10}  {c.direction:<13}  {freq}")
    return 0


def _study_axes(args: argparse.Namespace) -> tuple[GridAxis, GridAxis, StudyAxis, StudyAxis | None]:
    return (GridAxis.parse(args.x), GridAxis.parse(args.y), StudyAxis.parse(args.rows),
            StudyAxis.parse(args.cols) if args.cols else None)


def study_command(args: argparse.Namespace) -> int:
    x, y, rows, cols = _study_axes(args)
    result = parameter_study(args.model, parameters_from(args), x, y, rows, cols, args.method)
    if args.csv:
        header, columns = study_table(result)
        write_table(args.csv, header, columns)
    if args.png:
        fig = new_figure(*study_figure_size(result))
        draw_study(fig, result)
        save_figure(fig, args.png)
    if args.json:
        emit_json(result.as_dict())
        return 0
    share, change = result.stable_percent, result.row_change_percent
    print(f"{result.model} {result.method} study over {x.text()} × {y.text()}: stable share (%), "
          "change from the row above in brackets")
    head = f"{rows.name} ({rows.unit})"
    labels = [f"{cols.name} = {v:g}" for v in cols.values] if cols else ["stable %"]
    width = max(18, *(len(s) + 2 for s in labels))
    print(f"  {head:<22}" + "".join(f"{s:>{width}}" for s in labels))
    for i, rv in enumerate(rows.values):
        cells = []
        for j in range(share.shape[1]):
            cell = f"{share[i, j]:.2f}"
            if i > 0 and math.isfinite(change[i - 1, j]):
                cell += f" ({change[i - 1, j]:+.1f} %)"
            cells.append(f"{cell:>{width}}")
        print(f"  {rv:<22g}" + "".join(cells))
    return 0


def bifurcation_command(args: argparse.Namespace) -> int:
    sweep = GridAxis.parse(args.sweep)
    rule = SettleRule(psi0=args.psi0, t_max=args.t_max, tolerance=args.tolerance)
    result = bifurcation(args.model, parameters_from(args), sweep, rule, workers=args.workers)
    if args.csv:
        write_bifurcation_csv(args.csv, result)
    if args.png:
        fig = new_figure(9, 5.5)
        draw_bifurcation(fig.add_subplot(), result)
        save_figure(fig, args.png)
    if args.json:
        emit_json(result.as_dict())
        return 0
    unit = SPECS[sweep.name].unit
    counts = ", ".join(f"{n} {k}" for k, n in result.counts().items() if n)
    print(f"{MODEL_TITLES[result.model]}, nonlinear tyre, {sweep.text()} from psi0 = "
          f"{rule.psi0:g} rad: {counts}")
    print("  linear model: " + describe_unstable_intervals(result.critical))
    print(f"  {sweep.name + ' (' + unit + ')':>14}  {'status':<12} {'amplitude (rad)':>16} "
          f"{'freq (Hz)':>10} {'run (s)':>8}")
    for v, p in zip(result.values, result.points):
        amp = "" if math.isnan(p.amplitude) else f"{p.amplitude:.5f}"
        if p.status == "not settled":
            amp = f"(last {p.last_amplitude:.5f})"
        freq = "" if math.isnan(p.frequency_hz) else f"{p.frequency_hz:.2f}"
        print(f"  {v:>14.6g}  {p.status:<12} {amp:>16} {freq:>10} {p.t_run:>8g}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "critical", help="every stability change of one swept parameter, located exactly",
        description="Critical values of one parameter: where the gear starts or stops shimmying "
                    "(Hopf) or diverging, each located to 1e-6 relative or better on the exact "
                    "characteristic-polynomial criterion.")
    add_model(p)
    p.add_argument("--sweep", default=DEFAULT_CRITICAL_SWEEP, metavar="NAME=MIN:MAX",
                   help=f"swept parameter and range (default {DEFAULT_CRITICAL_SWEEP})")
    add_parameters(p)
    add_json(p)
    p.set_defaults(func=critical_command)

    p = sub.add_parser(
        "study", help="stable share of a plane for each row (and column) parameter value",
        description="Parameter study: one stability map of the x–y plane per combination of "
                    "row and column values; prints the stable-share table.")
    add_model(p)
    p.add_argument("--x", default=DEFAULT_STUDY["x"], metavar="NAME=MIN:MAX:N",
                   help=f"x axis of every map (default {DEFAULT_STUDY['x']})")
    p.add_argument("--y", default=DEFAULT_STUDY["y"], metavar="NAME=MIN:MAX:N",
                   help=f"y axis of every map (default {DEFAULT_STUDY['y']})")
    p.add_argument("--rows", default=DEFAULT_STUDY["rows"], metavar="NAME=V1,V2,...",
                   help=f"row parameter and values (default {DEFAULT_STUDY['rows']})")
    p.add_argument("--cols", metavar="NAME=V1,V2,...",
                   help="column parameter and values (default: one column, the fixed values)")
    p.add_argument("--method", choices=METHODS, default="routh",
                   help="eigen or routh (default routh)")
    add_parameters(p)
    p.add_argument("--csv", metavar="FILE", help="write the table (one line per map) to CSV")
    p.add_argument("--png", metavar="FILE", help="save the grid of small maps (.png, .svg, .pdf)")
    add_json(p)
    p.set_defaults(func=study_command)

    p = sub.add_parser(
        "bifurcation", help="nonlinear limit-cycle amplitude of ψ against a swept parameter",
        description="Bifurcation diagram by simulation: at each sweep value the nonlinear model "
                    "runs until its ψ amplitude settles (limit cycle), decays, or t-max passes "
                    "(reported as not settled). Points run in parallel.")
    add_model(p)
    p.add_argument("--sweep", default=DEFAULT_BIFURCATION_SWEEP, metavar="NAME=MIN:MAX:N",
                   help=f"swept parameter, range and points (default {DEFAULT_BIFURCATION_SWEEP})")
    defaults = SettleRule()
    p.add_argument("--psi0", type=float, default=defaults.psi0, metavar="RAD",
                   help=f"initial yaw angle of every run in rad (default {defaults.psi0:g})")
    p.add_argument("--t-max", type=float, default=defaults.t_max, metavar="S",
                   help=f"longest run per point in s (default {defaults.t_max:g})")
    p.add_argument("--tolerance", type=float, default=defaults.tolerance, metavar="REL",
                   help=f"relative amplitude change that counts as settled "
                        f"(default {defaults.tolerance:g})")
    p.add_argument("--workers", type=int, default=2, metavar="N",
                   help="parallel worker processes (default 2; 1 runs in this process)")
    add_parameters(p)
    p.add_argument("--csv", metavar="FILE", help="write one line per sweep point to CSV")
    p.add_argument("--png", metavar="FILE", help="save the bifurcation diagram")
    add_json(p)
    p.set_defaults(func=bifurcation_command)
