"""``lagesh describing``: limit cycles predicted by describing functions along a sweep;
``lagesh describing-map``: the same over a plane of two parameters."""

from __future__ import annotations

import argparse
import csv

import numpy as np

from lagesh.cli.common import (
    add_json,
    add_model,
    add_parameters,
    add_scheduler,
    drive,
    emit_json,
    parameters_from,
    save_plane_png,
    scheduler_of,
)
from lagesh.errors import LageshInputError

DEFAULT_SWEEP = "V=1:200:80"
DEFAULT_AMPLITUDES = "0.0001:0.3:80"
#: describing_map.MAX_DESCRIBING_MAP_POINTS (for the help text; the core enforces it).
MAX_DESCRIBING_MAP_POINTS = 250_000


def parse_amplitudes(text: str) -> tuple[float, float, int]:
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise LageshInputError(f"--amplitudes {text!r} is not LO:HI:N (e.g. 0.0001:0.3:80)"
                               ) from None
    return lo, hi, n


def describing_command(args: argparse.Namespace) -> int:
    from lagesh.analysis.dynamics.describing_sweep import DescribingSettings, iter_describing
    from lagesh.analysis.sweep import GridAxis, check_axis

    model = args.model
    sweep = GridAxis.parse(args.sweep)
    check_axis(model, sweep)
    if sweep.n > 2000:
        raise LageshInputError(f"--sweep has {sweep.n} points; allowed: at most 2000")
    lo, hi, n = parse_amplitudes(args.amplitudes)
    settings = DescribingSettings(amplitude_lo=lo, amplitude_hi=hi, amplitudes=n,
                                  samples=args.samples)
    params = parameters_from(args)
    result = drive(iter_describing(model, params, sweep.name, sweep.values, settings),
                   f"describing function, {sweep.n} × {n} amplitudes")
    unit = model.spec(sweep.name).unit
    comparison = continuation = None
    if args.compare_continuation:
        from lagesh.analysis.dynamics.continuation import ContinuationSettings, iter_continuation
        from lagesh.analysis.dynamics.describing_compare import compare

        continuation = drive(iter_continuation(model, params, sweep.name, sweep.lo, sweep.hi,
                                               ContinuationSettings(), None), "continuation")
        comparison = compare(model, params, result, continuation, settings)
    if args.csv:
        from lagesh.project import atomic_text_file

        with atomic_text_file(args.csv) as fh:
            w = csv.writer(fh)
            w.writerow([sweep.name, "linear_real", "amplitude_rad", "frequency_hz", "stable"])
            for p in result.points:
                for c in p.cycles or [None]:
                    w.writerow([p.value, p.linear_real] + (
                        [c.amplitude, c.frequency_hz, int(c.stable)] if c else ["", "", ""]))
    if args.png:
        from lagesh.plotting.describing import draw_describing
        from lagesh.plotting.figures import new_figure, save_figure

        fig = new_figure(9, 6)
        draw_describing(fig.add_subplot(), result, continuation,
                        "" if comparison is None else _short(comparison, sweep.name, unit))
        save_figure(fig, args.png)
    if args.json:
        out = result.as_dict()
        if comparison is not None:
            out["comparison"] = comparison.as_dict()
        emit_json(out)
        return 0
    s = settings
    print(f"{model.title}, {sweep.text()}: limit cycles by describing function (one harmonic, "
          f"{s.samples} samples/period, ψ amplitudes {s.amplitude_lo:g}–{s.amplitude_hi:g} rad "
          f"at {s.amplitudes} points, residual ≤ {s.residual_tolerance:g}; {result.seconds:.1f} s)")
    for h in result.hopf:
        print(f"  linear critical Re λ = 0 (Hopf) at {sweep.name} = {h:.6g} {unit}")
    for v, a in result.folds():
        print(f"  fold of the predicted cycles at {sweep.name} = {v:.6g} {unit}, amplitude "
              f"{a:.4g} rad (where the peak of Re λ over amplitude is 0)")
    if result.unconverged:
        print(f"  not converged at {result.unconverged} of {result.eigenvalues.size} sweep × "
              "amplitude points (left out)")
    print(f"  {sweep.name + ' (' + unit + ')':>14}  {'amplitude (rad)':>15} {'freq (Hz)':>10}  "
          "cycle")
    for p in result.points:
        if not p.cycles:
            print(f"  {p.value:>14.6g}  {p.none_reason}")
        for k, c in enumerate(p.cycles):
            value = f"{p.value:>14.6g}" if k == 0 else " " * 14
            print(f"  {value}  {c.amplitude:>15.5f} {c.frequency_hz:>10.2f}  "
                  f"{'stable' if c.stable else 'unstable'}")
    if comparison is not None:
        print("  against continuation: " + comparison.text(sweep.name, unit))
    return 0


