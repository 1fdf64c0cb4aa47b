"""The ``pacing`` command: a thin layer that parses, calls the library and prints.

Every sub-command reports bad input as one line on stderr and exits with status 2; a solve
or simulation that runs but fails exits with status 1.
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings

import numpy as np

from pacing import __version__

EXIT_BAD_INPUT = 2
EXIT_FAILED = 1


class CommandError(Exception):
    """A failure to report in one line, with the exit status to use."""

    def __init__(self, message: str, status: int = EXIT_FAILED):
        super().__init__(message)
        self.status = status


def _show_warning(message, category, filename, lineno, file=None, line=None):
    print(f"pacing: warning: {message}", file=sys.stderr)


def _add_problem_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--problem",
        metavar="FILE",
        help="problem TOML file or built-in name (default: the built-in 4 km pursuit)",
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="override one problem value, e.g. --set rider.cda_m2=0.19 (repeatable)",
    )


def cmd_track(args) -> int:
    """Print a velodrome's regions and optionally draw it."""
    from pacing.io.problems import load_problem, load_velodrome

    if args.velodrome:
        track = load_velodrome(args.velodrome)
    else:
        track = load_problem(args.problem, args.overrides).velodrome
    print(f"Velodrome {track.name}: lap {track.lap_length_m:g} m on the wheel path")
    if track.source:
        print(f"  source: {track.source}")
    print(
        f"  bend radius {track.bend_radius_m:g} m, transitions {track.transition_length_m:g} m, "
        f"banking {track.straight_banking_deg:g} deg (straights) to "
        f"{track.bend_banking_deg:g} deg (bends)"
    )
    _, _, y = track.layout(2001)
    print(f"  straights {track.straight_length_m:.2f} m, {y.max() - y.min():.2f} m apart")
    print()
    print(f"  {'region':<26}{'start [m]':>10}{'length [m]':>12}{'banking [deg]':>15}")
    for label, start, length, bank in track.summary():
        print(f"  {label:<26}{start:>10.2f}{length:>12.2f}{bank:>15.1f}")
    if args.plot:
        from pacing import plots

        path = plots.save(plots.track_figure(track), args.plot)
        print(f"\nwrote {path}")
    return 0


def _clock(seconds: float, digits: int = 3) -> str:
    """``m:ss.sss`` for a time in seconds (``digits`` decimals)."""
    minutes, rest = divmod(round(seconds, digits), 60.0)
    return f"{int(minutes)}:{rest:0{3 + digits}.{digits}f}"


