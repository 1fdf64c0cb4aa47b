"""``pacing sensitivity``: seconds per equipment, rider and venue change, ranked.

Without ``--power`` the sensitivities of the optimum (the rider re-paces for every change),
with it those of the replayed power file.
"""

from __future__ import annotations

from pacing.cli._common import CommandError, add_problem_options, unfinished_ride


def run(args) -> int:
    """Print the finish time's sensitivities to every parameter, ranked by effect."""
    from pacing.io.problems import load_problem
    from pacing.sensitivity import optimum_sensitivities

    problem = load_problem(args.problem, args.overrides)
    if args.power:
        report = _replay_sensitivities(problem, args.power, args.continue_generic)
    else:
        try:
            report = optimum_sensitivities(problem)
        except RuntimeError as exc:  # IPOPT did not converge
            raise CommandError(str(exc)) from None
    report = report.sorted()
    print(f"Problem {problem.name}: {problem.event.distance_m:g} m on {problem.velodrome.name}")
    if args.power:
        print(f"  power: {args.power}")
    print(report.table())
    if args.json:
        from pacing.io.results import write_json

        print(f"\n  wrote {write_json(args.json, report.to_dict())}")
    if args.plot:
        from pacing import plots

        print(f"  wrote {plots.save(plots.sensitivity_figure(report), args.plot)}")
    return 0


def _replay_sensitivities(problem, path: str, continue_generic: bool):
    """Sensitivities of a power file's replay; a replay that ends early exits 1, as simulate.

    The replay is run first at the sensitivities' own step, so that an unfinished ride is
    told apart from bad input (the library raises a ValueError for both).
    """
    from pacing.io.power import read_power_file
    from pacing.sensitivity import GRADIENT_DT_S, simulation_sensitivities
    from pacing.simulation import simulate

    power = read_power_file(path)
    replay = simulate(problem, power, dt=GRADIENT_DT_S, continue_with_generic=continue_generic)
    if not replay.finished:
        hint = "no finish time to differentiate" + (
            "" if continue_generic else "; --continue-generic rides on"
        )
        raise unfinished_ride(replay, hint)
    return simulation_sensitivities(
        problem, power, dt=GRADIENT_DT_S, continue_with_generic=continue_generic
    )


def register(sub) -> None:
    """Add the sub-command to the ``pacing`` command's subparsers."""
    p = sub.add_parser(
        "sensitivity",
        help="seconds per equipment, rider and venue change (re-paced optimum, or a power file)",
    )
    add_problem_options(p)
    p.add_argument(
        "--power",
        metavar="FILE",
        help="power file (FIT or CSV) to replay; default: the optimum, re-paced for each change",
    )
    p.add_argument(
        "--continue-generic",
        action="store_true",
        help="with --power: if the file ends early, ride on with the generic profile",
    )
    p.add_argument("--json", metavar="OUT", help="write the ranked sensitivities as JSON")
    p.add_argument("--plot", metavar="OUT.png", help="draw the ranking as a bar chart")
    p.set_defaults(func=run)
