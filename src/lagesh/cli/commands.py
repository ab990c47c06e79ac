"""The thesis's commands: map, poles, simulate, lqr."""

from __future__ import annotations

import argparse

from lagesh.analysis.control import DEFAULT_Q, DEFAULT_R, design_lqr
from lagesh.analysis.maps import GridAxis, stability_map
from lagesh.analysis.simulation import simulate
from lagesh.analysis.stability import METHODS, point_stability
from lagesh.cli.common import (
    add_json,
    add_model,
    add_parameters,
    complex_pairs,
    emit_json,
    finite_or_none,
    float_list,
    format_poles,
    parameters_from,
)
from lagesh.cli.controllers import (
    add_actuator_options,
    add_envelope_options,
    envelope_map_command,
    report_design,
)
from lagesh.export import write_map_csv, write_simulation_csv
from lagesh.plotting import (
    draw_stability_map,
    draw_time_history,
    new_figure,
    save_figure,
)


def map_command(args: argparse.Namespace) -> int:
    if getattr(args, "controller", None):  # closed-loop envelope (cli/controllers.py)
        return envelope_map_command(args)
    from lagesh.analysis.boundary import map_boundary
    from lagesh.plotting.beyond import draw_boundaries

    params = parameters_from(args)
    result = stability_map(args.model, params, GridAxis.parse(args.x), GridAxis.parse(args.y),
                           args.method)
    # The exact boundary (independent of the grid) is cheap: draw it and summarise it.
    boundary = map_boundary(result) if args.png or args.json else None
    if args.csv:
        write_map_csv(args.csv, result)
    if args.png:
        fig = new_figure(8, 6)
        ax = fig.add_subplot()
        draw_stability_map(ax, result)
        draw_boundaries(ax, boundary)
        save_figure(fig, args.png)
    if args.json:
        emit_json({
            "model": result.model, "method": result.method,
            "x": {"name": result.x.name, "min": result.x.lo, "max": result.x.hi, "n": result.x.n},
            "y": {"name": result.y.name, "min": result.y.lo, "max": result.y.hi, "n": result.y.n},
            "n_points": result.n_points, "stable_percent": result.stable_percent,
            "fixed": result.fixed, "boundary": boundary.summary(),
        })
    else:
        print(f"{result.model} {result.method} map {result.x.text()} × {result.y.text()}: "
              f"{result.stable_percent:.2f} % of {result.n_points} points stable")
    return 0


def poles_command(args: argparse.Namespace) -> int:
    ps = point_stability(args.model, parameters_from(args))
    if args.json:
        emit_json({
            "model": ps.model, "stable": ps.stable, "routh_stable": ps.routh_stable,
            "max_real": ps.max_real, "poles": complex_pairs(ps.poles),
            "shimmy_frequency_hz": finite_or_none(ps.shimmy_frequency),
            "damping_ratio": finite_or_none(ps.damping_ratio),
        })
    else:
        print(f"{ps.model}: {ps.verdict} (largest real part {ps.max_real:+.6g} 1/s, "
              f"shimmy mode {ps.shimmy_frequency:.3f} Hz, damping ratio {ps.damping_ratio:.4f})")
        print("poles:\n" + format_poles(ps.poles))
    return 0


def simulate_command(args: argparse.Namespace) -> int:
    params = parameters_from(args)
    sim = simulate(args.model, params, psi0=args.psi0, t_end=args.t_end, nonlinear=args.nonlinear)
    ps = point_stability(args.model, params)
    verdict = (f"linearised {ps.verdict}, largest real part {ps.max_real:+.3g} 1/s, "
               f"shimmy {ps.shimmy_frequency:.2f} Hz")
    if args.csv:
        write_simulation_csv(args.csv, sim)
    if args.png:
        fig = new_figure(8, 2.4 * (3 if args.model == "2dof" else 2) + 0.6)
        draw_time_history(fig, sim, verdict)
        save_figure(fig, args.png)
    if args.json:
        emit_json({
            "model": sim.model, "nonlinear": sim.nonlinear, "psi0": args.psi0,
            "t_end": float(sim.t[-1]), "n_samples": int(sim.t.size), "diverged": sim.diverged,
            "linear_stable": ps.stable, "max_real": ps.max_real,
            "shimmy_frequency_hz": finite_or_none(ps.shimmy_frequency),
            "max_abs_psi": float(abs(sim.state("psi")).max()),
            "final_state": dict(zip(sim.state_names, map(float, sim.states[-1]))),
        })
    else:
        print(f"{sim.model} {'nonlinear' if sim.nonlinear else 'linear'} run to "
              f"t = {sim.t[-1]:g} s ({sim.t.size} samples): {verdict}; "
              f"max |psi| = {abs(sim.state('psi')).max():.4g} rad"
              + (" (diverged)" if sim.diverged else ""))
    return 0


def lqr_command(args: argparse.Namespace) -> int:
    params = parameters_from(args)
    q = float_list(args.q, "--q") if args.q else None
    return report_design(args, design_lqr(args.model, params, q, args.r))


def add_run(p: argparse.ArgumentParser, t_end: float) -> None:
    p.add_argument("--psi0", type=float, default=0.1, metavar="RAD",
                   help="initial yaw angle in rad (default 0.1)")
    p.add_argument("--t-end", type=float, default=t_end, metavar="S",
                   help=f"run time in s (default {t_end:g})")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("map", help="stability map over two parameters",
                       description="Stability map of a model over a grid of two parameters.")
    add_model(p)
    p.add_argument("--x", required=True, metavar="NAME=MIN:MAX:N", help="x axis, e.g. e=-0.1:0.4:501")
    p.add_argument("--y", required=True, metavar="NAME=MIN:MAX:N", help="y axis, e.g. V=1:200:400")
    p.add_argument("--method", choices=METHODS, default="routh",
                   help="eigen (eigenvalues of A) or routh (Routh–Hurwitz); default routh")
    add_parameters(p)
    p.add_argument("--csv", metavar="FILE", help="write every grid point to CSV")
    p.add_argument("--png", metavar="FILE", help="save the map figure (.png, .svg or .pdf)")
    add_json(p)
    add_envelope_options(p)
    p.set_defaults(func=map_command)

    p = sub.add_parser("poles", help="eigenvalues and stability of one operating point")
    add_model(p)
    add_parameters(p)
    add_json(p)
    p.set_defaults(func=poles_command)

    p = sub.add_parser("simulate", help="time simulation from an initial yaw angle")
    add_model(p)
    p.add_argument("--nonlinear", action="store_true", help="saturating tyre, sin/cos kept")
    add_run(p, 1.0)
    add_parameters(p)
    p.add_argument("--csv", metavar="FILE", help="write t and every state to CSV")
    p.add_argument("--png", metavar="FILE", help="save the time-history figure")
    add_json(p)
    p.set_defaults(func=simulate_command)

    p = sub.add_parser("lqr", help="LQR shimmy controller: gain, poles, response, moment")
    add_model(p)
    p.add_argument("--q", metavar="D1,D2,...",
                   help="Q diagonal (default " + "; ".join(
                       f"{m}: {','.join(f'{v:g}' for v in q)}" for m, q in DEFAULT_Q.items()) + ")")
    p.add_argument("--r", type=float, default=DEFAULT_R, metavar="R",
                   help=f"input weight R (default {DEFAULT_R:g})")
    add_run(p, 1.0)
    add_actuator_options(p)
    add_parameters(p)
    p.add_argument("--png", metavar="FILE", help="save response, poles and moment in one figure")
    add_json(p)
    p.set_defaults(func=lqr_command)