def cmd_simulate(args) -> int:
    """Replay a power profile (the problem's generic one or a file) through the model."""
    from pacing.energy import TauModel
    from pacing.io.problems import load_problem
    from pacing.simulate import simulate

    problem = load_problem(args.problem, args.overrides)
    power = None
    if args.power:
        from pacing.io.power import read_power_file

        power = read_power_file(args.power)
    tau = {"skiba2012": TauModel.SKIBA_2012, "bartram2018": TauModel.BARTRAM_2018}[args.tau]
    result = simulate(
        problem,
        power,
        dt=args.dt,
        paper=args.paper,
        continue_with_generic=args.continue_generic,
        tau_model=tau,
        tau_s=args.tau_s,
    )

    env = problem.environment
    print(f"Problem {problem.name}: {problem.event.distance_m:g} m on {problem.velodrome.name}")
    print(f"  power: {result.power_source}")
    mode = (
        f"paper procedure (explicit, {result.dt_s:g} s steps, no pedalling limit)"
        if args.paper
        else f"RK4, {result.dt_s:g} s steps ({result.backend})"
    )
    print(f"  mode: {mode}")
    print(
        f"  air density {result.air_density_kg_m3:.4f} kg/m^3 ({env.temperature_c:g} degC, "
        f"{env.air_pressure_pa:.0f} Pa, {env.relative_humidity_pct:g} % RH)"
    )
    print()
    print(
        f"  {'lap':>4}{'distance [m]':>14}{'lap time [s]':>14}{'time [s]':>11}"
        f"{'speed [km/h]':>14}{'power [W]':>11}"
    )
    for lap in result.laps:
        print(
            f"  {lap.number:>4}{lap.distance_m:>14.1f}{lap.lap_time_s:>14.3f}{lap.time_s:>11.3f}"
            f"{lap.mean_wheel_speed_kmh:>14.2f}{lap.mean_power_w:>11.1f}"
        )
    print()
    if result.finished:
        print(f"  finish {_clock(result.finish_time_s)} ({result.finish_time_s:.3f} s)")
    else:
        print(
            f"  not finished: {result.distance_reached_m:,.1f} m of {result.distance_m:,.0f} m "
            f"at {result.time_reached_s:.1f} s"
        )
    print(f"  mean power {result.mean_power_w:.1f} W")
    for label, low in (
        ("W' lowest (differential)", result.w_prime_minimum),
        ("W' lowest (integral)", result.w_prime_minimum_integral),
    ):
        tau_note = f", tau {low.tau_s:.0f} s" if low.tau_s is not None else ""
        print(
            f"  {label}: {low.balance_j:,.0f} J ({100 * low.fraction_used:.0f} % used) at "
            f"{low.time_s:.1f} s, {low.distance_m:,.0f} m{tau_note}"
        )
    print(
        f"  pedalling limit: {result.clipped_time_s:.2f} s clipped, "
        f"{result.clipped_energy_j:,.0f} J not delivered"
    )
    friction = problem.bike.lateral_friction
    if result.slip:
        worst = max(result.slip, key=lambda x: abs(x.peak_ratio))
        print(
            f"  slip: {len(result.slip)} stretch(es), first at {result.slip[0].start_m:.0f} m, "
            f"worst |ratio| {abs(worst.peak_ratio):.2f} > {friction:g} at {worst.peak_at_m:.0f} m"
        )
    else:
        print(f"  slip: none (|eq. 17 ratio| <= {friction:g})")
    for path, write in ((args.json, result.write_json), (args.csv, result.write_csv)):
        if path:
            print(f"  wrote {write(path)}")
    if args.plot:
        from pacing import plots
        from pacing.plots_ride import simulation_figure

        print(f"  wrote {plots.save(simulation_figure(result, problem), args.plot)}")
    if not result.finished:
        raise CommandError(
            f"the ride ends after {result.distance_reached_m:,.1f} m of "
            f"{result.distance_m:,.0f} m (use --continue-generic to ride on with the generic "
            f"profile)"
        )
    return 0


def _print_problem_header(problem) -> None:
    r, b, e, v = problem.rider, problem.bike, problem.environment, problem.velodrome
    print(
        f"Problem {problem.name}: {problem.event.distance_m:g} m "
        f"{'standing' if problem.event.standing_start else 'flying'} start on {v.name} "
        f"({v.lap_length_m:g} m lap)"
    )
    print(
        f"  rider {r.mass_kg:g} kg, CdA {r.drag_area_m2:.3f} m^2, CP {r.cp_w:g} W, "
        f"W' {r.w_prime_j / 1000:g} kJ, peak {r.peak_power_w:g} W at {r.optimal_cadence_rpm:g} rpm"
    )
    print(
        f"  bike {b.mass_kg:g} kg, {b.chainring_teeth}x{b.sprocket_teeth} "
        f"({b.development_m:.2f} m), efficiency {100 * b.efficiency:.2f} %, "
        f"mu_R {b.rolling_resistance:g}"
    )
    print(
        f"  air {e.air_density:.4f} kg/m^3 ({e.temperature_c:g} degC, "
        f"{e.air_pressure_pa / 100:.1f} hPa, {e.relative_humidity_pct:g} % RH)"
    )


