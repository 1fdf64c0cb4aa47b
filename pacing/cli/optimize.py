"""``pacing optimize``: the fastest pacing and the lap schedule."""

from __future__ import annotations

import argparse
import math
import warnings

from pacing.cli._common import (
    CommandError,
    add_output_options,
    add_problem_options,
    figure_writer,
    integer_in,
    print_problem_header,
    solver_line,
    write_outputs,
    write_ride_outputs,
)
from pacing.cli._target import add_target_options, check_target, has_target, solve_target
from pacing.cli.team import add_order_option, add_turns_option, add_turns_out_option

INTERVALS = (16, 20000)
"""Range of ``--intervals``: :class:`pacing.optimal.collocation.Collocation`'s ``intervals``."""
BLOCK_LAPS = (0, 10000)
"""Range of ``--block-laps``: :class:`pacing.optimal.collocation.Collocation`'s ``block_laps``."""
DEGREES = (1, 9)
"""Range of ``--degree``: :class:`pacing.optimal.collocation.Collocation`'s ``degree``."""
ITERATIONS = (1, 100000)
"""Range of ``--max-iterations``: :class:`pacing.optimal.settings.IpoptSettings`'s limit."""
AUTO_HELP = (
    "auto (default): if it is cached, else the VM for a short event, compiled on a miss for "
    "a long one (at once, or beside a middle one's first solve) and a team pursuit"
)


def run(args) -> int:
    """Find the fastest pacing for a problem and print the plan a coach can ride to."""
    from pacing.io.problems import load_problem

    problem = load_problem(args.problem, args.overrides)
    check_target(args, problem)
    _check_team(args, problem)
    if problem.team is not None:
        from pacing.cli.team import run_optimize

        return run_optimize(args, problem, _settings(args)[0])
    if has_target(args):
        return _run_target(args, problem)
    result = _solve(args, problem)
    print_problem_header(problem)
    _print_laps(result)
    _print_summary(result)
    _write_outputs(args, result)
    if not result.success:
        sol = result.solver
        raise CommandError(
            f"optimisation failed: IPOPT says {sol.status} after {sol.iterations} iterations"
            + (" (last iterate written to the JSON file)" if args.json else "")
        )
    return 0


def _check_team(args, problem) -> None:
    """Bad input (exit 2): ``--turns``/``--order``/``--turns-out`` without a team."""
    from pacing.cli.team import _order, needs_team, team_plan

    if problem.team is None:
        team_plan(args, problem), _order(args, problem)  # their own bad-input errors
        if args.turns_out is not None:
            needs_team(problem, "--turns-out")


def _settings(args):
    """The mesh and IPOPT settings the arguments give."""
    from pacing.optimal.optimizer import IpoptSettings

    method = mesh_method(args)
    ipopt = IpoptSettings(
        compile=args.compile,
        **({} if args.max_iterations is None else {"max_iterations": args.max_iterations}),
    )
    return method, ipopt


def _solve(args, problem):
    """The optimal pacing, with the mesh and IPOPT settings the arguments give."""
    from pacing.api import optimize

    method, ipopt = _settings(args)
    with warnings.catch_warnings():
        # A failed solve is reported as the command's error, not twice.
        warnings.filterwarnings("ignore", message="optimisation failed")
        return optimize(problem, method, solver=ipopt, verbose=args.verbose)


def _run_target(args, problem) -> int:
    """``--target-time`` / ``--target-distance``: the target block and the plan's laps."""
    method, ipopt = _settings(args)
    target = solve_target(args, problem, method=method, solver=ipopt)
    print_problem_header(problem)
    _print_target(target)
    _print_laps(target.plan)
    _print_summary(target.plan)
    _write_target_outputs(args, target)
    failed = [f"{name}: {r.solver.status}" for name, r in target.rides.items() if not r.success]
    if failed:
        raise CommandError(
            f"optimisation failed ({'; '.join(failed)})"
            + (" (last iterates written to the JSON file)" if args.json else "")
        )
    return 0