def describing_map_command(args: argparse.Namespace) -> int:
    from lagesh.analysis.dynamics.describing_map import (
        check_describing_map_request,
        iter_describing_map,
    )
    from lagesh.analysis.dynamics.describing_sweep import DescribingSettings
    from lagesh.analysis.sweep import GridAxis, check_axis

    model = args.model
    x, y = GridAxis.parse(args.x), GridAxis.parse(args.y)
    check_describing_map_request(x, y)
    check_axis(model, x)
    check_axis(model, y)
    lo, hi, n = parse_amplitudes(args.amplitudes)
    settings = DescribingSettings(amplitude_lo=lo, amplitude_hi=hi, amplitudes=n,
                                  samples=args.samples)
    params = parameters_from(args)
    result = drive(iter_describing_map(model, params, x, y, settings, args.workers,
                                       scheduler_of(args)),
                   f"describing-function map, {x.n * y.n:,} points × {n} amplitudes")
    if args.csv:
        _write_map_csv(args.csv, result)
    if args.png:
        from lagesh.plotting.describing import draw_describing_map

        save_plane_png(args.png, draw_describing_map, result, model, params, x, y)
    if args.json:
        emit_json(result.as_dict())
        return 0
    s = settings
    counts = result.counts_text()
    print(f"{model.title}, {x.text()} × {y.text()}: limit cycles by describing function "
          f"(one harmonic, {s.samples} samples/period, ψ amplitudes {s.amplitude_lo:g}–"
          f"{s.amplitude_hi:g} rad at {s.amplitudes} points; {result.n_points:,} points, "
          f"{result.seconds:.1f} s)")
    print(f"  {counts}")
    rng = result.amplitude_range()
    if rng is None:
        print("  no stable cycle predicted on the plane")
    else:
        f = result.frequency_hz[np.isfinite(result.amplitude)]
        print(f"  largest stable predicted amplitude of ψ: {rng[0]:.4g} to {rng[1]:.4g} rad, "
              f"{f.min():.2f} to {f.max():.2f} Hz")
    lin = result.linear_stable
    print(f"  linear model ({result.linear_method}) unstable at "
          f"{100 * np.count_nonzero(~lin) / lin.size:.2f} % of the points")
    b = result.bistable
    if b.any():
        ux, uy = model.spec(x.name).unit, model.spec(y.name).unit
        rows, cols = np.nonzero(b)
        print(f"  bistable (equilibrium stable, a stable cycle predicted: a large disturbance "
              f"shimmies): {int(b.sum()):,} points within {x.name} {x.values[cols].min():.6g}–"
              f"{x.values[cols].max():.6g} {ux}, {y.name} {y.values[rows].min():.6g}–"
              f"{y.values[rows].max():.6g} {uy}")
    else:
        print("  bistable: nowhere on the plane (no stable predicted cycle beside a stable "
              "equilibrium)")
    if result.unconverged:
        print(f"  not converged at {result.unconverged:,} grid × amplitude points (left out; "
              f"{result.partial:,} grid points affected)")
    return 0


def _write_map_csv(path: str, result) -> None:  # type: ignore[no-untyped-def]
    from lagesh.project import atomic_text_file

    with atomic_text_file(path) as fh:
        csv.writer(fh).writerows(result.table())