def cmd_optimize(args) -> int:
    """Find the fastest pacing for a problem and print the plan a coach can ride to."""
    from pacing.io.problems import load_problem
    from pacing.io.results import write_json, write_series_csv
    from pacing.optimize import Collocation, PacingOptimizer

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
    _print_problem_header(problem)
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
            f"{_clock(t, 1):>12}{mean_power:8.0f}{speed:8.1f}"
        )
        previous_t, previous_d = t, dist
    duration = result.finish_time_s
    mean_power = np.trapezoid(s["power_w"], s["time_s"]) / duration
    peak = int(np.argmax(s["power_w"]))
    print()
    print(
        f"  finish {_clock(duration)} ({duration:.3f} s), mean power {mean_power:.0f} W, "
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
        keys = (
            "time_s",
            "distance_m",
            "power_w",
            "speed_com_mps",
            "speed_wheel_mps",
            "lean_deg",
            "w_prime_balance_j",
            "cadence_rpm",
            "power_limit_w",
        )
        print(f"  wrote {write_series_csv(args.csv, {k: s[k] for k in keys})}")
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


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``pacing`` command."""
    parser = argparse.ArgumentParser(
        prog="pacing",
        description="Optimal pacing and simulation of track-cycling pursuits "
        "(Lukes, Hart & Haake 2012 model).",
    )
    parser.add_argument("--version", action="version", version=f"pacing {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("track", help="show a velodrome's regions and plan view")
    p.add_argument("--velodrome", metavar="NAME|FILE", help="built-in velodrome name or TOML")
    _add_problem_options(p)
    p.add_argument("--plot", metavar="OUT.png", help="draw the lap to this file")
    p.set_defaults(func=cmd_track)

    p = sub.add_parser("simulate", help="replay a power profile through the model: splits, W'")
    _add_problem_options(p)
    p.add_argument(
        "--power", metavar="FILE", help="power file (FIT or CSV); default: the generic profile"
    )
    p.add_argument(
        "--paper",
        action="store_true",
        help="the paper's explicit procedure (0.05 s, primed 0.05 m/s, no pedalling limit)",
    )
    p.add_argument(
        "--continue-generic",
        action="store_true",
        help="if the power file ends early, ride on with the generic profile",
    )
    p.add_argument(
        "--tau",
        choices=("skiba2012", "bartram2018"),
        default="skiba2012",
        help="recovery time constant of the integral W' model (default: skiba2012)",
    )
    p.add_argument(
        "--tau-s", type=float, metavar="S", help="a fitted recovery time constant [s] instead"
    )
    p.add_argument(
        "--dt",
        type=float,
        metavar="S",
        help="time step [s] (default 0.05, RK4 or the paper's explicit steps)",
    )
    p.add_argument("--json", metavar="OUT", help="write the result as JSON")
    p.add_argument("--csv", metavar="OUT", help="write the time series as CSV (every 0.1 s)")
    p.add_argument("--plot", metavar="OUT.png", help="draw power, speed and W' balance")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("optimize", help="find the fastest pacing and print the lap schedule")
    _add_problem_options(p)
    p.add_argument("--intervals", type=int, metavar="N", help="collocation intervals (160)")
    p.add_argument("--degree", type=int, metavar="D", help="collocation points per interval (3)")
    p.add_argument("--scheme", choices=("radau", "legendre"), help="collocation points (radau)")
    p.add_argument("--max-iterations", type=int, metavar="N", help="IPOPT iteration limit (1000)")
    p.add_argument("--json", metavar="OUT", help="write the result as JSON")
    p.add_argument("--csv", metavar="OUT", help="write the optimal trajectory as CSV")
    p.add_argument("--plot", metavar="OUT.png", help="draw power, speed, lean and W' balance")
    p.add_argument("--verbose", action="store_true", help="show IPOPT's iterations")
    p.set_defaults(func=cmd_optimize)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``pacing`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            # Every warning the library raises becomes one "pacing: warning:" line.
            warnings.simplefilter("always")
            warnings.showwarning = _show_warning
            return args.func(args)
    except CommandError as exc:
        print(f"pacing: error: {exc}", file=sys.stderr)
        return exc.status
    except (ValueError, OSError) as exc:
        print(f"pacing: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("pacing: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