def _print_target(target) -> None:
    """The target, the optimum, the W' the plan leaves and the CP and W' the target takes."""
    from pacing.ride import clock

    r = target.plan.problem.rider
    if target.kind == "time":
        goal = f"{clock(target.target)} ({target.target:.3f} s)"
        best = f"{clock(target.optimum.finish_time_s)} ({target.optimum.finish_time_s:.3f} s)"
    else:
        goal, best = f"{target.target:.1f} m", f"{target.optimum.finish_distance_m:.1f} m"
    print()
    print(f"  target {goal}; the optimum: {best}")
    print(
        f"  target plan: W' margin {target.margin_j:.0f} J (its lowest W' balance, W' left at "
        f"the line {target.w_prime_left_j:.0f} J of {r.w_prime_j:.0f} J), never below "
        f"{target.floor_w:.0f} W after the start (but where the legs give less)"
    )
    print(
        f"  required CP {target.required_cp_w:.1f} W (with W' {r.w_prime_j:.0f} J; "
        f"the rider's {r.cp_w:g} W)"
    )
    print(
        f"  required W' {target.required_w_prime_j:.0f} J (at CP {r.cp_w:g} W; "
        f"the rider's {r.w_prime_j:.0f} J)"
    )
    times = ", ".join(f"{k} {v.solver.solve_s:.2f} s" for k, v in target.rides.items())
    print(f"  solves: {times}")
    for note in target.notes():
        print(f"  note: {note}")


def _write_target_outputs(args, target) -> None:
    """As :func:`_write_outputs` for the target plan; ``--json`` adds the ``target`` block."""
    from pacing.io.results import write_json, write_ride_csv

    plan = target.plan
    write_outputs(
        args,
        json=lambda path: write_json(
            path, {**plan.to_dict(), "target": target.to_dict()}, kind="optimize-target"
        ),
        csv=lambda path: write_ride_csv(path, plan),
        plot=figure_writer("ride_figure", plan),
    )


def _print_laps(result) -> None:
    """The lap schedule: half-lap and lap times, cumulative clock, power and speed."""
    from pacing.ride import clock

    print()
    mass = result.problem.rider.mass_kg
    print(
        f"  {'lap':>5}{'distance':>10}{'half lap':>10}{'lap':>9}{'cumulative':>12}"
        f"{'power':>8}{'':>8}{'speed':>8}"
    )
    print(
        f"  {'':>5}{'[m]':>10}{'[s]':>10}{'[s]':>9}{'[m:ss.s]':>12}{'[W]':>8}{'[W/kg]':>8}"
        f"{'[km/h]':>8}"
    )
    for row in result.lap_table():
        lap_text = f"{row['lap_s']:9.2f}" if not math.isnan(row["lap_s"]) else " " * 9
        print(
            f"  {row['lap']:5.1f}{row['distance_m']:10.0f}{row['half_lap_s']:10.2f}{lap_text}"
            f"{clock(row['cumulative_s'], 1):>12}{row['mean_power_w']:8.0f}"
            f"{row['mean_power_w'] / mass:8.1f}{row['mean_speed_kmh']:8.1f}"
        )


def _print_summary(result) -> None:
    """Finish, the start, W' at the line, the solver's work and the warnings."""
    summary = result.summary()
    print()
    timed = "timed_" if result.timed_from_m else ""  # a run-up's means are not the result's
    print(f"  {_headline(result)}, mean power {summary[timed + 'mean_power_w']:.0f} W, mean "
          f"speed {summary[timed + 'mean_speed_kmh']:.2f} km/h")  # fmt: skip
    print(
        f"  start: peak {summary['peak_power_w']:.0f} W at {summary['peak_time_s']:.1f} s "
        f"({summary['peak_cadence_rpm']:.0f} rpm), pedalling limit binding for the first "
        f"{summary['limit_binding_s']:.1f} s"
    )
    empty = summary["w_prime_empty_from_m"]
    when = f"empty from {empty:.0f} m" if empty is not None else "not emptied"
    print(f"  W' balance at the line {summary['w_prime_final_j']:.0f} J ({when})")
    print(solver_line(result.solver))
    for note in result.warnings:
        print(f"  warning: {note}")


