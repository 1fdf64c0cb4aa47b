"""The team pursuit at the command line: the squad, the turn plan and each rider's W'.

``pacing optimize`` and ``pacing simulate`` call these when the problem has a ``[team]``
(:class:`pacing.problem.Team`); the numbers come from a :class:`pacing.team.result.TeamPacing`
(or a simulated team ride with the same ``turns`` and ``riders``).
"""

from __future__ import annotations

import dataclasses
import math
import warnings

__all__ = [
    "add_order_option",
    "add_speed_option",
    "add_turns_option",
    "add_turns_out_option",
    "coached_ride",
    "half_lap_times",
    "kept_plan",
    "needs_team",
    "print_changes",
    "print_team_finish",
    "print_team_riders",
    "print_turn_plan",
    "run_optimize",
    "run_simulate",
    "team_plan",
    "turn_schedule",
]


def add_turns_option(parser, what: str) -> None:
    """``--turns PLAN.csv``: a coach's turn plan (:mod:`pacing.io.turns`)."""
    parser.add_argument(
        "--turns",
        metavar="PLAN.csv",
        help=f"a team pursuit's turn plan, one row per turn: rider,laps[,pull_off]"
        f"[,lap_time_s] ({what})",
    )


def add_turns_out_option(parser) -> None:
    """``--turns-out PLAN.csv``: write the plan found in the ``--turns`` format."""
    parser.add_argument(
        "--turns-out",
        metavar="PLAN.csv",
        help="a team pursuit: write the plan ridden (the best found, or --turns's) as a --turns "
        "file, each turn's lap_time_s the time the optimum takes over it (the first turn's "
        "with the standing start)",
    )


def coached_ride(args, problem):
    """The ride of ``--turns``'s schedule when the file gives lap times, else None.

    A coach's lap times are a schedule on the clock: the ride is the schedule ridden by the
    simulation (:func:`pacing.team.simulation.simulate_team`, the marks met wherever the
    riders can), not the plan's optimum. Without them (or without ``--turns``) None: the
    command rides the plan's optimum.
    """
    schedule = turn_schedule(args, problem)
    if schedule is None or schedule.lap_times_s is None:
        return None
    from pacing.team.simulation import simulate_team

    times = half_lap_times(problem, schedule.plan, schedule.lap_times_s)
    return simulate_team(problem, schedule.plan, half_lap_times_s=times)


def needs_team(problem, flag: str) -> None:
    """Bad input (ValueError, exit 2) if ``flag`` is given for a problem without a team."""
    if problem.team is None:
        raise ValueError(
            f"{flag} is for a team pursuit; problem {problem.name!r} has no [team] table "
            "(try --problem team-pursuit)"
        )


def turn_schedule(args, problem):
    """The :class:`pacing.io.turns.TurnSchedule` of ``--turns``, or None without it.

    Bad input (ValueError, exit 2) for a problem without a team, or a plan file it refuses.
    """
    if getattr(args, "turns", None) is None:
        return None
    needs_team(problem, "--turns")
    from pacing.io.turns import read_turn_plan

    return read_turn_plan(args.turns, problem)


def team_plan(args, problem):
    """The :class:`pacing.problem.TurnPlan` of ``--turns`` (:func:`turn_schedule`), or None."""
    schedule = turn_schedule(args, problem)
    return None if schedule is None else schedule.plan


def add_order_option(parser) -> None:
    """``--order A,B,C,D``: search the turns for one starting order only."""
    parser.add_argument(
        "--order",
        metavar="NAMES",
        help="a team pursuit's starting line, leader first (comma-separated rider names): "
        "search its turns and pull-off only, not the other orders",
    )


def _order(args, problem) -> tuple[int, ...] | None:
    """The rider indices of ``--order`` (bad input unless it names every rider once)."""
    if getattr(args, "order", None) is None:
        return None
    needs_team(problem, "--order")
    if getattr(args, "turns", None) is not None:
        raise ValueError("--turns gives the order already; leave out --order")
    names = [n.strip() for n in args.order.split(",")]
    team = problem.team.names
    if sorted(names) != sorted(team):
        raise ValueError(
            f"--order must name each rider of the team once ({', '.join(team)}), got {args.order!r}"
        )
    return tuple(team.index(n) for n in names)


