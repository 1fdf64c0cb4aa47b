"""``pacing track``: a velodrome's regions and plan view."""

from __future__ import annotations

from pacing.cli._common import add_problem_options


def run(args) -> int:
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


def register(sub) -> None:
    """Add the sub-command to the ``pacing`` command's subparsers."""
    p = sub.add_parser("track", help="show a velodrome's regions and plan view")
    p.add_argument("--velodrome", metavar="NAME|FILE", help="built-in velodrome name or TOML")
    add_problem_options(p)
    p.add_argument("--plot", metavar="OUT.png", help="draw the lap to this file")
    p.set_defaults(func=run)