def _headline(result) -> str:
    """The event's result: the distance at the gun, the timed distance, or the finish."""
    from pacing.ride import clock

    event = result.problem.event
    if event.time_limited:
        return (
            f"distance at the gun ({clock(result.finish_time_s)}) {result.finish_distance_m:.1f} m"
        )
    if result.timed_from_m:
        return (
            f"timed {event.distance_m:g} m {result.timed_s:.3f} s (from the line at "
            f"{result.timed_from_m:g} m, crossed at {result.timed_from_s:.2f} s after the "
            f"run-up)"
        )
    return f"finish {clock(result.finish_time_s)} ({result.finish_time_s:.3f} s)"


def _write_outputs(args, result) -> None:
    """``--json`` (the result), ``--csv`` (the optimal trajectory) and ``--plot``."""
    write_ride_outputs(args, result, "ride_figure")


def mesh_method(args):
    """The :class:`Collocation` of ``--intervals``, ``--degree``, ``--scheme``, ``--block-laps``."""
    from pacing.optimal.collocation import Collocation

    settings = {
        "intervals": args.intervals,
        "degree": args.degree,
        "scheme": args.scheme,
        "block_laps": args.block_laps,
    }
    return Collocation(**{k: v for k, v in settings.items() if v is not None})


def add_mesh_options(p: argparse.ArgumentParser) -> None:
    """Add ``--intervals``, ``--degree``, ``--scheme`` and ``--block-laps`` (a Collocation's)."""
    p.add_argument(
        "--intervals",
        type=integer_in(*INTERVALS, "collocation intervals"),
        metavar="N",
        help=f"collocation intervals, {INTERVALS[0]} to {INTERVALS[1]} (160)",
    )
    p.add_argument(
        "--degree",
        type=integer_in(*DEGREES, "collocation points per interval"),
        metavar="D",
        help=f"collocation points per interval, {DEGREES[0]} to {DEGREES[1]} (3)",
    )
    p.add_argument("--scheme", choices=("radau", "legendre"), help="collocation points (radau)")
    p.add_argument(
        "--block-laps",
        type=integer_in(*BLOCK_LAPS, "laps a block of a long race's middle"),
        metavar="N",
        help="a long race's middle laps in blocks of at most N, each solved as its middle lap "
        "(12); 0: every lap on the mesh",
    )


def add_compile_option(p: argparse.ArgumentParser, auto: str = AUTO_HELP) -> None:
    """Add ``--compile {auto,yes,no}`` (:class:`IpoptSettings`'s ``compile``)."""
    p.add_argument(
        "--compile",
        choices=("auto", "yes", "no"),
        default="auto",
        help=f"evaluate the NLP as compiled code from the cache: {auto}; yes: compile it on a "
        "miss (seconds, once; see pacing cache); no: CasADi's VM",
    )


def register(sub) -> None:
    """Add the sub-command to the ``pacing`` command's subparsers."""
    p = sub.add_parser("optimize", help="find the fastest pacing and print the lap schedule")
    add_problem_options(p)
    add_mesh_options(p)
    p.add_argument(
        "--max-iterations",
        type=integer_in(*ITERATIONS, "IPOPT iterations"),
        metavar="N",
        help=f"IPOPT iteration limit, {ITERATIONS[0]} to {ITERATIONS[1]} (1000)",
    )
    add_compile_option(p)
    add_output_options(
        p,
        json="write the result as JSON",
        csv="write the optimal trajectory as CSV",
        plot="draw power, speed, lean and W' balance",
    )
    add_turns_option(p, "ride this plan instead of searching for the fastest")
    add_turns_out_option(p)
    add_order_option(p)
    add_target_options(p, "print")
    p.add_argument("--verbose", action="store_true", help="show IPOPT's iterations")
    p.set_defaults(func=run)