def _solve(args, problem, method, ipopt):
    """The ride of ``--turns``'s plan, or the search's best (of ``--order`` alone, if given)."""
    from pacing.api import team_optimum
    from pacing.cli._progress import SearchMeter

    order, plan = _order(args, problem), team_plan(args, problem)
    meter = SearchMeter()
    try:
        return team_optimum(problem, method, solver=ipopt, plan=plan, order=order, progress=meter)
    finally:
        meter.close()  # the next line (an error, "interrupted") starts on a line of its own


def run_optimize(args, problem, method) -> int:
    """``pacing optimize`` for a team: the best plan (or ``--turns``'s), printed and written."""
    from pacing.cli._common import CommandError, print_problem_header
    from pacing.team.optimizer import TEAM_SETTINGS

    ipopt = dataclasses.replace(
        TEAM_SETTINGS, verbose=args.verbose, compile=getattr(args, "compile", None) or "auto"
    )
    if args.max_iterations is not None:
        ipopt = dataclasses.replace(ipopt, max_iterations=args.max_iterations)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="optimisation failed")
        result, search, reused = _reused_or_solved(args, problem, method, ipopt)
    print_problem_header(problem, result.finish_rider)
    print_turn_plan(result)
    print_team_riders(result)
    print_team_finish(result)
    if search is not None:
        print(
            f"  search: {search.solves} plans solved in {search.wall_s:.1f} s "
            f"(build {search.build_s:.1f} s)"
        )
    if reused is not None:
        print(
            f"  search: the plan an identical search found ({reused.solves} plans in "
            f"{reused.wall_s:.1f} s, {reused.finish_time_s:.3f} s), from the cache and solved again"
        )
    _write(args, result)
    if not result.success:
        sol = result.solver
        raise CommandError(
            f"optimisation failed: IPOPT says {sol.status} after {sol.iterations} iterations"
        )
    if getattr(args, "turns_out", None) is not None:
        from pacing.io.turns import write_turn_plan

        print(f"  wrote {write_turn_plan(args.turns_out, result)}")
    return 0


def _reused_or_solved(args, problem, method, ipopt):
    """``_solve``'s ride and search, or the plan an identical search found, solved again.

    Without ``--turns`` the search's best plan is kept in the cache under the hash of what
    fixes it (:func:`pacing.io.searches.search_key`); a hit solves that one plan (no
    search) and returns it with the stored search's figures: ``(ride, None, cached)``.
    """
    if getattr(args, "turns", None) is not None:
        return (*_solve(args, problem, method, ipopt), None)
    from pacing.api import team_optimum
    from pacing.io.searches import read_search, search_key, write_search

    key = search_key(problem, method, ipopt, _order(args, problem))
    cached = read_search(key, problem)
    if cached is not None:
        ride, _ = team_optimum(problem, method, solver=ipopt, plan=cached.plan)
        if ride.success:
            return ride, None, cached
    result, search = _solve(args, problem, method, ipopt)
    if search is not None and result.success:
        write_search(key, search)
    return result, search, None


def kept_plan(args, problem):
    """``--turns``'s plan; without it, for a team, the plan an identical search kept, or None.

    ``pacing report``, ``export`` and ``sensitivity`` then solve that one plan instead of
    searching again: the key is the one ``pacing optimize`` with its default mesh and solver
    keeps its search under (:func:`pacing.io.searches.search_key`).
    """
    plan = team_plan(args, problem)
    if plan is not None or problem.team is None:
        return plan
    from pacing.io.searches import read_search, search_key
    from pacing.optimal.collocation import Collocation
    from pacing.team.optimizer import TEAM_SETTINGS

    key = search_key(problem, Collocation(), TEAM_SETTINGS, _order(args, problem))
    cached = read_search(key, problem)
    return None if cached is None else cached.plan