def _short(c, name: str, unit: str) -> str:  # type: ignore[no-untyped-def]
    if not c.matched:
        return "no predicted cycle matched with continuation"
    text = (f"vs continuation: amplitude ≤ {c.max_amplitude_pct:.2g} %, frequency ≤ "
            f"{c.max_frequency_pct:.2g} %")
    if c.folds:
        text += ", fold speeds " + ", ".join(f"{100 * (vd - vc) / vc:+.2g} %"
                                             for vd, vc, _, _ in c.folds)
    return text


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "describing", help="limit cycles predicted by describing functions (harmonic balance)",
        description="The engineering method of the field (Somieski 1997): the motion is assumed "
                    "one harmonic of ψ-amplitude a, each nonlinearity is replaced by its "
                    "first-harmonic gain (computed numerically from the model's equations), and "
                    "the critical eigenvalue λ(a) of the quasi-linear system is found at every "
                    "amplitude. A limit cycle is predicted where Re λ(a) crosses zero: stable "
                    "where it falls through zero, unstable where it rises. No simulation: "
                    "a sweep takes seconds. --compare-continuation also runs continuation (no "
                    "search by simulation) and states the difference.")
    add_model(p)
    p.add_argument("--sweep", default=DEFAULT_SWEEP, metavar="NAME=MIN:MAX:N",
                   help=f"swept parameter, range and points (default {DEFAULT_SWEEP})")
    p.add_argument("--amplitudes", default=DEFAULT_AMPLITUDES, metavar="LO:HI:N",
                   help=f"ψ amplitudes searched in rad, geometrically spaced (default "
                        f"{DEFAULT_AMPLITUDES}); a cycle outside is not predicted (said so)")
    p.add_argument("--samples", type=int, default=256, metavar="N",
                   help="samples per period for the first harmonic (default 256)")
    p.add_argument("--compare-continuation", action="store_true",
                   help="also follow the branches by continuation and state the difference")
    add_parameters(p)
    p.add_argument("--csv", metavar="FILE", help="write one line per predicted cycle to CSV")
    p.add_argument("--png", metavar="FILE",
                   help="save the prediction (over continuation with --compare-continuation)")
    add_json(p)
    p.set_defaults(func=describing_command)

    p = sub.add_parser(
        "describing-map",
        help="limit cycles predicted by describing functions over two parameters",
        description="The describing-function prediction of `lagesh describing` at every point "
                    "of an x × y grid, the whole grid at once (no simulation): where a cycle "
                    "is predicted, the largest stable predicted ψ amplitude (first harmonic) "
                    "and its frequency, and the bistable points — the equilibrium stable "
                    "(the linear stability map's verdict) and a stable cycle predicted. At "
                    f"most {MAX_DESCRIBING_MAP_POINTS:,} points.")
    add_model(p)
    p.add_argument("--x", required=True, metavar="NAME=MIN:MAX:N",
                   help="x axis, e.g. e=0:0.3:100")
    p.add_argument("--y", required=True, metavar="NAME=MIN:MAX:N",
                   help="y axis, e.g. V=1:200:100")
    p.add_argument("--amplitudes", default=DEFAULT_AMPLITUDES, metavar="LO:HI:N",
                   help=f"ψ amplitudes searched in rad, geometrically spaced (default "
                        f"{DEFAULT_AMPLITUDES}); a cycle outside is not predicted (said so)")
    p.add_argument("--samples", type=int, default=256, metavar="N",
                   help="samples per period for the first harmonic (default 256; fewer is "
                        "faster and coarser)")
    p.add_argument("--workers", type=int, default=2, metavar="N",
                   help="parallel worker processes sharing the grid's chunks (default 2; 1 "
                        "runs in this process; the verdicts do not depend on it)")
    add_scheduler(p)
    add_parameters(p)
    p.add_argument("--csv", metavar="FILE", help="write one line per grid point to CSV")
    p.add_argument("--png", metavar="FILE",
                   help="save the map (predicted amplitude, the linear stability boundary, "
                        "the predicted bistable region outlined)")
    add_json(p)
    p.set_defaults(func=describing_map_command)


__all__ = ["describing_command", "describing_map_command", "register"]
