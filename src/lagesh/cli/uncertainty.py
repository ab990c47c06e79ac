"""Uncertain parameters: ``robust`` (probability of shimmy along a sweep) and ``map --vary``.

Each command imports what it computes with when it runs (scipy.stats, the
plotting), so that ``lagesh --help`` stays fast.
"""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING

from lagesh.cli.common import (
    add_json,
    add_model,
    add_parameters,
    drive,
    emit_json,
    parameters_from,
)
from lagesh.errors import LageshInputError

if TYPE_CHECKING:  # annotations only: the core is imported when a command runs
    from lagesh.analysis.uncertainty.distributions import CorrelatedNormal, ParameterDistribution
    from lagesh.analysis.uncertainty.robust import RobustSweep
    from lagesh.models import GearParameters

DEFAULT_ROBUST_SWEEP = "V=1:200:200"
#: robust.DEFAULT_SAMPLES and probability_map.DEFAULT_MAP_SAMPLES (not imported here:
#: that would load scipy.stats at start-up).
DEFAULT_SAMPLES = 1024
DEFAULT_MAP_SAMPLES = 256
DEFAULT_SEED = 0
#: The text table shows at most about this many swept values (every n-th).
TABLE_ROWS = 25
DIST_HELP = ("uniform:LO:HI, normal:MEAN:SD (truncated at the parameter's bounds; its mean at "
             "least 4 SD inside them) or pm:P%% (uniform within ±P %% of the current value)")


def add_vary_options(p: argparse.ArgumentParser, *, for_map: bool) -> None:
    """--vary, --samples, --seed (of ``robust``, or of ``map``, where they are optional)."""
    p.add_argument("--vary", action="append", default=[], metavar="NAME=DIST",
                   help="an uncertain parameter (repeatable)"
                   + ("; the map then shows the probability of shimmy at each point" if for_map
                      else "")
                   + f": NAME=DIST, DIST {DIST_HELP}; e.g. --vary k_psi=pm:20%%")
    default = DEFAULT_MAP_SAMPLES if for_map else DEFAULT_SAMPLES
    where = "per grid point" if for_map else "in each of Saltelli's matrices A and B"
    p.add_argument("--samples", type=int, default=None if for_map else default, metavar="N",
                   help=f"Sobol' points {where}, a power of 2 (default {default})")
    p.add_argument("--seed", type=int, default=None if for_map else DEFAULT_SEED, metavar="S",
                   help=f"seed of the Sobol' scrambling (default {DEFAULT_SEED}; the same seed "
                        "gives the same result)")


def _variations(args: argparse.Namespace, params: GearParameters) -> list[ParameterDistribution]:
    from lagesh.analysis.uncertainty.distributions import parse_vary

    return [parse_vary(text, args.model, params) for text in args.vary]


def _num(x: float, digits: int = 4) -> str:
    return f"{x:.{digits}g}" if math.isfinite(x) else "n/a"


def _ordinal(n: int) -> str:
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def _share(p: float) -> str:
    return "0" if p == 0 else "1" if p == 1 else f"{p:.4f}"


