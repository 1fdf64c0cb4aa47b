"""``pacing optimize``: the fastest pacing and the lap schedule."""

from __future__ import annotations

import math
import warnings

import numpy as np

from pacing.cli._common import CommandError, add_problem_options, clock, print_problem_header


def run(args) -> int:
    """Find the fastest pacing for a problem and print the plan a coach can ride to."""
    from pacing.io.problems import load_problem
    from pacing.io.results import write_json, write_series_csv
    from pacing.optimize import SERIES_KEYS, Collocation, PacingOptimizer

    problem = load_problem(args.problem, args.overrides)
    settings = {
        "intervals": args.intervals,
        "degree": args.degree,
        "scheme": args.scheme,
        "max_iterations": args.max_iterations,
    }
    method = Collocation(**{k: v for k, v in settings.items() if v is not None})
    with warnings.catch_warnings():
        # A failed solve is reported below as the command's error, not twice.
        warnings.filterwarnings("ignore", message="optimisation failed")
        result = PacingOptimizer(problem, method, verbose=args.verbose).solve()
    print_problem_header(problem)
    s = result.series
    print()
    print(
        f"  {'lap':>5}{'distance':>10}{'half lap':>10}{'lap':>9}{'cumulative':>12}"
        f"{'power':>8}{'speed':>8}"
    )
    print(f"  {'':>5}{'[m]':>10}{'[s]':>10}{'[s]':>9}{'[m:ss.s]':>12}{'[W]':>8}{'[km/h]':>8}")
    previous_t, previous_d = 0.0, 0.0
    for row in result.lap_schedule():
        t, dist = row["cumulative_s"], row["distance_m"]
        inside = (s["time_s"] >= previous_t) & (s["time_s"] <= t)
        energy = np.trapezoid(s["power_w"][inside], s["time_s"][inside])
        mean_power = energy / (t - previous_t)
        speed = (dist - previous_d) / (t - previous_t) * 3.6
        lap_text = f"{row['lap_s']:9.2f}" if not math.isnan(row["lap_s"]) else " " * 9
        print(
            f"  {row['lap']:5.1f}{dist:10.0f}{row['half_lap_s']:10.2f}{lap_text}"
            f"{clock(t, 1):>12}{mean_power:8.0f}{speed:8.1f}"
        )
        previous_t, previous_d = t, dist
    duration = result.finish_time_s
    mean_power = np.trapezoid(s["power_w"], s["time_s"]) / duration
    peak = int(np.argmax(s["power_w"]))
    print()
    print(
        f"  finish {clock(duration)} ({duration:.3f} s), mean power {mean_power:.0f} W, "
        f"mean speed {problem.event.distance_m / duration * 3.6:.2f} km/h"
    )
    print(
        f"  start: peak {s['power_w'][peak]:.0f} W at {s['time_s'][peak]:.1f} s "
        f"({s['cadence_rpm'][peak]:.0f} rpm), pedalling limit binding for the first "
        f"{_binding_time(s):.1f} s"
    )
    w = s["w_prime_balance_j"]
    empty = np.flatnonzero(w < 0.01 * problem.rider.w_prime_j)
    when = f"empty from {s['distance_m'][empty[0]]:.0f} m" if empty.size else "not emptied"
    print(f"  W' balance at the line {w[-1]:.0f} J ({when})")
    sol = result.solver
    print(
        f"  solver: {sol.status}, {sol.iterations} iterations, build {sol.build_s:.2f} s, "
        f"solve {sol.solve_s:.2f} s"
    )
    for note in result.warnings:
        print(f"  warning: {note}")
    if args.json:
        print(f"  wrote {write_json(args.json, result.to_dict())}")
    if args.csv:
        print(f"  wrote {write_series_csv(args.csv, {k: s[k] for k in SERIES_KEYS})}")
    if args.plot:
        from pacing import plots

        print(f"  wrote {plots.save(plots.ride_figure(result, problem), args.plot)}")
    if not result.success:
        raise CommandError(
            f"optimisation failed: IPOPT says {sol.status} after {sol.iterations} iterations"
            + (" (last iterate written to the JSON file)" if args.json else "")
        )
    return 0


def _binding_time(series) -> float:
    """How long from the gun power stays at the pedalling limit [s]."""
    at_limit = series["power_w"] >= 0.999 * series["power_limit_w"]
    at_limit[0] = True
    off = np.flatnonzero(~at_limit)
    return float(series["time_s"][off[0]]) if off.size else float(series["time_s"][-1])


def register(sub) -> None:
    """Add the sub-command to the ``pacing`` command's subparsers."""
    p = sub.add_parser("optimize", help="find the fastest pacing and print the lap schedule")
    add_problem_options(p)
    p.add_argument("--intervals", type=int, metavar="N", help="collocation intervals (160)")
    p.add_argument("--degree", type=int, metavar="D", help="collocation points per interval (3)")
    p.add_argument("--scheme", choices=("radau", "legendre"), help="collocation points (radau)")
    p.add_argument("--max-iterations", type=int, metavar="N", help="IPOPT iteration limit (1000)")
    p.add_argument("--json", metavar="OUT", help="write the result as JSON")
    p.add_argument("--csv", metavar="OUT", help="write the optimal trajectory as CSV")
    p.add_argument("--plot", metavar="OUT.png", help="draw power, speed, lean and W' balance")
    p.add_argument("--verbose", action="store_true", help="show IPOPT's iterations")
    p.set_defaults(func=run)
