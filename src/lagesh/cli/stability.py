"""Linear stability commands: map, poles, critical, study.

Each command imports what it computes with when it runs, so that starting
the program (``lagesh --help``, ``lagesh poles``) pays only for what it uses.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from lagesh.analysis.stability.verdict import METHODS
from lagesh.cli.common import (
    add_json,
    add_model,
    add_parameters,
    add_scheduler,
    complex_pairs,
    drive,
    emit_json,
    finite_or_none,
    parameters_from,
    scheduler_of,
)
from lagesh.cli.control import add_envelope_options, check_controller_options
from lagesh.cli.uncertainty import add_vary_options
from lagesh.errors import LageshInputError

DEFAULT_CRITICAL_SWEEP = "V=1:200"
DEFAULT_MODES_SWEEP = "V=1:200:400"
DEFAULT_STUDY = {"x": "e=-0.1:0.4:501", "y": "V=1:200:400", "rows": "k_psi=100000,75000,50000,25000"}


def map_command(args: argparse.Namespace) -> int:
    if args.vary:  # the probability of shimmy over the plane
        from lagesh.cli.uncertainty import probability_map_command

        return probability_map_command(args)
    if args.samples is not None or args.seed is not None:
        raise LageshInputError("--samples and --seed apply to --vary only: add --vary "
                               "NAME=DIST, or drop them")
    check_controller_options(args)
    if args.controller and (args.bistable or args.bistable_lines or args.workers
                            or args.bistable_search):
        raise LageshInputError("--bistable is for the open-loop map: drop it or --controller")
    if args.controller:  # the closed-loop envelope
        from lagesh.cli.control import envelope_map_command

        return envelope_map_command(args)
    from lagesh.analysis.sweep import GridAxis
    from lagesh.app.maps import bistable_region, map_with_boundary
    from lagesh.export import write_map_csv

    params = parameters_from(args)
    x, y = GridAxis.parse(args.x), GridAxis.parse(args.y)
    if not args.bistable and (args.bistable_lines is not None or args.workers is not None
                              or args.bistable_search):
        raise LageshInputError("--bistable-lines, --bistable-search and --workers apply to "
                               "--bistable only: add --bistable, or drop them")
    # The exact boundary (independent of the grid) is cheap: drawn and summarised — where
    # the characteristic polynomial it comes from is trustworthy.
    mapped = drive(map_with_boundary(args.model, params, x, y, args.method,
                                     boundary=bool(args.png or args.json)),
                   f"map of {x.n * y.n:,} points")
    result, boundary, boundary_note = mapped.map, mapped.drawable_boundary, mapped.boundary_problem
    method_note = str(result.extras.get("method_note", ""))
    region = None
    if args.bistable:
        from lagesh.analysis.dynamics.bistable import BISTABLE_LINES

        lines = BISTABLE_LINES if args.bistable_lines is None else args.bistable_lines
        region = drive(bistable_region(result, lines,
                                       workers=2 if args.workers is None else args.workers,
                                       search=args.bistable_search),
                       f"bistable region ({lines} continuations and the fold curves)")
    if args.csv:
        write_map_csv(args.csv, result, None if region is None else region.mask)
    if args.png:
        from lagesh.plotting.figures import new_figure, save_figure
        from lagesh.plotting.maps import draw_boundaries, draw_stability_map

        fig = new_figure(8, 6)
        ax = fig.add_subplot()
        draw_stability_map(ax, result, region)
        if boundary is not None:
            draw_boundaries(ax, boundary)
        save_figure(fig, args.png)
    if args.json:
        emit_json({
            "model": result.model.name, "method": result.method,
            "x": {"name": result.x.name, "min": result.x.lo, "max": result.x.hi, "n": result.x.n},
            "y": {"name": result.y.name, "min": result.y.lo, "max": result.y.hi, "n": result.y.n},
            "n_points": result.n_points, "stable_percent": result.stable_percent,
            "fixed": result.fixed,
            "boundary": None if boundary is None else boundary.summary(),
        } | ({"method_note": method_note} if method_note else {})
          | ({"boundary_note": boundary_note} if boundary_note else {})
          | ({} if region is None else {"bistable": region.summary()}))
    else:
        print(f"{result.model.name} {result.method} map {result.x.text()} × {result.y.text()}: "
              f"{result.stable_percent:.2f} % of {result.n_points} points stable")
        if method_note:
            print(f"  {method_note}")
        exact = result.extras.get("max_real_exact")
        if args.csv and isinstance(exact, np.ndarray):
            print(f"  max_real: exact at the {int(exact.sum()):,} points given eigenvalues; NaN "
                  f"at the {int(exact.size - exact.sum()):,} whose verdict a block bound certified")
        if boundary_note:
            print(f"  {boundary_note}")
        if region is not None:
            closed = sum(c.closed for c in region.curves)
            print(f"  bistable (stable, but a large disturbance shimmies): "
                  f"{region.bistable_percent:.2f} % of the points; {len(region.lines)} "
                  f"continuations along {y.name}, {len(region.curves)} fold curve(s) "
                  f"({closed} closed)")
            for kind, what in (("period-doubling", "period-doubling"), ("torus", "torus")):
                for c in region.curves_of(kind):
                    print(f"  {what} curve of cycles, continued: {c.x.size} points, "
                          f"{x.name} {c.x.min():.6g}–{c.x.max():.6g}, {y.name} "
                          f"{c.y.min():.6g}–{c.y.max():.6g}, period "
                          f"{1e3 * c.period.min():.4g}–{1e3 * c.period.max():.4g} ms; "
                          + ("closed" if c.closed else "ends: " + "; ".join(c.ends)))
            if region.undetermined.any():
                print(f"  not determined (no continuation crossed them): "
                      f"{region.undetermined_percent:.2f} % of the points")
            for ln in region.failed:
                print(f"  no answer at {x.name} = {ln.x:.6g}: {ln.problem}")
    return 0


def poles_command(args: argparse.Namespace) -> int:
    from lagesh.analysis.stability.verdict import point_stability

    ps = point_stability(args.model, parameters_from(args))
    if args.json:
        emit_json({
            "model": ps.model.name, "verdict": ps.verdict, "stable": ps.stable,
            "decided_by": "eigenvalues", "routh_stable": ps.routh_stable,
            "routh_reason": ps.routh_note,
            "max_real": ps.max_real, "poles": complex_pairs(ps.poles),
            "pole_error_bounds": [finite_or_none(float(x)) for x in ps.errors]
            if ps.errors is not None else None,
            "shimmy_frequency_hz": finite_or_none(ps.shimmy_frequency),
            "damping_ratio": finite_or_none(ps.damping_ratio),
            "modes": [m.as_dict() for m in ps.modes],
            "states": list(ps.equilibrium), "equilibrium": ps.equilibrium,
        })
    else:
        print(f"{ps.model.name}: {ps.describe_verdict()} (largest real part {ps.max_real:+.6g} 1/s); "
              f"{ps.describe_modes()}")
        if ps.routh_note:
            print(f"Routh–Hurwitz not used here: {ps.routh_note}")
        if any(ps.equilibrium.values()):
            print("equilibrium: " + ", ".join(f"{s} = {v:.6g}" for s, v in ps.equilibrium.items()))
        print("modes (least damped first):")
        for m in ps.modes:
            print(f"  {m.pole.real:+.6g} {'±' if m.oscillatory else '+'}{abs(m.pole.imag):.6g}j"
                  f"  {m.describe()}")
    return 0


def _value(x: float) -> str:
    return f"{x:.9g}"


def critical_command(args: argparse.Namespace) -> int:
    from lagesh.analysis.stability.critical import critical_values, describe_unstable_intervals
    from lagesh.analysis.sweep import parse_range

    name, lo, hi = parse_range(args.sweep, args.model)
    result = critical_values(args.model, parameters_from(args), name, lo, hi)
    if args.json:
        emit_json(result.as_dict() | {"summary": describe_unstable_intervals(result)})
        return 0
    unit = result.unit
    print(f"{result.model.title}, {name} from {lo:g} to {hi:g} {unit}: "
          + describe_unstable_intervals(result))
    for c in result.crossings + result.mode_crossings:
        freq = f"{c.frequency_hz:7.3f} Hz" if c.kind == "hopf" else "   (real root)"
        print(f"  {name} = {_value(c.value):>12} {unit}  {c.kind:<10}  {c.direction:<13}  {freq}")
    if result.method == "sampled":
        print(_sampled_note(result))
    return 0


def _sampled_note(result) -> str:
    """What a sampled crossing search (a CriticalValues) may miss, and why it was not exact."""
    r, unit = result.resolution, result.unit
    return (f"  sampled search ({result.note}): eigenvalues every {r:.3g} {unit}, crossings "
            f"refined by bisection to 1e-13 of the range; a stable or unstable stretch "
            f"shorter than {r:.3g} {unit} may be missed")


def modes_command(args: argparse.Namespace) -> int:
    from lagesh.analysis.stability.critical import describe_unstable_intervals
    from lagesh.analysis.stability.mode_tracks import describe_structure, mode_tracks
    from lagesh.analysis.sweep import GridAxis
    from lagesh.export import write_modes_csv

    sweep = GridAxis.parse(args.sweep)
    result = mode_tracks(args.model, parameters_from(args), sweep.name, sweep.values)
    summary = describe_unstable_intervals(result.critical)
    if args.csv:
        write_modes_csv(args.csv, result)
    if args.png:
        from lagesh.plotting.figures import new_figure, save_figure
        from lagesh.plotting.modes import MODE_SWEEP_SIZE, draw_mode_sweep

        fig = new_figure(*MODE_SWEEP_SIZE)
        draw_mode_sweep(fig, result)
        save_figure(fig, args.png)
    if args.json:
        emit_json(result.as_dict() | {"summary": summary})
        return 0
    name, unit = result.name, result.unit
    print(f"{result.model.title}, {name} from {sweep.lo:g} to {sweep.hi:g} {unit} "
          f"({sweep.n} values): {describe_structure(result)}")
    rows = []
    for t in result.tracks:
        if t.kind == "real":
            re = t.real[t.exists]
            rows.append((t.name, "real pole", f"real part {re.min():.4g} to {re.max():.4g} 1/s"))
            continue
        k = t.least_damped()
        f = t.frequency_hz[t.oscillatory]
        rows.append((t.name, f"{f.min():.2f}–{f.max():.2f}" + (" and real" if t.kind == "mixed"
                                                              else ""),
                     f"{t.damping_ratio[k]:+.4f} at {name} = {result.values[k]:.4g} {unit}"))
    w1 = max(len(r[0]) for r in [("mode",), *rows]) + 2
    w2 = max(len(r[1]) for r in [("", "frequency (Hz)"), *rows]) + 2
    print(f"  {'mode':<{w1}}{'frequency (Hz)':<{w2}}least damping ratio")
    for mode, freq, damping in rows:
        print(f"  {mode:<{w1}}{freq:<{w2}}{damping}")
    print(summary)
    for c in result.changes:
        freq = f"{c.frequency_hz:7.3f} Hz" if c.kind == "hopf" else "   (real root)"
        print(f"  {name} = {_value(c.value):>12} {unit}  {c.kind:<10}  {c.direction:<13}  {freq}"
              f"  {c.mode or '(no mode found)'}")
    if result.ambiguous:
        shown = ", ".join(f"{x:.6g}" for x in result.ambiguous[:5])
        more = f", … ({len(result.ambiguous)} in all)" if len(result.ambiguous) > 5 else ""
        print(f"  tracking ambiguous (two modes too close to tell apart) at {name} = "
              f"{shown}{more} {unit}")
    if result.critical.method == "sampled":
        print(_sampled_note(result.critical))
    if np.any(result.unanalysable):
        print(f"  no equilibrium (not analysed) at {int(np.sum(result.unanalysable))} of "
              f"{sweep.n} values")
    return 0


def study_command(args: argparse.Namespace) -> int:
    from lagesh.analysis.stability.study import StudyAxis, iter_parameter_study, study_table
    from lagesh.analysis.sweep import GridAxis
    from lagesh.export import write_table

    x, y = GridAxis.parse(args.x), GridAxis.parse(args.y)
    rows = StudyAxis.parse(args.rows)
    cols = StudyAxis.parse(args.cols) if args.cols else None
    result = drive(iter_parameter_study(args.model, parameters_from(args), x, y, rows, cols,
                                        args.method, scheduler_of(args)), "study")
    if args.csv:
        header, columns = study_table(result)
        write_table(args.csv, header, columns)
    if args.png:
        from lagesh.plotting.figures import new_figure, save_figure
        from lagesh.plotting.maps import draw_study, study_figure_size

        fig = new_figure(*study_figure_size(result))
        draw_study(fig, result)
        save_figure(fig, args.png)
    if args.json:
        emit_json(result.as_dict())
        return 0
    share, change = result.stable_percent, result.row_change_percent
    print(f"{result.model.name} {result.method} study over {x.text()} × {y.text()}: stable share (%), "
          "change from the row above in brackets")
    if result.method_note:
        print(f"  {result.method_note}")
    head = f"{rows.name} ({result.row_unit})"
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


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("map", help="stability map over two parameters",
                       description="Stability map of a model over a grid of two parameters.")
    add_model(p)
    p.add_argument("--x", required=True, metavar="NAME=MIN:MAX:N", help="x axis, e.g. e=-0.1:0.4:501")
    p.add_argument("--y", required=True, metavar="NAME=MIN:MAX:N", help="y axis, e.g. V=1:200:400")
    p.add_argument("--method", choices=METHODS, default=None,
                   help="eigen (eigenvalues of A) or routh (Routh–Hurwitz, only where it is "
                        "trustworthy for the model); default: routh where trustworthy, eigen "
                        "otherwise")
    add_parameters(p)
    p.add_argument("--csv", metavar="FILE", help="write every grid point to CSV")
    p.add_argument("--png", metavar="FILE", help="save the map figure (.png, .svg or .pdf)")
    add_json(p)
    p.add_argument("--bistable", action="store_true",
                   help="also find where a stable cycle coexists with the stable equilibrium "
                        "(a large disturbance shimmies): a limit-cycle continuation along y at "
                        "each of --bistable-lines values of x, drawn in a third colour")
    from lagesh.analysis.dynamics import bistable_settings as bi  # light: the defaults only

    p.add_argument("--bistable-lines", type=int, metavar="N",
                   help=f"continuations of --bistable (default {bi.BISTABLE_LINES}; "
                        f"{bi.MIN_BISTABLE_LINES} to {bi.MAX_BISTABLE_LINES})")
    p.add_argument("--bistable-search", action="store_true",
                   help="each continuation of --bistable also simulates from large "
                        "disturbances (as continuation's search), so the folds of an isola — a "
                        "family of cycles not born at a Hopf point — are traced too: where it "
                        "is born. Costs a batch of simulations per line")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes of --bistable (default 2)")
    add_envelope_options(p)
    add_vary_options(p, for_map=True)
    p.set_defaults(func=map_command)

    p = sub.add_parser("poles", help="eigenvalues and stability of one operating point")
    add_model(p)
    add_parameters(p)
    add_json(p)
    p.set_defaults(func=poles_command)

    p = sub.add_parser(
        "critical", help="every stability change of one swept parameter, located exactly",
        description="Critical values of one parameter: where the gear starts or stops shimmying "
                    "(Hopf) or diverging. The range is searched decade by decade: each crossing "
                    "a root of a polynomial eigenvalue problem on the scaled parameter, confirmed "
                    "and located to 1e-6 relative or better on the eigenvalues (a sampled search, "
                    "with its resolution stated, where the model is not polynomial in the "
                    "parameter or too large); a range double precision cannot analyse is refused "
                    "with the range that can be.")
    add_model(p)
    p.add_argument("--sweep", default=DEFAULT_CRITICAL_SWEEP, metavar="NAME=MIN:MAX",
                   help=f"swept parameter and range (default {DEFAULT_CRITICAL_SWEEP})")
    add_parameters(p)
    add_json(p)
    p.set_defaults(func=critical_command)

    p = sub.add_parser(
        "modes", help="every mode against a swept parameter: damping, frequency, root locus",
        description="Every mode of the gear (yaw, lateral, tyre, ...) followed as a continuous "
                    "curve over the swept values — damping ratio, frequency and real part at "
                    "each value (the V–g plot) — with the exact stability changes and the mode "
                    "that crosses at each.")
    add_model(p)
    p.add_argument("--sweep", default=DEFAULT_MODES_SWEEP, metavar="NAME=MIN:MAX:N",
                   help=f"swept parameter, range and values (default {DEFAULT_MODES_SWEEP})")
    add_parameters(p)
    p.add_argument("--csv", metavar="FILE", help="write one line per value, columns per mode")
    p.add_argument("--png", metavar="FILE", help="save damping, frequency and root locus "
                                                 "(.png, .svg or .pdf)")
    add_json(p)
    p.set_defaults(func=modes_command)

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
    add_scheduler(p)
    p.add_argument("--method", choices=METHODS, default=None,
                   help="eigen or routh (routh only where trustworthy; default: routh where "
                        "trustworthy, eigen otherwise)")
    add_parameters(p)
    p.add_argument("--csv", metavar="FILE", help="write the table (one line per map) to CSV")
    p.add_argument("--png", metavar="FILE", help="save the grid of small maps (.png, .svg, .pdf)")
    add_json(p)
    p.set_defaults(func=study_command)