def robust_command(args: argparse.Namespace) -> int:
    import numpy as np

    from lagesh.analysis.stability.critical import describe_unstable_intervals
    from lagesh.analysis.sweep import GridAxis
    from lagesh.analysis.uncertainty.robust import (
        CONFIDENCE_METHOD,
        describe_probability,
        iter_robust_sweep,
    )
    m = args.model
    if args.sweep is None and not m.uses("V"):
        raise LageshInputError(f"the {m.name} model has no V: give --sweep NAME=MIN:MAX:N")
    sweep = GridAxis.parse(args.sweep or DEFAULT_ROBUST_SWEEP)
    params = parameters_from(args)
    if sweep.name in [t.partition("=")[0].strip() for t in args.vary]:
        raise LageshInputError(f"{sweep.name} is the swept parameter (--sweep), so it cannot "
                               "also be varied; vary another parameter")
    varied: list[ParameterDistribution | CorrelatedNormal] = []
    if args.vary_from_fit:
        from lagesh.analysis.uncertainty.distributions import read_fit

        fit = read_fit(args.vary_from_fit, m)
        given = {a.partition("=")[0].strip() for a in args.assignments}
        for name in fit.names:
            if name in given:
                raise LageshInputError(f"{name} is fitted in {args.vary_from_fit}, so it cannot "
                                       f"also be --set; drop --set {name}")
        # The deterministic verdict, and the nominal values, are the fit's.
        params = params.replace(**dict(zip(fit.names, fit.mean.tolist())))
        varied.append(fit)
    elif not args.vary:
        raise LageshInputError("the uncertain parameters are required: --vary NAME=DIST "
                               "(repeatable) and/or --vary-from-fit FIT.json")
    varied[:0] = _variations(args, params)
    k = len(varied)
    evaluations = args.samples * (k + 2) * sweep.n
    result = drive(iter_robust_sweep(args.model, params, sweep, varied, args.samples, args.seed),
                   f"robust sweep, {evaluations:,} evaluations")
    if args.csv:
        _write_robust_csv(args.csv, result)
    if args.png:
        from lagesh.plotting.figures import new_figure, save_figure
        from lagesh.plotting.uncertainty import ROBUST_SWEEP_SIZE, draw_robust_sweep

        fig = new_figure(*ROBUST_SWEEP_SIZE)
        draw_robust_sweep(fig, result)
        save_figure(fig, args.png)
    deterministic = (describe_unstable_intervals(result.critical) if result.critical is not None
                     else f"critical values not found: {result.critical_problem}")
    if args.json:
        emit_json(result.as_dict() | {"summary": {"probability": describe_probability(result),
                                                  "deterministic": deterministic}})
        return 0
    name, unit = result.name, result.unit
    print(f"{result.model.title}, robust stability against {name} from {sweep.lo:g} to "
          f"{sweep.hi:g} {unit} ({sweep.n} values)")
    print("  uncertain: " + "; ".join(d.describe() for d in result.varied))
    print(f"  N = {result.samples:,} Sobol' points (seed {result.seed}): probability from "
          f"{result.n_probability:,} samples per value ({CONFIDENCE_METHOD}); "
          f"{result.evaluations:,} model evaluations")
    print(f"  deterministic (current values): {deterministic}")
    print(f"  probability of linear instability: {describe_probability(result)}")
    top = int(result.probability.argmax())
    worst = float(np.nanmax(result.worst_real)) if np.any(np.isfinite(result.worst_real)) \
        else math.nan
    print(("  no sample is unstable at any value" if result.unstable[top] == 0 else
           f"  largest probability {_share(result.probability[top])} at {name} = "
           f"{result.values[top]:.6g} {unit}")
          + f"; worst case over the samples: max Re λ = {_num(worst, 6)} 1/s")
    if result.unanalysable.any():
        print(f"  no equilibrium (counted unstable) in {int(result.unanalysable.sum()):,} samples")
    print(f"  what drives it — Sobol' first-order index of the instability indicator "
          f"(Saltelli), variance-weighted over {name}, with its 95 % interval; total index "
          f"(Jansen) beside it"
          + (" (the fit's correlated parameters as one input, joined by +)"
             if result.correlated else "") + ":")
    width = max(len(s.name) for s in result.sensitivity) + 2
    for s in result.sensitivity:
        if not math.isfinite(s.first_order):
            print(f"    {s.name:<{width}}undefined (the verdict is the same for every sample "
                  f"at every {name})")
            continue
        print(f"    {s.name:<{width}}{s.first_order:6.3f} ± {s.first_order_ci:.3f}   total "
              f"{s.total:6.3f}")
    _print_table(result)
    return 0


def _print_table(result: RobustSweep) -> None:
    n = result.values.size
    stride = max(1, math.ceil(n / TABLE_ROWS))
    rows = list(range(0, n, stride))
    if rows[-1] != n - 1:
        rows.append(n - 1)
    conf = result.confidence
    head = f"{result.name} ({result.unit})" if result.unit else result.name
    worst = [", ".join(f"{k} = {_num(v, 6)}" for k, v in result.worst_sample(i).items())
             for i in rows]
    w = max(len("worst sample"), *(len(t) for t in worst))
    print(f"  {head:>14}  {'P(unstable)':>11}  {'95 % interval':<16}  {'worst max Re λ':>14}  "
          f"{'worst sample':<{w}}  deterministic")
    for i, sample in zip(rows, worst):
        lo, hi = conf[i]
        verdict = "stable" if result.nominal_stable[i] else "unstable"
        print(f"  {result.values[i]:>14.6g}  {_share(result.probability[i]):>11}  "
              f"[{lo:.4f}, {hi:.4f}]  {_num(result.worst_real[i], 6):>14}  {sample:<{w}}  "
              f"{verdict}")
    if stride > 1:
        print(f"  (every {_ordinal(stride)} of {n} values; --csv or --json for all; max Re λ "
              "in 1/s)")


def _write_robust_csv(path: str, result: RobustSweep) -> None:
    from lagesh.export import robust_columns, write_robust_csv, write_table

    if not result.correlated:
        write_robust_csv(path, result)
        return
    # The worst sample one parameter a column (a fit's group has several); the indices one
    # input a column.
    header, columns = robust_columns(result)
    at = header.index("worst_max_real") + 1
    g = len(result.varied)
    names = result.parameter_names
    header[at:at + g] = [f"worst_{n}" for n in names]
    columns[at:at + g] = [result.worst_parameters[:, j] for j in range(len(names))]
    write_table(path, header, columns)


