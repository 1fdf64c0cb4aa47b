"""The ``pacing`` command: a thin layer that parses, calls the library and prints.

Every sub-command reports bad input as one line on stderr and exits with status 2; a solve
or simulation that runs but fails exits with status 1.
"""

from __future__ import annotations

import argparse
import sys
import warnings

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
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``pacing`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    warnings.showwarning = _show_warning
    try:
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
