"""The lap schedule: target times at every half lap, as rows, CSV and a printable page."""

from __future__ import annotations

import csv
import io
import math

from pacing import __version__
from pacing.problem import Problem
from pacing.report._html import escape, number, page
from pacing.ride import Ride, clock

__all__ = [
    "SCHEDULE_COLUMNS",
    "describe",
    "lap_label",
    "ride_source",
    "schedule_csv",
    "schedule_html",
    "schedule_rows",
    "schedule_table",
]

SCHEDULE_COLUMNS = (
    "half_lap",
    "distance_m",
    "lap",
    "half_lap_s",
    "lap_s",
    "cumulative_s",
    "cumulative",
    "half_lap_speed_kmh",
)
"""Columns of the lap-schedule CSV."""


def lap_label(lap: float) -> str:
    """``"½"``, ``"1"``, ``"1½"``... for a lap count in half laps."""
    whole = math.floor(lap + 1e-9)
    half = lap - whole > 0.25
    if whole == 0:
        return "½" if half else "0"
    return f"{whole}½" if half else f"{whole}"


def schedule_rows(ride: Ride) -> list[dict[str, float]]:
    """Target times at every half lap: :meth:`pacing.ride.Ride.lap_table`, numbered.

    Parameters
    ----------
    ride : Ride
        The ride whose splits are the targets.

    Returns
    -------
    list of dict
        One row per split: ``half_lap`` (from 1), then the lap table's ``distance_m``,
        ``lap`` (0.5, 1, 1.5...), ``half_lap_s``, ``lap_s`` (NaN except at whole laps),
        ``cumulative_s``, ``mean_power_w`` and ``mean_speed_kmh`` (the half lap's mean wheel
        speed; the CSV's ``half_lap_speed_kmh``).
    """
    return [{"half_lap": i, **row} for i, row in enumerate(ride.lap_table(), start=1)]


def schedule_csv(ride: Ride) -> str:
    """The lap schedule as CSV text (columns :data:`SCHEDULE_COLUMNS`, times to 1 ms)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(SCHEDULE_COLUMNS)
    for row in schedule_rows(ride):
        writer.writerow(
            [
                row["half_lap"],
                f"{row['distance_m']:g}",
                f"{row['lap']:g}",
                number(row["half_lap_s"], 3),
                number(row["lap_s"], 3),
                number(row["cumulative_s"], 3),
                clock(row["cumulative_s"], 2),
                number(row["mean_speed_kmh"], 2),
            ]
        )
    return out.getvalue()


def describe(problem: Problem) -> str:
    """One sentence on the race: distance, venue, rider, gear and air."""
    r, b, v = problem.rider, problem.bike, problem.velodrome
    return (
        f"{problem.event.distance_m:g} m on {v.name} ({v.lap_length_m:g} m lap); "
        f"CdA {r.drag_area_m2:.3f} m², {problem.total_mass_kg:g} kg with the bike, "
        f"CP {r.cp_w:g} W, W' {r.w_prime_j / 1000:g} kJ; gear {b.chainring_teeth}x"
        f"{b.sprocket_teeth}; air {problem.environment.air_density:.3f} kg/m³"
    )


def schedule_table(rows: list[dict[str, float]]) -> str:
    """The schedule rows as an HTML table (whole laps in bold)."""
    head = (
        "<tr><th>lap</th><th>distance [m]</th><th>half lap [s]</th><th>lap [s]</th>"
        "<th>cumulative</th><th>speed [km/h]</th></tr>"
    )
    body = "".join(
        f'<tr class="{"lap" if math.isfinite(row["lap_s"]) else "half"}">'
        f"<td>{escape(lap_label(row['lap']))}</td><td>{row['distance_m']:g}</td>"
        f"<td>{number(row['half_lap_s'], 2)}</td><td>{number(row['lap_s'], 2)}</td>"
        f'<td class="cum">{clock(row["cumulative_s"], 2)}</td>'
        f"<td>{number(row['mean_speed_kmh'], 1)}</td></tr>"
        for row in rows
    )
    return f"<table><thead>{head}</thead><tbody>{body}</tbody></table>"


def schedule_html(ride: Ride, *, title: str | None = None, source: str = "") -> str:
    """A printable page of target times for the coach on the line (big type, A4 portrait).

    Parameters
    ----------
    ride : Ride
        The ride whose splits are the targets.
    title : str, optional
        Page heading; default ``"Lap schedule: <problem name>"``.
    source : str, optional
        What the times come from (``"optimal pacing"``...); default from the kind of ride.
    """
    problem = ride.problem
    title = title or f"Lap schedule: {problem.name}"
    source = source or ride_source(ride)
    body = (
        f"<h1>{escape(title)}</h1>"
        f'<p class="target">Target {clock(ride.finish_time_s, 2)}</p>'
        f'<p class="who">{escape(describe(problem))}. Times from the {escape(source)}; the '
        "half-lap mark is the pursuit line on the back straight.</p>"
        f"{schedule_table(schedule_rows(ride))}"
        '<p class="note">Half lap: time for the last half lap. Lap: time for the last whole '
        "lap. Cumulative: time from the start (m:ss.ss). Speed: mean wheel speed over the half "
        f"lap. Made with pacing {escape(__version__)}.</p>"
    )
    return page(title, "schedule.css", body)


def ride_source(ride: Ride) -> str:
    """What a ride's times come from, in words: ``"optimal pacing"`` or ``"simulated ride"``."""
    return {"optimum": "optimal pacing", "simulation": "simulated ride"}.get(ride.kind, "ride")
