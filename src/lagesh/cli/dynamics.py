"""Motion commands: simulate (a time history), bifurcation (limit cycles along a sweep),
continuation (cycle branches) and amplitude-map (settled cycle amplitude over a plane)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from lagesh.analysis.integration.verdict import SettleRule
from lagesh.cli.common import (
    add_json,
    add_model,
    add_parameters,
    add_run_options,
    add_scheduler,
    drive,
    emit_json,
    finite_or_none,
    parameters_from,
    save_plane_png,
    scheduler_of,
)

if TYPE_CHECKING:
    from lagesh.analysis.dynamics.map_seeds import MapLine
    from lagesh.models import GearModel, GearParameters

DEFAULT_BIFURCATION_SWEEP = "V=1:200:50"
DEFAULT_CONTINUATION_SWEEP = "V=1:200"
#: ContinuationSettings().max_points (not imported here: that would load the integrators).
DEFAULT_MAX_POINTS = 400
#: amplitude_map.MAX_AMPLITUDE_MAP_POINTS (for the help text; the core enforces it).
MAX_AMPLITUDE_MAP_POINTS = 250_000


def simulate_command(args: argparse.Namespace) -> int:
    from lagesh.analysis.dynamics.simulation import iter_simulate
    from lagesh.analysis.stability.verdict import point_stability
    from lagesh.export import write_simulation_csv

    params = parameters_from(args)
    sim = drive(iter_simulate(args.model, params, psi0=args.psi0, t_end=args.t_end,
                              nonlinear=args.nonlinear), "simulation")
    ps = point_stability(args.model, params)
    shimmy = ps.shimmy
    verdict = (f"linearised {ps.verdict}, largest real part {ps.max_real:+.3g} 1/s"
               + (f", yaw mode {shimmy.frequency_hz:.2f} Hz" if shimmy else ""))
    if args.csv:
        write_simulation_csv(args.csv, sim)
    if args.png:
        from lagesh.plotting.dynamics import draw_time_history
        from lagesh.plotting.figures import new_figure, save_figure

        fig = new_figure(8, 2.4 * (3 if args.model.name == "2dof" else 2) + 0.6)
        draw_time_history(fig, sim, verdict)
        save_figure(fig, args.png)
    if args.json:
        emit_json({
            "model": sim.model.name, "nonlinear": sim.nonlinear, "psi0": args.psi0,
            "t_end": float(sim.t[-1]), "n_samples": int(sim.t.size), "diverged": sim.diverged,
            "linear_stable": ps.stable, "max_real": ps.max_real,
            "shimmy_frequency_hz": finite_or_none(ps.shimmy_frequency),
            "max_abs_psi": float(abs(sim.yaw).max()),
            "final_state": dict(zip(sim.state_names, map(float, sim.states[-1]))),
        })
    else:
        print(f"{sim.model.name} {'nonlinear' if sim.nonlinear else 'linear'} run to "
              f"t = {sim.t[-1]:g} s ({sim.t.size} samples): {verdict}; "
              f"max |psi| = {abs(sim.yaw).max():.4g} rad"
              + (" (diverged)" if sim.diverged else ""))
    return 0


def bifurcation_command(args: argparse.Namespace) -> int:
    from lagesh.analysis.dynamics.limit_cycle import iter_bifurcation
    from lagesh.analysis.stability.critical import describe_unstable_intervals
    from lagesh.analysis.sweep import GridAxis
    from lagesh.export import write_bifurcation_csv

    sweep = GridAxis.parse(args.sweep)
    rule = SettleRule(psi0=args.psi0, t_max=args.t_max, tolerance=args.tolerance)
    result = drive(iter_bifurcation(args.model, parameters_from(args), sweep, rule,
                                    workers=args.workers, scheduler=scheduler_of(args)),
                   f"bifurcation sweep, {sweep.n} points")
    if args.csv:
        write_bifurcation_csv(args.csv, result)
    if args.png:
        from lagesh.plotting.dynamics import draw_bifurcation
        from lagesh.plotting.figures import new_figure, save_figure

        fig = new_figure(9, 5.5)
        draw_bifurcation(fig.add_subplot(), result)
        save_figure(fig, args.png)
    if args.json:
        emit_json(result.as_dict())
        return 0
    unit = result.model.spec(sweep.name).unit
    counts = ", ".join(f"{n} {k}" for k, n in result.counts().items() if n)
    print(f"{result.model.title}, nonlinear tyre, {sweep.text()} from psi0 = "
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


#: Largest amplitude-map file read (a 500 × 500 map's JSON is some 15 MB).
MAX_MAP_BYTES = 64_000_000


def read_map_line(path: str | Path, model: GearModel, params: GearParameters, name: str,
                  lo: float, hi: float) -> MapLine:
    """:func:`map_line` of the amplitude map JSON in the file ``path`` (at most
    :data:`MAX_MAP_BYTES`); a missing, unreadable or malformed file is refused with its
    reason."""
    from lagesh.analysis.dynamics.map_seeds import map_line
    from lagesh.project import parse_small_json, read_limited_text

    p = Path(path)
    text = read_limited_text(p, "JSON amplitude map", MAX_MAP_BYTES)
    data = parse_small_json(text, p, "amplitude map")
    return map_line(data, model, params, name, lo, hi)


def continuation_command(args: argparse.Namespace) -> int:
    from lagesh.analysis.dynamics.continuation import ContinuationSettings, iter_continuation
    from lagesh.analysis.dynamics.seeds import SeedSearch
    from lagesh.analysis.stability.critical import describe_unstable_intervals
    from lagesh.analysis.sweep import parse_range
    from lagesh.export import write_continuation_csv

    name, lo, hi = parse_range(args.sweep, args.model)
    settings = ContinuationSettings(max_points=args.max_points)
    search = None if args.no_search or args.search_values == 0 else SeedSearch(
        values=args.search_values, psi0_max=args.search_psi0, amplitudes=args.search_amplitudes,
        t_max=args.search_t_max)
    params = parameters_from(args)
    line = None
    if args.seed_map:
        line = read_map_line(args.seed_map, args.model, params, name, lo, hi)
    map_runs = SeedSearch(t_max=args.search_t_max) if line is not None else None
    result = drive(iter_continuation(args.model, params, name, lo, hi, settings, search,
                                     line, map_runs), "continuation")
    if args.csv:
        write_continuation_csv(args.csv, result)
    if args.png:
        from lagesh.plotting.continuation import draw_continuation
        from lagesh.plotting.figures import new_figure, save_figure

        fig = new_figure(9, 5.5)
        draw_continuation(fig.add_subplot(), result)
        save_figure(fig, args.png)
    if args.json:
        emit_json(result.as_dict())
        return 0
    unit = result.model.spec(name).unit
    print(f"{result.model.title}, {name} from {lo:g} to {hi:g} {unit}, limit cycles by "
          "continuation:")
    print("  equilibrium: " + describe_unstable_intervals(result.critical))
    branches = result.relevant_branches
    origins = {b.hopf.value for b in branches if b.hopf} | {b.ends_at for b in branches}
    shown = [h for h in result.hopf if result.in_range(h.value) or h.value in origins]
    lo_s, hi_s = result.searched
    if not shown:
        print(f"  no Hopf point in {name} {lo_s:.4g}–{hi_s:.4g} {unit} whose cycles reach the "
              "range: no cycle born at a Hopf point is here")
    for h in shown:
        side = {1: f", cycles born for {name} above", -1: f", cycles born for {name} below",
                0: ""}[h.cycle_side]
        where = "" if result.in_range(h.value) else " (outside the range; its cycles reach in)"
        print(f"  Hopf at {name} = {h.value:.6g} {unit}, {h.frequency_hz:.2f} Hz{where}: "
              f"{h.criticality} (l1 = {h.lyapunov_coefficient:.3g}){side}")
    for b in branches:
        n_stable = sum(c.stable for c in b.points)
        print(f"  {b.label(name)}: {len(b.points)} cycles "
              f"({n_stable} stable, {len(b.points) - n_stable} unstable); {b.end}")
        amps = [c.amplitude for c in b.points]
        print(f"    amplitude {min(amps):.4g}–{max(amps):.4g} rad, period "
              f"{1e3 * min(c.period for c in b.points):.4g}–"
              f"{1e3 * max(c.period for c in b.points):.4g} ms")
        for sp in b.special:
            where = "" if sp.located else " (not located to tolerance: nearest cycle)"
            print(f"    {sp.kind} at {name} = {sp.value:.6g} {unit}: amplitude "
                  f"{sp.amplitude:.4g} rad, period {1e3 * sp.period:.4g} ms{where}")
    for b in result.branches:
        if b.doubled_from is not None and not b.points:
            print(f"  {b.label(name)}: not followed — {b.end}")
    if result.coverage is None:
        print("  search by simulation: not done (--no-search)"
              + ("" if result.map_coverage is not None else
                 ": only cycles connected to a Hopf point are known"))
    else:
        print("  search by simulation: " + result.coverage.text(name, unit))
    if result.map_coverage is not None:
        print("  seeded from " + result.map_coverage.text(name, unit))
    if result.bistable:
        stretches = ", ".join(f"{a:.6g}–{b:.6g}" for a, b in result.bistable)
        print(f"  bistable (stable, but a large disturbance shimmies): {name} {stretches} {unit}")
    else:
        print("  bistable: nowhere in the range (no stable cycle beside a stable equilibrium)")
    return 0


def amplitude_map_command(args: argparse.Namespace) -> int:
    from lagesh.analysis.dynamics.amplitude_map import check_amplitude_map_request
    from lagesh.analysis.dynamics.amplitude_track import iter_map
    from lagesh.analysis.sweep import GridAxis
    from lagesh.export import write_amplitude_map_csv

    x, y = GridAxis.parse(args.x), GridAxis.parse(args.y)
    check_amplitude_map_request(x, y)
    rule = SettleRule(psi0=args.psi0, t_max=args.t_max, tolerance=args.tolerance)
    params = parameters_from(args)
    result = drive(iter_map(args.method, args.model, params, x, y, rule, workers=args.workers,
                            scheduler=scheduler_of(args)),
                   f"amplitude map of {x.n * y.n:,} points ({args.method})")
    if args.csv:
        write_amplitude_map_csv(args.csv, result)
    if args.png:
        from lagesh.plotting.amplitude import draw_amplitude_map

        save_plane_png(args.png, draw_amplitude_map, result, result.model, params, x, y)
    if args.json:
        emit_json(result.as_dict())
        return 0
    counts = result.counts()
    summary = ", ".join(f"{n:,} {k}" for k, n in counts.items())
    print(f"{result.model.title}, nonlinear tyre, amplitude map {x.text()} × {y.text()} "
          f"from psi0 = {rule.psi0:g} rad: {summary} ({result.n_points:,} points, "
          f"{result.seconds:.1f} s, method {result.method})")
    if result.notes:
        nt = result.notes
        print(f"  tracked by shooting: {nt['tracked']:,} points ({nt['seeds']} seeded rows); "
              f"simulated: {nt['simulated']:,} (Newton failed {nt['newton_failed']}, "
              f"a multiplier near 1 {nt['near_one']}, stable cycle beside a stable "
              f"equilibrium {nt['beside_stable']}, and every other point not tracked)")
    rng = result.amplitude_range()
    cycles = result.status == "limit cycle"
    if rng is None:
        print("  no limit cycle on the plane")
    else:
        f = result.frequency_hz[cycles]
        print(f"  limit-cycle amplitude of psi: {rng[0]:.4g} to {rng[1]:.4g} rad "
              f"({math.degrees(rng[0]):.3g} to {math.degrees(rng[1]):.3g} deg), "
              f"{np.nanmin(f):.2f} to {np.nanmax(f):.2f} Hz")
    lin = result.cycles.linear_stable
    print(f"  linear model unstable at {100 * np.count_nonzero(~lin) / lin.size:.2f} % of the "
          f"points; cycles where it is stable (a large disturbance shimmies): "
          f"{int(np.count_nonzero(cycles & lin)):,}")
    if counts["not settled"]:
        print(f"  not settled by t-max = {rule.t_max:g} s: no amplitude is given there "
              f"(raise --t-max to follow them further)")
    return 0


def add_settle_options(p: argparse.ArgumentParser) -> None:
    """How each run starts and when it counts as settled, and where the runs go
    (bifurcation and amplitude-map share them)."""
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
    add_scheduler(p)


#: SeedSearch()'s defaults (not imported here: that would load the integrators).
SEARCH_VALUES, SEARCH_PSI0, SEARCH_AMPLITUDES, SEARCH_T_MAX = 8, 0.4, 3, 8.0


def add_search_options(p: argparse.ArgumentParser) -> None:
    """The search by simulation for cycles not born at a Hopf point (isolas)."""
    p.add_argument("--search-values", type=int, default=SEARCH_VALUES, metavar="N",
                   help="values of the swept parameter where the motion is simulated from large "
                        "disturbances to find cycles not born at a Hopf point (an isola), each "
                        f"followed both ways (default {SEARCH_VALUES}; 0: no search)")
    p.add_argument("--search-psi0", type=float, default=SEARCH_PSI0, metavar="RAD",
                   help=f"largest initial yaw deviation of those runs (default {SEARCH_PSI0:g} "
                        "rad; the others are it halved, halved again, …)")
    p.add_argument("--search-amplitudes", type=int, default=SEARCH_AMPLITUDES, metavar="N",
                   help=f"initial deviations per value (default {SEARCH_AMPLITUDES})")
    p.add_argument("--search-t-max", type=float, default=SEARCH_T_MAX, metavar="S",
                   help=f"longest search run in s (default {SEARCH_T_MAX:g}; runs that do not "
                        "settle by then are reported)")
    p.add_argument("--no-search", action="store_true",
                   help="only the branches born at Hopf points (no search by simulation)")
    p.add_argument("--seed-map", metavar="FILE",
                   help="also seed from an amplitude map of the same gear (the JSON of "
                        "`lagesh amplitude-map --json` with the swept parameter as an axis): "
                        "runs from its cycles along its line through this gear's value of its "
                        "other axis, the search's settle rule and --search-t-max")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("simulate", help="time simulation from an initial yaw angle")
    add_model(p)
    p.add_argument("--nonlinear", action="store_true", help="saturating tyre, sin/cos kept")
    add_run_options(p, 1.0)
    add_parameters(p)
    p.add_argument("--csv", metavar="FILE", help="write t and every state to CSV")
    p.add_argument("--png", metavar="FILE", help="save the time-history figure")
    add_json(p)
    p.set_defaults(func=simulate_command)

    p = sub.add_parser(
        "bifurcation", help="nonlinear limit-cycle amplitude of ψ against a swept parameter",
        description="Bifurcation diagram by simulation: at each sweep value the nonlinear model "
                    "runs until its ψ amplitude settles (limit cycle), decays, or t-max passes "
                    "(reported as not settled). Points run in parallel.")
    add_model(p)
    p.add_argument("--sweep", default=DEFAULT_BIFURCATION_SWEEP, metavar="NAME=MIN:MAX:N",
                   help=f"swept parameter, range and points (default {DEFAULT_BIFURCATION_SWEEP})")
    add_settle_options(p)
    add_parameters(p)
    p.add_argument("--csv", metavar="FILE", help="write one line per sweep point to CSV")
    p.add_argument("--png", metavar="FILE", help="save the bifurcation diagram")
    add_json(p)
    p.set_defaults(func=bifurcation_command)

    p = sub.add_parser(
        "continuation", help="stable and unstable limit cycles along a parameter, by continuation",
        description="Every Hopf point along the swept parameter with its criticality (first "
                    "Lyapunov coefficient), the branch of periodic orbits from each followed by "
                    "shooting and pseudo-arclength continuation (stable or not, from the Floquet "
                    "multipliers), its folds, period doublings and tori, and the stretches where "
                    "a stable cycle coexists with the stable equilibrium (bistable: a large "
                    "disturbance starts a shimmy that does not stop). Cycles not born at a Hopf "
                    "point (an isola) are searched for by simulating from large disturbances at "
                    "sampled values, and from an amplitude map's cycles with --seed-map; what "
                    "was searched is reported.")
    add_model(p)
    p.add_argument("--sweep", default=DEFAULT_CONTINUATION_SWEEP, metavar="NAME=MIN:MAX",
                   help=f"swept parameter and range (default {DEFAULT_CONTINUATION_SWEEP})")
    p.add_argument("--max-points", type=int, default=DEFAULT_MAX_POINTS, metavar="N",
                   help=f"most cycles per branch, 2 to 5000 (default {DEFAULT_MAX_POINTS})")
    add_search_options(p)
    add_parameters(p)
    p.add_argument("--csv", metavar="FILE", help="write one line per cycle to CSV")
    p.add_argument("--png", metavar="FILE", help="save the continuation diagram")
    add_json(p)
    p.set_defaults(func=continuation_command)

    p = sub.add_parser(
        "amplitude-map", help="nonlinear limit-cycle amplitude of ψ over two parameters",
        description="Amplitude map by simulation: at every point of the x × y grid the nonlinear "
                    "model runs from psi0 until its ψ amplitude settles (limit cycle: its "
                    "amplitude), decays, does not settle by t-max, or diverges (|ψ| > π/2) — "
                    "the verdicts of bifurcation. The whole grid is integrated at once, in "
                    f"parallel pieces; at most {MAX_AMPLITUDE_MAP_POINTS:,} points.")
    add_model(p)
    p.add_argument("--x", required=True, metavar="NAME=MIN:MAX:N", help="x axis, e.g. e=0:0.3:100")
    p.add_argument("--y", required=True, metavar="NAME=MIN:MAX:N", help="y axis, e.g. V=1:200:100")
    p.add_argument("--method", choices=("simulate", "track"), default="simulate",
                   help="simulate: every point run from psi0 until it settles (default); "
                        "track: cycles found once a row and tracked along it by shooting "
                        "(Floquet verdicts), simulating only the points it cannot decide")
    add_settle_options(p)
    add_parameters(p)
    p.add_argument("--csv", metavar="FILE", help="write one line per grid point to CSV")
    p.add_argument("--png", metavar="FILE", help="save the amplitude map (.png, .svg or .pdf)")
    add_json(p)
    p.set_defaults(func=amplitude_map_command)