def half_lap_times(problem, plan, lap_times_s) -> list[float]:
    """Each half lap's target [s] of a plan's lap times, read as a schedule on the clock.

    Turn k ends on the clock at the sum over turns 1..k of their laps times their lap time
    (the first turn's with the standing start); between turn ends the clock runs evenly
    with the distance, and each half lap's target is the clock's time over it, so the
    schedule's marks (a turn's end, the finish) are where the file puts them.
    """
    import numpy as np

    from pacing.team.schedule import plan_laps

    turns = plan_laps(problem, plan)
    ends = np.array([0.0, *(to for _, _, to in turns)])
    clock = np.concatenate([[0.0], np.cumsum(np.diff(ends) * np.asarray(lap_times_s))])
    count = math.ceil(2 * problem.event.distance_m / problem.velodrome.lap_length_m - 1e-9)
    marks = np.minimum(0.5 * np.arange(count + 1), ends[-1])
    return [float(x) for x in np.diff(np.interp(marks, ends, clock))]


def _target(args, problem, plan, lap_times_s) -> dict:
    """``simulate_team``'s target: the plan's lap times, or ``--speed``; bad input if both."""
    speed = getattr(args, "speed", None)
    if lap_times_s is not None and speed is not None:
        raise ValueError(f"{args.turns} gives lap_time_s already; leave out --speed")
    if lap_times_s is not None:
        return {"half_lap_times_s": half_lap_times(problem, plan, lap_times_s)}
    if speed is None:
        raise ValueError(
            f"{args.turns}: a plan to simulate needs a target: a lap_time_s column, or --speed"
        )
    return {"speed_kmh": speed}


def run_simulate(args, problem) -> int:
    """``pacing simulate --turns``: ride a coach's plan, each rider's power and W' checked."""
    from pacing.cli._common import print_problem_header, unfinished_ride
    from pacing.team.simulation import simulate_team

    if args.power or args.paper or args.tau != "skiba2012" or args.tau_s is not None:
        raise ValueError(
            "--turns simulates a team's plan (differential W' model, RK4); leave out --power, "
            "--paper, --tau and --tau-s"
        )
    schedule = turn_schedule(args, problem)
    plan = schedule.plan
    step = {} if args.dt is None else {"dt": args.dt}
    target = _target(args, problem, plan, schedule.lap_times_s)
    result = simulate_team(problem, plan, **target, **step)
    print_problem_header(problem, result.finish_rider)
    if result.turns:
        print_turn_plan(result)
    print_team_riders(result)
    if result.finished:
        print_team_finish(result)
    for r in result.riders:  # on stderr with the others (pacing: warning: ...)
        if r.w_prime_min_j < 0:
            warnings.warn(
                f"the plan asks more than {r.name} has: W' falls to {r.w_prime_min_j:,.0f} J "
                f"(empty from {r.empty_at_m:,.0f} m)",
                RuntimeWarning,
                stacklevel=2,
            )
    _write(args, result)
    if not result.finished:
        raise unfinished_ride(result, "the riders' limits held the team back")
    _check_feasible(result)
    return 0


def _check_feasible(result) -> None:
    """Exit 1 (after the ride is printed and written) if a rider's W' falls below -1 %."""
    import numpy as np

    from pacing.cli._common import infeasible_ride

    worst = min(result.riders, key=lambda r: r.w_prime_min_j / r.w_prime_j)
    at = float(result.series["time_s"][int(np.argmin(worst.w_prime_balance_j))])
    low = (worst.w_prime_min_j, worst.w_prime_j, at)
    error = infeasible_ride(f"rider {worst.name}", low, "the plan is beyond the squad")
    if error is not None:
        raise error


def add_speed_option(parser) -> None:
    """``--speed KMH``: a team plan's steady target speed (``pacing simulate --turns``)."""
    from pacing.cli._common import positive_number

    parser.add_argument(
        "--speed",
        type=positive_number("km/h"),
        metavar="KMH",
        help="with --turns and no lap_time_s column: the team's steady target speed [km/h]",
    )


def _write(args, result) -> None:
    """``--json`` (with its ``team`` block), ``--csv`` and ``--plot`` of a team's ride."""
    from pacing.cli._common import write_ride_outputs

    write_ride_outputs(args, result, "team_figure")


def _half_laps(result, turn) -> str:
    """The half-lap times [s] that end within ``turn``, as a short list."""
    rows = [r for r in result.lap_table() if turn.from_m < r["distance_m"] <= turn.to_m + 1e-6]
    return " ".join(f"{r['half_lap_s']:.2f}" for r in rows) or "-"


