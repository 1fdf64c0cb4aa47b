"""Shared pieces of the ``pacing`` sub-commands: errors, problem options, formatting."""

from __future__ import annotations

import argparse
import sys

from pacing.io.results import clock

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_FAILED",
    "CommandError",
    "add_problem_options",
    "clock",
    "print_problem_header",
    "show_warning",
]

EXIT_BAD_INPUT = 2
EXIT_FAILED = 1


class CommandError(Exception):
    """A failure to report in one line, with the exit status to use."""

    def __init__(self, message: str, status: int = EXIT_FAILED):
        super().__init__(message)
        self.status = status


def show_warning(message, category, filename, lineno, file=None, line=None):
    print(f"pacing: warning: {message}", file=sys.stderr)


def add_problem_options(parser: argparse.ArgumentParser) -> None:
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


def print_problem_header(problem) -> None:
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
