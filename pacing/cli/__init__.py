"""The ``pacing`` command: a thin layer that parses, calls the library and prints.

Each sub-command lives in its own module with ``register(sub)`` and ``run(args)``. Bad input
is reported as one line on stderr with exit status 2; a solve or simulation that runs but
fails exits with status 1.
"""

from __future__ import annotations

import argparse
import sys
import warnings

from pacing import __version__
from pacing.cli import compare, optimize, report, sensitivity, simulate, track
from pacing.cli._common import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    CommandError,
    add_problem_options,
    clock,
    show_warning,
)

COMMANDS = (track, simulate, optimize, sensitivity, report, compare)
"""Sub-command modules, in the order ``pacing --help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``pacing`` command."""
    parser = argparse.ArgumentParser(
        prog="pacing",
        description="Optimal pacing and simulation of track-cycling pursuits "
        "(Lukes, Hart & Haake 2012 model).",
    )
    parser.add_argument("--version", action="version", version=f"pacing {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        command.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``pacing`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            # Every warning the library raises becomes one "pacing: warning:" line.
            warnings.simplefilter("always")
            warnings.showwarning = show_warning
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


__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_FAILED",
    "CommandError",
    "add_problem_options",
    "build_parser",
    "clock",
    "main",
]
