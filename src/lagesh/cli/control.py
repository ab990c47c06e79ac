"""Control commands: lqr, place, pid, compare, and ``map --controller`` (the envelope).

Shared by all of them: the actuator options (``--moment-limit``,
``--rate-limit``, ``--nonlinear``) and the report of a design (text,
``--json``, ``--png``). The design machinery (scipy, python-control) is
imported when a command runs, not when the parser is built.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from lagesh.analysis.control.settings import (
    CONTROLLER_KINDS,
    DEFAULT_PID,
    DEFAULT_PLACE_DAMPING,
    DEFAULT_Q,
    DEFAULT_R,
    ENVELOPE_KINDS,
    MAX_SCHEDULED_POINTS,
    ControllerSettings,
)
from lagesh.cli.common import (
    add_json,
    add_model,
    add_parameters,
    add_run_options,
    complex_pairs,
    drive,
    emit_json,
    finite_or_none,
    float_list,
    format_poles,
    parameters_from,
)
from lagesh.errors import LageshInputError

if TYPE_CHECKING:
    from lagesh.analysis.control.designs import ControlledResponse, ControllerDesign
    from lagesh.analysis.control.merit import FiguresOfMerit
    from lagesh.app.compare import RunSettings

#: The options of each controller type, as argparse destinations and as typed.
CONTROLLER_OPTIONS: dict[str, dict[str, str]] = {
    "lqr": {"q": "--q", "r": "--r"},
    "place": {"poles": "--poles"},
    "pid": {"kp": "--kp", "ki": "--ki", "kd": "--kd", "tf": "--tf"},
}
CONTROLLER_OPTIONS["scheduled-lqr"] = CONTROLLER_OPTIONS["lqr"]

# --- options ----------------------------------------------------------------------


def add_actuator_options(p: argparse.ArgumentParser) -> None:
    """--moment-limit, --rate-limit, --nonlinear (shared by lqr, place, pid, compare)."""
    p.add_argument("--moment-limit", type=float, default=None, metavar="NM",
                   help="saturate the actuator moment at ±NM in the simulation (default: none)")
    p.add_argument("--rate-limit", type=float, default=None, metavar="NM_PER_S",
                   help="limit the actuator slew rate (adds a first-order actuator, τ = 0.2 ms; "
                        "default: none)")
    p.add_argument("--nonlinear", action="store_true",
                   help="simulate against the nonlinear plant (saturating tyre, sin/cos kept)")


def add_lqr_weights(p: argparse.ArgumentParser) -> None:
    p.add_argument("--q", metavar="D1,D2,...",
                   help="LQR Q diagonal (default " + "; ".join(
                       f"{m}: {','.join(f'{v:g}' for v in q)}" for m, q in DEFAULT_Q.items()) + ")")
    p.add_argument("--r", type=float, default=None, metavar="R",
                   help=f"LQR input weight R (default {DEFAULT_R:g})")


def add_place_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--poles", metavar="P1,P2,...",
                   help="closed-loop poles in 1/s, complex ones as conjugate pairs a+bj; write "
                        "--poles=-50+300j,-50-300j,-400 (with '='). Default: every open-loop mode "
                        f"damped less than ζ = {DEFAULT_PLACE_DAMPING:g} moved to ζ = "
                        f"{DEFAULT_PLACE_DAMPING:g} at its own natural frequency")


def add_pid_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--kp", type=float, default=None, metavar="KP",
                   help=f"proportional gain in Nm/rad (default {DEFAULT_PID['kp']:g})")
    p.add_argument("--ki", type=float, default=None, metavar="KI",
                   help=f"integral gain in Nm/(rad s) (default {DEFAULT_PID['ki']:g})")
    p.add_argument("--kd", type=float, default=None, metavar="KD",
                   help=f"derivative gain in Nm s/rad (default {DEFAULT_PID['kd']:g})")
    p.add_argument("--tf", type=float, default=None, metavar="S",
                   help=f"derivative filter time constant in s (default {DEFAULT_PID['tf']:g})")


def add_envelope_options(p: argparse.ArgumentParser) -> None:
    """``lagesh map`` options for the controller envelope (see :func:`envelope_map_command`)."""
    p.add_argument("--controller", choices=ENVELOPE_KINDS, default=None,
                   help="map closed-loop stability with this controller designed once at the base "
                        "point (the --set values) and held fixed; scheduled-lqr re-designs an LQR "
                        f"at every point (at most {MAX_SCHEDULED_POINTS:,} points)")
    add_lqr_weights(p)
    add_place_options(p)
    add_pid_options(p)


def check_controller_options(args: argparse.Namespace) -> None:
    """Refuse controller options that the chosen ``--controller`` (or none) would ignore."""
    kind = getattr(args, "controller", None)
    used = CONTROLLER_OPTIONS.get(kind, {}) if kind else {}
    given = [flag for options in CONTROLLER_OPTIONS.values() for dest, flag in options.items()
             if getattr(args, dest, None) is not None and dest not in used]
    if not given:
        return
    given = list(dict.fromkeys(given))
    flags = ", ".join(given)
    verb, it = ("applies", "it") if len(given) == 1 else ("apply", "them")
    if kind is None:
        raise LageshInputError(
            f"{flags} {verb} to a closed-loop map only: add --controller "
            f"{'|'.join(ENVELOPE_KINDS)}, or drop {it}")
    raise LageshInputError(f"{flags} {'does' if len(given) == 1 else 'do'} not apply to "
                           f"--controller {kind} (its options: {', '.join(used.values())})")


def settings_from(args: argparse.Namespace, kind: str) -> ControllerSettings:
    """The controller settings the options ask for (``kind`` "scheduled-lqr" → lqr)."""
    from lagesh.analysis.control.designs import parse_poles

    q = tuple(float_list(args.q, "--q")) if getattr(args, "q", None) else None
    poles = parse_poles(args.poles) if getattr(args, "poles", None) else None
    pid = {k: getattr(args, k) for k in ("kp", "ki", "kd", "tf") if getattr(args, k, None) is not None}
    return ControllerSettings(kind="lqr" if kind == "scheduled-lqr" else kind,
                              q=q, r=getattr(args, "r", None), poles=poles, **pid)


# --- one design -------------------------------------------------------------------


def response_from(args: argparse.Namespace, design: ControllerDesign) -> ControlledResponse:
    from lagesh.analysis.control.designs import iter_controlled_response

    return drive(iter_controlled_response(design, psi0=args.psi0, t_end=args.t_end,
                                          nonlinear=args.nonlinear,
                                          moment_limit=args.moment_limit,
                                          rate_limit=args.rate_limit),
                 f"{design.label} simulation")


def design_document(design: ControllerDesign, resp: ControlledResponse,
                    merit: FiguresOfMerit) -> dict[str, Any]:
    """The JSON object of ``lagesh lqr|place|pid --json``."""
    doc: dict[str, Any] = {"model": design.model.name, "controller": design.kind}
    if design.kind == "lqr":
        doc.update(Q=design.settings["Q"], R=design.settings["R"])
    elif design.kind == "place":
        doc.update(requested_poles=design.settings["requested_poles"],
                   method=design.settings["method"])
    else:
        doc.update({k: design.settings[k] for k in ("kp", "ki", "kd", "tf")})
    doc.update({
        "gain": design.gain.tolist(),
        "gain_states": list(design.state_names),
        "open_loop_poles": complex_pairs(design.open_loop_poles),
        "closed_loop_poles": complex_pairs(design.closed_loop_poles),
        "open_loop_stable": design.open_loop_stable,
        "closed_loop_stable": design.closed_loop_stable,
        "peak_moment": resp.peak_moment, "peak_time": resp.peak_time,
        "commanded_peak_moment": float(abs(resp.commanded_moment).max()),
        "moment_limit": resp.actuator.moment_limit, "limit_reached": resp.limit_reached,
        "rate_limit": resp.actuator.rate_limit, "rate_limit_reached": resp.rate_limit_reached,
        "peak_rate": resp.peak_rate,
        "converged": merit.converged,
        "settling_time": finite_or_none(merit.settling_time),
        "damping_ratio": finite_or_none(merit.damping_ratio),
        "shimmy_frequency_hz": finite_or_none(merit.shimmy_frequency),
        "least_damped_mode": {"name": merit.least_damped_mode or None,
                              "damping_ratio": finite_or_none(merit.least_damped_ratio),
                              "frequency_hz": finite_or_none(merit.least_damped_frequency)},
        "nonlinear": resp.closed_loop.nonlinear,
        "psi0": float(resp.closed_loop.states[0, 0]),
        "t_end": float(resp.closed_loop.t[-1]),
        "diverged": resp.closed_loop.diverged,
    })
    return doc


def _describe(design: ControllerDesign) -> str:
    if design.kind == "lqr":
        q = ", ".join(f"{v:g}" for v in design.settings["Q"])  # type: ignore[attr-defined]
        return f"{design.model.name} LQR, Q = diag({q}), R = {design.settings['R']:g}"
    if design.kind == "place":
        req = ", ".join(_pole_text(re, im) for re, im in design.settings["requested_poles"])  # type: ignore[attr-defined]
        how = "default poles" if design.settings.get("default") else "requested poles"
        return f"{design.model.name} pole placement ({design.settings['method']}), {how} {req}"
    s = design.settings
    return (f"{design.model.name} PID, kp = {s['kp']:g} Nm/rad, ki = {s['ki']:g} Nm/(rad s), "
            f"kd = {s['kd']:g} Nm s/rad, tf = {s['tf']:g} s")


def _moment(v: float) -> str:
    """A moment in Nm to 0.1 Nm, or to 4 digits once it has more than 7 (a diverging run)."""
    return f"{v:.1f}" if abs(v) < 1e6 else f"{v:.4g}"


def _pole_text(re: float, im: float) -> str:
    return f"{re:.6g}{im:+.6g}j" if im else f"{re:.6g}"


def report_design(args: argparse.Namespace, design: ControllerDesign) -> int:
    """Simulate ``design`` with the run/actuator options; print text or JSON, save --png."""
    from lagesh.analysis.control.merit import figures_of_merit

    resp = response_from(args, design)
    merit = figures_of_merit(resp)
    if args.png:
        from lagesh.plotting.control import draw_controller_figure
        from lagesh.plotting.figures import new_figure, save_figure

        fig = new_figure(8, 11)
        draw_controller_figure(fig, resp, merit)
        save_figure(fig, args.png)
    doc = design_document(design, resp, merit)
    if args.json:
        emit_json(doc)
        return 0
    print(_describe(design))
    if design.kind != "pid":  # a PID's gains are its kp, ki, kd, already described
        names = ", ".join(design.state_names)
        print("gain K = [" + ", ".join(f"{k:.6g}" for k in design.gain) + f"] on [{names}] "
              "(M = -K x)")
    print(f"open loop {'stable' if design.open_loop_stable else 'unstable'}, closed loop "
          f"{'stable' if design.closed_loop_stable else 'UNSTABLE'}; peak moment "
          f"{_moment(resp.peak_moment)} Nm at t = {resp.peak_time:.4f} s")
    ts = "not within the run" if doc["settling_time"] is None else f"{merit.settling_time:.4f} s"
    zeta = "—" if doc["damping_ratio"] is None else f"{merit.damping_ratio:.4f}"
    freq = "—" if doc["shimmy_frequency_hz"] is None else f"{merit.shimmy_frequency:.2f} Hz"
    weakest = ("" if merit.least_damped_mode in ("", "yaw") else
               f" (least damped: {merit.least_damped_mode} mode, ζ = "
               f"{merit.least_damped_ratio:.4f} at {merit.least_damped_frequency:.2f} Hz)")
    print(f"yaw (shimmy) mode {freq}, damping ratio {zeta}{weakest}; settling time (2 % of psi0) {ts}; "
          f"{'nonlinear' if resp.closed_loop.nonlinear else 'linear'} run "
          f"{'converges' if merit.converged else 'does NOT converge'}")
    act = resp.actuator
    if act.moment_limit is not None:
        print(f"moment limit ±{act.moment_limit:g} Nm "
              f"{'reached' if resp.limit_reached else 'not reached'} "
              f"(commanded peak {_moment(doc['commanded_peak_moment'])} Nm)")
    if act.rate_limit is not None:
        print(f"rate limit {act.rate_limit:g} Nm/s "
              f"{'reached' if resp.rate_limit_reached else 'not reached'} "
              f"(peak rate {resp.peak_rate:.4g} Nm/s)")
    print("closed-loop poles:\n" + format_poles(design.closed_loop_poles))
    return 0


def lqr_command(args: argparse.Namespace) -> int:
    from lagesh.analysis.control.designs import design_lqr

    params = parameters_from(args)
    q = float_list(args.q, "--q") if args.q else None
    return report_design(args, design_lqr(args.model, params, q, args.r))


def place_command(args: argparse.Namespace) -> int:
    from lagesh.analysis.control.designs import design_place, parse_poles

    params = parameters_from(args)
    poles = parse_poles(args.poles) if args.poles else None
    return report_design(args, design_place(args.model, params, poles))


def pid_command(args: argparse.Namespace) -> int:
    from lagesh.analysis.control.designs import design_pid

    params = parameters_from(args)
    gains = {k: getattr(args, k) for k in ("kp", "ki", "kd", "tf") if getattr(args, k) is not None}
    return report_design(args, design_pid(args.model, params, **gains))


# --- comparison -------------------------------------------------------------------


def run_settings_from(args: argparse.Namespace) -> RunSettings:
    """The start, run time, plant and actuator the options ask for."""
    from lagesh.app.compare import RunSettings

    return RunSettings(args.psi0, args.t_end, args.nonlinear, args.moment_limit, args.rate_limit)


def compare_command(args: argparse.Namespace) -> int:
    from lagesh.app.compare import compare, comparison_document, refused_texts

    run = run_settings_from(args)
    settings = [settings_from(args, k) for k in CONTROLLER_KINDS]
    cmp = drive(compare(args.model, parameters_from(args), settings, run), "comparison")
    if args.png:
        from lagesh.plotting.control import draw_comparison_figure
        from lagesh.plotting.figures import new_figure, save_figure

        fig = new_figure(8, 11)
        draw_comparison_figure(fig, cmp)
        save_figure(fig, args.png)
    if args.json:
        emit_json(comparison_document(cmp, run))
        return 0
    from lagesh.plotting.control import merit_rows

    header, rows = merit_rows(cmp)
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    print(f"{cmp.model.name}: open loop "
          f"{'stable' if cmp.responses[0].design.open_loop_stable else 'unstable'}; "
          f"psi0 = {run.psi0:g} rad, {run.t_end:g} s "
          f"{'nonlinear' if run.nonlinear else 'linear'} run"
          + (f", moment limit ±{run.moment_limit:g} Nm" if run.moment_limit is not None else ""))
    print("  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip())
    for r in rows:
        print("  ".join(v.ljust(w) for v, w in zip(r, widths)).rstrip())
    for text in refused_texts(cmp):
        print(text)
    return 0


# --- envelope map -----------------------------------------------------------------


def envelope_map_command(args: argparse.Namespace) -> int:
    """``lagesh map ... --controller KIND``: closed-loop stability over the plane."""
    import numpy as np

    from lagesh.analysis.control.envelope import (
        REGION_LABELS,
        iter_envelope_map,
        iter_scheduled_map,
    )
    from lagesh.analysis.stability.trust import choose_method
    from lagesh.analysis.sweep import GridAxis
    from lagesh.export import write_envelope_csv

    params = parameters_from(args)
    x, y = GridAxis.parse(args.x), GridAxis.parse(args.y)
    kind = args.controller
    settings = settings_from(args, kind)
    # No --method: Routh–Hurwitz where the plant's polynomials can be trusted, else eigenvalues.
    method, method_note = choose_method(args.model, params, x, y, args.method)
    if kind == "scheduled-lqr":
        result = drive(iter_scheduled_map(args.model, params, x, y, settings.q, settings.r,
                                          method), "gain-scheduled envelope")
    else:
        result = drive(iter_envelope_map(args.model, params, x, y, settings, method),
                       "envelope")
    if args.csv:
        write_envelope_csv(args.csv, result)
    if args.png:
        from lagesh.plotting.control import draw_envelope
        from lagesh.plotting.figures import new_figure, save_figure

        fig = new_figure(8, 6.5)
        draw_envelope(fig.add_subplot(), result)
        save_figure(fig, args.png)
    shares = result.region_percent()
    if args.json:
        d = result.design
        emit_json({
            "model": result.model.name, "method": result.method,
            "closed_loop_method": result.closed_loop.method, "controller": result.kind,
            "x": {"name": x.name, "min": x.lo, "max": x.hi, "n": x.n},
            "y": {"name": y.name, "min": y.lo, "max": y.hi, "n": y.n},
            "n_points": result.n_points,
            "stable_percent": result.stable_percent,
            "open_loop_stable_percent": result.open_loop_stable_percent,
            "regions_percent": {REGION_LABELS[c]: v for c, v in shares.items()},
            "base": result.base,
            "gain": None if d is None else d.gain.tolist(),
            "gain_states": None if d is None else list(d.state_names),
            "closed_loop_stable_at_base": None if d is None else d.closed_loop_stable,
            "not_designable_points": (None if result.not_designable is None
                                      else int(np.count_nonzero(result.not_designable))),
            "fixed": result.fixed,
        } | ({"method_note": method_note} if method_note else {}))
    else:
        where = ("re-designed at every point" if result.design is None else "designed at "
                 + ", ".join(f"{k} = {v:g}" for k, v in result.base.items()))
        print(f"{result.model.name} {result.method} map {x.text()} × {y.text()}, {result.label} "
              f"{where}: "
              f"{result.stable_percent:.2f} % of {result.n_points} points stable with the "
              f"controller, {result.open_loop_stable_percent:.2f} % without")
        if method_note:
            print(f"  {method_note}")
        for code, v in shares.items():
            print(f"  {REGION_LABELS[code]}: {v:.2f} %")
    return 0


# --- registration -----------------------------------------------------------------


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("lqr", help="LQR shimmy controller: gain, poles, response, moment")
    add_model(p)
    add_lqr_weights(p)
    add_run_options(p)
    add_actuator_options(p)
    add_parameters(p)
    p.add_argument("--png", metavar="FILE", help="save response, poles and moment in one figure")
    add_json(p)
    p.set_defaults(func=lqr_command)

    p = sub.add_parser("place", help="pole-placement shimmy controller: gain, poles, response, moment",
                       description="State feedback placing the closed-loop poles (python-control "
                                   "place). Reports the gain and the achieved poles.")
    add_model(p)
    add_place_options(p)
    add_run_options(p)
    add_actuator_options(p)
    add_parameters(p)
    p.add_argument("--png", metavar="FILE", help="save response, poles and moment in one figure")
    add_json(p)
    p.set_defaults(func=place_command)

    p = sub.add_parser("pid", help="PID yaw-angle controller with filtered derivative",
                       description="M = -(kp psi + ki ∫psi dt + kd psi'_f), psi'_f = s/(tf s + 1) psi; "
                                   "poles and simulation from the augmented closed loop.")
    add_model(p)
    add_pid_options(p)
    add_run_options(p)
    add_actuator_options(p)
    add_parameters(p)
    p.add_argument("--png", metavar="FILE", help="save response, poles and moment in one figure")
    add_json(p)
    p.set_defaults(func=pid_command)

    p = sub.add_parser("compare", help="LQR, pole placement and PID compared at one point",
                       description="Designs all three controller types (defaults unless given) at "
                                   "the same operating point and tabulates their figures of merit.")
    add_model(p)
    add_lqr_weights(p)
    add_place_options(p)
    add_pid_options(p)
    add_run_options(p)
    add_actuator_options(p)
    add_parameters(p)
    p.add_argument("--png", metavar="FILE", help="save responses, moments and the table")
    add_json(p)
    p.set_defaults(func=compare_command)

