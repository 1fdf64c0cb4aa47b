"""``pacing simulate``: replay a power profile through the model."""

from __future__ import annotations

import argparse
import math

from pacing.cli._common import add_problem_options, clock, unfinished_ride

DT_RANGE_S = (0.001, 1.0)
"""Time steps ``--dt`` accepts [s]: below 1 ms a 4 km ride takes minutes and gigabytes."""


def time_step(text: str) -> float:
    """Parse ``--dt``: a time step in :data:`DT_RANGE_S` [s]."""
    low, high = DT_RANGE_S
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (math.isfinite(value) and low <= value <= high):
        raise argparse.ArgumentTypeError(
            f"{text} s is outside [{low:g}, {high:g}] s (smaller steps take minutes and "
            "gigabytes; the default is 0.05 s)"
        )
    return value


def run(args) -> int:
    """Replay a power profile (the problem's generic one or a file) through the model."""
    from pacing.energy import TauModel
    from pacing.io.problems import load_problem
    from pacing.simulation import simulate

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
        f"{env.air_pressure_pa / 100:.1f} hPa, {env.relative_humidity_pct:g} % RH)"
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
        print(f"  finish {clock(result.finish_time_s)} ({result.finish_time_s:.3f} s)")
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
    for note in result.notes:
        print(f"  note: {note}")
    if args.json or args.csv:
        from pacing.io.results import write_ride_csv, write_ride_json

        if args.json:
            print(f"  wrote {write_ride_json(args.json, result)}")
        if args.csv:
            print(f"  wrote {write_ride_csv(args.csv, result, every_s=0.1)}")
    if args.plot:
        from pacing import plots

        print(f"  wrote {plots.save(plots.simulation_figure(result), args.plot)}")
    if not result.finished:
        raise unfinished_ride(result, "use --continue-generic to ride on with the generic profile")
    return 0


def register(sub) -> None:
    """Add the sub-command to the ``pacing`` command's subparsers."""
    p = sub.add_parser("simulate", help="replay a power profile through the model: splits, W'")
    add_problem_options(p)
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
        type=time_step,
        metavar="S",
        help="time step [s], 0.001 to 1 (default 0.05, RK4 or the paper's explicit steps)",
    )
    p.add_argument("--json", metavar="OUT", help="write the result as JSON")
    p.add_argument("--csv", metavar="OUT", help="write the time series as CSV (every 0.1 s)")
    p.add_argument("--plot", metavar="OUT.png", help="draw power, speed and W' balance")
    p.set_defaults(func=run)