def probability_map_command(args: argparse.Namespace) -> int:
    """``lagesh map … --vary …``: the probability of shimmy over the plane."""
    from lagesh.analysis.sweep import GridAxis
    from lagesh.analysis.uncertainty.probability_map import iter_probability_map

    if args.controller:
        raise LageshInputError("--vary maps the open loop's probability of shimmy: drop --vary "
                               "or --controller")
    if args.bistable or args.bistable_lines is not None or args.workers is not None:
        raise LageshInputError("--bistable is not computed with --vary: drop one of them")
    if args.method not in (None, "routh"):
        raise LageshInputError("--vary classifies every sample by Routh–Hurwitz where it is "
                               "trustworthy, by eigenvalues otherwise: drop "
                               f"--method {args.method}")
    x, y = GridAxis.parse(args.x), GridAxis.parse(args.y)
    params = parameters_from(args)
    axes = (x.name, y.name)
    for text in args.vary:
        name = text.partition("=")[0].strip()
        if name in axes:
            raise LageshInputError(f"{name} is an axis of the map, so it cannot also be varied; "
                                   "vary another parameter")
    varied = _variations(args, params)
    samples = DEFAULT_MAP_SAMPLES if args.samples is None else args.samples
    seed = DEFAULT_SEED if args.seed is None else args.seed
    result = drive(iter_probability_map(args.model, params, x, y, varied, samples, seed),
                   f"probability map, {x.n * y.n * samples:,} evaluations")
    boundary = None
    if args.png or args.json:
        from lagesh.analysis.stability.boundary import map_boundary

        boundary = map_boundary(result.deterministic)
    if args.csv:
        import numpy as np

        from lagesh.export import write_table

        conf = result.confidence.reshape(-1, 2)
        xs = np.tile(x.values, y.n)
        ys = np.repeat(y.values, x.n)
        write_table(args.csv, [x.name, y.name, "probability_unstable", "ci_low", "ci_high",
                               "unstable_samples", "deterministic_stable"],
                    [xs, ys, result.probability.ravel(), conf[:, 0], conf[:, 1],
                     result.unstable.ravel(), result.deterministic.stable.ravel()])
    if args.png:
        from lagesh.plotting.figures import new_figure, save_figure
        from lagesh.plotting.uncertainty import draw_probability_map

        fig = new_figure(9, 6.5)
        draw_probability_map(fig.add_subplot(), result, boundary)
        save_figure(fig, args.png)
    if args.json:
        assert boundary is not None
        emit_json(result.as_dict() | {"boundary": boundary.summary()})
        return 0
    zero, between, one = result.shares()
    print(f"{result.model.name} probability map {x.text()} × {y.text()}, "
          + ", ".join(f"{d.name} = {d.text}" for d in varied)
          + f", N = {samples} Sobol' points per point (seed {seed}): P(shimmy) = 0 at "
          f"{zero:.2f} %, 0 < P < 1 at {between:.2f} %, P = 1 at {one:.2f} % of "
          f"{result.n_points} points; deterministic {result.deterministic.stable_percent:.2f} % "
          "stable")
    if result.unanalysable:
        print(f"  no equilibrium (counted unstable) in {result.unanalysable:,} samples")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "robust", help="probability of shimmy with uncertain parameters, along a sweep",
        description="Robust stability: for each swept value, the probability of linear "
                    "instability over the uncertain parameters (scrambled Sobol' samples, "
                    "with a 95 % Wilson interval), the worst case over the samples (the "
                    "largest real part of the eigenvalues), and the parameters ranked by "
                    "their Sobol' first-order index of the instability indicator. "
                    "The uncertain parameters: --vary (each independent), and/or the "
                    "parameters a lagesh fit estimated, --vary-from-fit.")
    add_model(p)
    add_vary_options(p, for_map=False)
    p.add_argument("--vary-from-fit", metavar="FIT.json",
                   help="vary the parameters a 'lagesh fit --json' document estimated, jointly "
                        "normal with the fit's values, standard errors and correlation: the "
                        "Sobol' points of the group are mapped through the inverse normal CDF "
                        "and the Cholesky factor of the covariance, each parameter truncated "
                        "(not clipped) at its bounds, which every value must keep 4 SD away; "
                        "their deterministic and nominal values are the fit's (do not --set "
                        "them). Correlated parameters have no Sobol' indices of their own (each "
                        "would carry its partners' share): the group is one input, its first-"
                        "order and total indices the group's, named NAME+NAME. Combines with "
                        "--vary for other parameters. Refused: a fit of another model, a "
                        "parameter without a standard error (not identifiable), a correlation "
                        "matrix that is not positive semi-definite (beyond round-off)")
    p.add_argument("--sweep", default=None, metavar="NAME=MIN:MAX:N",
                   help=f"swept parameter, range and values (default {DEFAULT_ROBUST_SWEEP})")
    add_parameters(p)
    p.add_argument("--csv", metavar="FILE", help="write one line per swept value")
    p.add_argument("--png", metavar="FILE", help="save probability, worst case and "
                                                 "sensitivities (.png, .svg or .pdf)")
    add_json(p)
    p.set_defaults(func=robust_command)