def print_turn_plan(result) -> None:
    """Each turn: leader, from and to [laps], the half-lap times it rides, and the powers."""
    lap = result.problem.velodrome.lap_length_m
    print()
    print(
        f"  {'turn':>4}  {'leader':<8}{'from':>6}{'to':>7}{'clock':>9}  {'lead':>5}  "
        f"{'followers':<27}  half-lap times"
    )
    print(f"  {'':>4}  {'':<8}{'[lap]':>6}{'[lap]':>7}{'[s]':>9}  {'[W]':>5}  {'[W]':<27}  [s]")
    for k, turn in enumerate(result.turns, 1):
        followers = ", ".join(f"{n} {p:.0f}" for n, p in turn.follower_power_w.items())
        print(
            f"  {k:4d}  {turn.rider:<8}{turn.from_m / lap:6.2f}{turn.to_m / lap:7.2f}"
            f"{turn.to_s:9.2f}  {turn.lead_power_w:5.0f}  {followers:<27}  "
            f"{_half_laps(result, turn)}"
        )
    print(f"  {_pull_off_line(result)}")


def _pull_off_line(result) -> str:
    """The pull-off in words, as the sheet says it (:mod:`pacing.report.sheet`)."""
    from pacing.team.sheet import pull_off_sentence  # not the report's: no matplotlib

    return pull_off_sentence(result)


def print_team_riders(result) -> None:
    """Each rider's W': lowest, at the finish (or the pull-off), and where it ran out."""
    print()
    print(f"  {'rider':<10}{'W` left':>9}{'lowest':>9}  ran out        finishes".replace("`", "'"))
    for r in result.riders:
        out = "-" if r.empty_at_m is None else f"at {r.empty_at_m:.0f} m"
        role = "yes" if r.finishes else f"pulled off at {r.pulled_off_at_m:.0f} m"
        left = float(r.w_prime_balance_j[-1])
        print(f"  {r.name:<10}{left:8.0f}J{r.w_prime_min_j:8.0f}J  {out:<13}  {role}")
    print_changes(result)


def print_changes(result) -> None:
    """Each rider's W' at every change: the balance [J] and its share of their W' [%]."""
    from pacing.ride import clock
    from pacing.team.sheet import changes

    rows = changes(result)
    if not rows:
        return
    names = [r.name for r in result.riders]
    print()
    print("  W' at the changes: each rider's balance [J] and share of their own W' [%]")
    swaps = [f"{c.leaving}>{c.taking_over}" + (" off" if c.pull_off else "") for c in rows]
    wide = max(9, *(len(w) + 1 for w in swaps))
    print(f"  {'change':<{wide}}{'lap':>6}{'clock':>10}" + "".join(f"  {n:>12}" for n in names))
    gone: set[str] = set()
    for c, swap in zip(rows, swaps, strict=True):
        cells = [
            f"  {'off':>12}"
            if n in gone
            else f"  {c.w_prime_j[n]:7,.0f} {100 * c.w_prime_share[n]:3.0f}%"
            for n in names
        ]
        if c.pull_off:
            gone.add(c.leaving)
        print(f"  {swap:<{wide}}{c.at_lap:6.2f}{clock(c.at_s, 2):>10}{''.join(cells)}")


def print_team_finish(result) -> None:
    """The finish on the timed rider's front wheel, the mean power of the front, the solver."""
    from pacing.ride import clock

    print()
    finish = result.finish_time_s
    speed = 3.6 * result.problem.event.distance_m / finish
    print(
        f"  finish {clock(finish)} ({finish:.3f} s) on {result.finish_rider}'s front wheel; "
        f"mean speed {speed:.2f} km/h, first km {_first_km(result):.2f} s"
    )
    sol = getattr(result, "solver", None)
    if sol is not None:
        from pacing.cli._common import solver_line

        print(solver_line(sol))
    for note in result.warnings:
        print(f"  warning: {note}")


def _first_km(result) -> float:
    """Time at 1,000 m [s] (the first kilometre, slower than the rest after the start)."""
    import numpy as np

    s = result.series
    return float(np.interp(1000.0, s["distance_m"], s["time_s"]))
