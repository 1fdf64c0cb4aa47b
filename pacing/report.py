"""Reports for coaches and analysts: one self-contained HTML page, PNG figures, lap schedules.

The pieces are pure functions that take results and return strings or bytes:
:func:`schedule_rows`, :func:`schedule_csv`, :func:`schedule_html`, :func:`figure_png` and
:func:`render_report`. :func:`build_report` computes the results a report needs (the optimum
and its replay through the simulator, or the replay of a power file) and renders them;
:func:`write_report` is the one function that writes files.

Actual (ridden) split times are read from a CSV file with :func:`read_splits` (or parsed from
text with :func:`parse_splits`) for comparison with the prediction, as in Lukes et al. (2012),
Figure 8.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pacing import __version__, plots
from pacing.io.results import clock

__all__ = [
    "REPORT_FILES",
    "ActualSplits",
    "Report",
    "build_report",
    "figure_png",
    "parse_splits",
    "read_splits",
    "render_report",
    "replay_optimum",
    "schedule_csv",
    "schedule_html",
    "schedule_rows",
    "split_comparison_rows",
    "write_report",
]

CITATION = (
    "Lukes R, Hart J, Haake S (2012) An analytical model for track cycling. Proc IMechE "
    "Part P 226(2):143-151, doi:10.1177/1754337111433242"
)
"""How to cite the model."""

REPLAY_HOLD_S = 60.0
"""The optimum's last power is held this long after its finish when it is replayed, so the
replay can finish even if it is slower [s]."""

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


# --------------------------------------------------------------------------------------------
# Actual splits


@dataclass(frozen=True, eq=False)
class ActualSplits:
    """Split times that were ridden: race distance and time from the start, one per split."""

    distance_m: np.ndarray
    """Race distance of each split [m], increasing."""
    time_s: np.ndarray
    """Time from the start at each split [s], increasing."""
    source: str = ""
    """Where the times came from (a file name)."""

    def __post_init__(self):
        d = np.array(self.distance_m, dtype=float)
        t = np.array(self.time_s, dtype=float)
        if d.ndim != 1 or d.shape != t.shape or d.size < 1:
            raise ValueError(
                f"actual splits need equal-length distance_m and time_s, got {d.shape} and "
                f"{t.shape}"
            )
        if not (np.all(np.isfinite(d)) and np.all(np.isfinite(t))):
            raise ValueError("actual splits must be finite numbers")
        if d[0] <= 0 or np.any(np.diff(d) <= 0) or t[0] <= 0 or np.any(np.diff(t) <= 0):
            raise ValueError("actual splits' distances and times must be positive and increase")
        d.setflags(write=False)
        t.setflags(write=False)
        object.__setattr__(self, "distance_m", d)
        object.__setattr__(self, "time_s", t)


def _split_time(cell: str) -> float:
    """Seconds from ``"250.68"``, ``"4:10.68"`` or ``"0:04:10.68"``."""
    parts = cell.split(":")
    if len(parts) > 3:
        raise ValueError
    value = 0.0
    for part in parts:
        value = 60.0 * value + float(part)
    if len(parts) > 1 and not all(0 <= float(p) < 60 for p in parts[1:]):
        raise ValueError
    return value


def parse_splits(text: str, source: str = "<splits>") -> ActualSplits:
    """Parse split times from CSV text with the header ``distance_m,time_s``.

    One row per split: race distance [m] and time from the start [s] (a plain number, or
    ``m:ss.ss``). Blank lines and lines starting with ``#`` are skipped; other columns are
    ignored. Distances and times must increase.

    Raises
    ------
    ValueError
        One line naming ``source`` and the line number of the first problem.
    """
    rows = []
    header = None
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip().lstrip("\ufeff")
        if not stripped or stripped.startswith("#"):
            continue
        cells = [c.strip().strip('"').strip() for c in next(csv.reader([stripped]))]
        if header is None:
            names = [c.lower() for c in cells]
            missing = [n for n in ("distance_m", "time_s") if n not in names]
            if missing:
                raise ValueError(
                    f"{source}, line {number}: the header must name the columns distance_m "
                    f"and time_s, got {stripped!r}"
                )
            header = (names.index("distance_m"), names.index("time_s"))
            continue
        try:
            distance = float(cells[header[0]])
            time_s = _split_time(cells[header[1]])
        except (ValueError, IndexError):
            raise ValueError(
                f"{source}, line {number}: expected a distance [m] and a time [s or m:ss.ss], "
                f"got {stripped!r}"
            ) from None
        if not (math.isfinite(distance) and math.isfinite(time_s)):
            raise ValueError(f"{source}, line {number}: distance and time must be finite")
        if distance <= 0 or time_s <= 0:
            raise ValueError(
                f"{source}, line {number}: distance and time must be > 0, got {stripped!r}"
            )
        if rows and (distance <= rows[-1][1] or time_s <= rows[-1][2]):
            raise ValueError(
                f"{source}, line {number}: distance and time must increase from line "
                f"{rows[-1][0]} ({rows[-1][1]:g} m, {rows[-1][2]:g} s), got {stripped!r}"
            )
        rows.append((number, distance, time_s))
    if header is None:
        raise ValueError(f"{source}: no header line 'distance_m,time_s'")
    if not rows:
        raise ValueError(f"{source}: no split rows after the header")
    return ActualSplits(
        np.array([r[1] for r in rows]), np.array([r[2] for r in rows]), source=source
    )


def read_splits(path: str | Path) -> ActualSplits:
    """Read a split-times CSV file (see :func:`parse_splits`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot be read as a text file ({exc})") from None
    return parse_splits(text, str(path))


def split_comparison_rows(result, actual: ActualSplits) -> list[dict[str, float]]:
    """Predicted against ridden time at each ridden split.

    Returns rows ``{"distance_m", "actual_s", "predicted_s", "difference_s",
    "interval_difference_s"}``; differences are predicted minus actual (positive: the model
    is slower), the interval difference is over the stretch since the previous split.
    """
    predicted = plots.predicted_times(result, actual.distance_m)
    rows, previous = [], 0.0
    for d, a, p in zip(actual.distance_m, actual.time_s, predicted, strict=True):
        diff = float(p - a)
        rows.append(
            {
                "distance_m": float(d),
                "actual_s": float(a),
                "predicted_s": float(p),
                "difference_s": diff,
                "interval_difference_s": diff - previous,
            }
        )
        previous = diff if math.isfinite(diff) else previous
    return rows


# --------------------------------------------------------------------------------------------
# Lap schedule


def _lap_label(lap: float) -> str:
    """``"½"``, ``"1"``, ``"1½"``... for a lap count in half laps."""
    whole = math.floor(lap + 1e-9)
    half = lap - whole > 0.25
    if whole == 0:
        return "½" if half else "0"
    return f"{whole}½" if half else f"{whole}"


def schedule_rows(result, lap_length_m: float | None = None) -> list[dict[str, float]]:
    """Target times at every half lap: the half lap's time, the lap's and the cumulative.

    Parameters
    ----------
    result : OptimalPacing or SimulationResult
        Anything with ``splits`` (each with ``distance_m``, ``time_s`` and ``lap``).
    lap_length_m : float, optional
        Lap length [m]; default the result's problem's.

    Returns
    -------
    list of dict
        One row per split: ``half_lap`` (from 1), ``distance_m``, ``lap`` (0.5, 1, 1.5...),
        ``half_lap_s``, ``lap_s`` (NaN except at whole laps), ``cumulative_s`` and
        ``half_lap_speed_kmh`` (the half lap's mean wheel speed).
    """
    if lap_length_m is None:
        problem = getattr(result, "problem", None)
        if problem is None:
            raise ValueError("pass lap_length_m for a result that does not carry its problem")
        lap_length_m = problem.velodrome.lap_length_m
    rows, previous_d, previous_half, previous_lap = [], 0.0, 0.0, 0.0
    for i, split in enumerate(result.splits, start=1):
        half = split.time_s - previous_half
        rows.append(
            {
                "half_lap": i,
                "distance_m": split.distance_m,
                "lap": split.distance_m / lap_length_m,
                "half_lap_s": half,
                "lap_s": split.time_s - previous_lap if split.lap else math.nan,
                "cumulative_s": split.time_s,
                "half_lap_speed_kmh": 3.6 * (split.distance_m - previous_d) / half,
            }
        )
        previous_d, previous_half = split.distance_m, split.time_s
        if split.lap:
            previous_lap = split.time_s
    return rows


def _number(value: float, decimals: int) -> str:
    return f"{value:.{decimals}f}" if math.isfinite(value) else ""


def schedule_csv(result, lap_length_m: float | None = None) -> str:
    """The lap schedule as CSV text (columns :data:`SCHEDULE_COLUMNS`, times to 1 ms)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(SCHEDULE_COLUMNS)
    for row in schedule_rows(result, lap_length_m):
        writer.writerow(
            [
                row["half_lap"],
                f"{row['distance_m']:g}",
                f"{row['lap']:g}",
                _number(row["half_lap_s"], 3),
                _number(row["lap_s"], 3),
                _number(row["cumulative_s"], 3),
                clock(row["cumulative_s"], 2),
                _number(row["half_lap_speed_kmh"], 2),
            ]
        )
    return out.getvalue()


_BASE_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 2rem auto;
       max-width: 72rem; padding: 0 1rem; color: #222; line-height: 1.4; }
h1 { font-size: 1.7rem; margin-bottom: 0.2rem; }
h2 { font-size: 1.3rem; margin-top: 2.2rem; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.6rem 0; }
th, td { padding: 0.25rem 0.7rem; text-align: right; border-bottom: 1px solid #e3e3e3; }
th { background: #f3f3f3; }
td.text, th.text { text-align: left; }
tr.lap td { font-weight: 600; }
figure { margin: 1.2rem 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 0.9rem; color: #444; margin-top: 0.3rem; }
.subtitle { color: #555; margin-top: 0; }
.warn { color: #8a3b00; }
.ok { color: #1d6b2a; }
footer { margin-top: 3rem; font-size: 0.85rem; color: #555; }
@media print { body { margin: 0; max-width: none; } figure { break-inside: avoid; }
               h2 { break-after: avoid; } }
"""

_SCHEDULE_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 1.5rem;
       color: #000; }
h1 { font-size: 2.2rem; margin: 0; }
.target { font-size: 3rem; font-weight: 700; margin: 0.3rem 0 0.2rem; }
.who { font-size: 1.2rem; color: #333; margin: 0 0 1rem; }
table { border-collapse: collapse; width: 100%; max-width: 52rem; }
th, td { font-size: 1.7rem; padding: 0.2rem 0.8rem; text-align: right;
         border-bottom: 1px solid #bbb; font-variant-numeric: tabular-nums; }
th { font-size: 1.1rem; text-transform: uppercase; letter-spacing: 0.04em;
     border-bottom: 2px solid #000; }
tr.lap td { font-weight: 700; background: #eee; }
td.cum { font-size: 2rem; font-weight: 700; }
.note { font-size: 1rem; color: #333; margin-top: 1rem; }
@page { size: A4 portrait; margin: 10mm; }
@media print {
  body { margin: 0; }
  h1 { font-size: 20pt; }
  .target { font-size: 28pt; }
  .who { font-size: 11pt; }
  th { font-size: 9pt; }
  th, td { font-size: 15pt; padding: 1pt 6pt; }
  td.cum { font-size: 17pt; }
  tr { break-inside: avoid; }
  tr.lap td { background: #ddd; -webkit-print-color-adjust: exact; print-color-adjust: exact; }
  .note { font-size: 9pt; }
}
"""


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _describe(problem) -> str:
    r, b, v = problem.rider, problem.bike, problem.velodrome
    return (
        f"{problem.event.distance_m:g} m on {v.name} ({v.lap_length_m:g} m lap); "
        f"CdA {r.drag_area_m2:.3f} m², {problem.total_mass_kg:g} kg with the bike, "
        f"CP {r.cp_w:g} W, W' {r.w_prime_j / 1000:g} kJ; gear {b.chainring_teeth}x"
        f"{b.sprocket_teeth}; air {problem.environment.air_density:.3f} kg/m³"
    )


def _schedule_table(rows, css_class: str = "") -> str:
    head = (
        "<tr><th>lap</th><th>distance [m]</th><th>half lap [s]</th><th>lap [s]</th>"
        "<th>cumulative</th><th>speed [km/h]</th></tr>"
    )
    body = []
    for row in rows:
        whole = math.isfinite(row["lap_s"])
        body.append(
            f'<tr class="{"lap" if whole else "half"}">'
            f"<td>{_e(_lap_label(row['lap']))}</td><td>{row['distance_m']:g}</td>"
            f"<td>{_number(row['half_lap_s'], 2)}</td><td>{_number(row['lap_s'], 2)}</td>"
            f'<td class="cum">{clock(row["cumulative_s"], 2)}</td>'
            f"<td>{_number(row['half_lap_speed_kmh'], 1)}</td></tr>"
        )
    cls = f' class="{css_class}"' if css_class else ""
    return f"<table{cls}><thead>{head}</thead><tbody>{''.join(body)}</tbody></table>"


def schedule_html(result, problem=None, *, title: str | None = None) -> str:
    """A printable page of target times for the coach on the line (big type, A4 portrait).

    Parameters
    ----------
    result : OptimalPacing or SimulationResult
        The ride whose splits are the targets.
    problem : Problem, optional
        The problem ridden; default the result's own.
    title : str, optional
        Page heading; default ``"Lap schedule: <problem name>"``.
    """
    problem = plots._problem_of(result, problem)
    rows = schedule_rows(result, problem.velodrome.lap_length_m)
    finish = getattr(result, "finish_time_s", None)
    title = title or f"Lap schedule: {problem.name}"
    source = "optimal pacing" if hasattr(result, "solver") else "simulated ride"
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{_e(title)}</title><style>{_SCHEDULE_CSS}</style></head><body>"
        f"<h1>{_e(title)}</h1>"
        f'<p class="target">Target {clock(finish, 2)}</p>'
        f'<p class="who">{_e(_describe(problem))}. Times from the {source}; the half-lap '
        "mark is the pursuit line on the back straight.</p>"
        f"{_schedule_table(rows)}"
        '<p class="note">Half lap: time for the last half lap. Lap: time for the last whole '
        "lap. Cumulative: time from the start (m:ss.ss). Speed: mean wheel speed over the half "
        f"lap. Made with pacing {_e(__version__)}.</p></body></html>\n"
    )


# --------------------------------------------------------------------------------------------
# Figures and the report page


def figure_png(fig, dpi: int = 110) -> bytes:
    """A figure as PNG bytes (the figure is closed)."""
    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, format="png", dpi=dpi)
    finally:
        plots.plt.close(fig)
    return buffer.getvalue()


def _data_uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


@dataclass(frozen=True)
class Report:
    """A rendered report: the HTML page, its figures and the lap schedule."""

    title: str
    html: str
    """The self-contained HTML page (figures embedded as base64 PNG data URIs)."""
    figures: dict[str, bytes]
    """PNG bytes by figure name, in page order."""
    schedule_csv: str
    schedule_html: str
    summary: dict[str, Any] = field(default_factory=dict)
    """Headline numbers: kind, finish times, agreement, split comparison."""


REPORT_FILES = {"html": "report.html", "csv": "lap_schedule.csv", "schedule": "lap_schedule.html"}
"""File names :func:`write_report` gives the page and the schedules."""


FIGURE_CAPTIONS = {
    "power_speed": (
        "Power and speed against race distance, bends shaded. Wheel speed (what a lap timer "
        "measures) rises through each bend while the centre of mass takes the shorter, "
        "inner line (eq. 11)."
    ),
    "lean_w_prime": (
        "Lean from the vertical against the track's banking, and W' balance (work left above "
        "CP). Where lean equals banking the bicycle is square to the track."
    ),
    "lap": "Speed around the lap in plan view, and speeds and power against lap distance.",
    "replay_check": (
        "The optimal power against time ridden through the forward simulator: replay minus "
        "optimum at every half lap. Small differences show that the two independent "
        "integrations of one model agree."
    ),
    "splits": (
        "Predicted minus ridden split times (as in Lukes et al. 2012, Figure 8): above zero "
        "the model is slower than the rider was."
    ),
    "sensitivity": (
        "Seconds of finish time per practical step of each parameter (an increase by the "
        "step shown); red costs time, blue saves it."
    ),
}


def _mean_power(result) -> float:
    mean = getattr(result, "mean_power_w", None)
    if mean is not None:
        return float(mean)
    t = np.asarray(result.series["time_s"], dtype=float)
    p = np.asarray(result.series["power_w"], dtype=float)
    return float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(t)) / (t[-1] - t[0]))


def _table(rows: list[tuple[str, str]]) -> str:
    body = "".join(f'<tr><th class="text">{_e(k)}</th><td>{_e(v)}</td></tr>' for k, v in rows)
    return f"<table>{body}</table>"


def _agreement(optimum, replay) -> dict[str, float]:
    distance = np.array([s.distance_m for s in optimum.splits])
    ref = np.array([s.time_s for s in optimum.splits])
    got = plots.predicted_times(replay, distance)
    diff = got - ref
    return {
        "optimum_s": optimum.finish_time_s,
        "replay_s": replay.finish_time_s if replay.finish_time_s is not None else math.nan,
        "difference_s": (
            replay.finish_time_s - optimum.finish_time_s
            if replay.finish_time_s is not None
            else math.nan
        ),
        "max_split_difference_s": float(np.nanmax(np.abs(diff))) if diff.size else math.nan,
    }


def render_report(
    problem,
    result,
    *,
    replay=None,
    actual: ActualSplits | None = None,
    sensitivity=None,
    title: str | None = None,
    notes: tuple[str, ...] | list[str] = (),
) -> Report:
    """Render the report of one ride (pure: results in, strings and bytes out).

    Parameters
    ----------
    problem : Problem
        The problem ridden.
    result : OptimalPacing or SimulationResult
        The ride reported: the optimum, or the replay of a power file.
    replay : SimulationResult, optional
        With an optimum: its replay through the simulator, shown as a check.
    actual : ActualSplits, optional
        Ridden split times to compare with ``result``'s.
    sensitivity : SensitivityReport-like, optional
        A ranking of parameters (see :func:`pacing.plots.sensitivity_figure`).
    title : str, optional
        Page heading.
    notes : sequence of str
        Extra notes for the page's last section.

    Returns
    -------
    Report
    """
    optimum = hasattr(result, "solver")
    title = title or (
        f"Optimal pacing: {problem.name}" if optimum else f"Simulated ride: {problem.name}"
    )
    figures = {
        "power_speed": figure_png(plots.power_speed_figure(result, problem)),
        "lean_w_prime": figure_png(plots.lean_w_prime_figure(result, problem)),
    }
    finish = getattr(result, "finish_time_s", None)
    lap_length = problem.velodrome.lap_length_m
    distance = float(np.asarray(result.series["distance_m"])[-1])
    lap_label = None
    if distance >= lap_length:
        lap_label = plots.lap_average(result, problem)["label"]
        figures["lap"] = figure_png(plots.lap_figure(result, problem))
    summary: dict[str, Any] = {
        "kind": "optimum" if optimum else "simulation",
        "problem": problem.name,
        "finish_time_s": finish,
    }

    facts = [
        (
            "event",
            f"{problem.event.distance_m:g} m, "
            + ("standing start" if problem.event.standing_start else "flying start"),
        ),
        (
            "finish",
            f"{clock(finish)} ({finish:.3f} s)" if finish is not None else "not finished",
        ),
        ("mean power", f"{_mean_power(result):.0f} W"),
    ]
    low = float(np.min(np.asarray(result.series["w_prime_balance_j"])))
    low = 0.0 if abs(low) < 0.5 else low  # no "-0 J"
    facts.append(("lowest W' balance", f"{low:,.0f} J of {problem.rider.w_prime_j:,.0f} J"))
    if optimum:
        s = result.solver
        facts.append(("solver", f"{s.status} in {s.iterations} iterations, {s.wall_s:.1f} s"))
    else:
        facts.append(("power", str(result.power_source)))
        facts.append(("procedure", f"{result.mode}, {result.dt_s:g} s steps"))
        if result.clipped_time_s > 0:
            facts.append(
                ("pedalling limit", f"cut the requested power for {result.clipped_time_s:.2f} s")
            )
    r, b, e, v = problem.rider, problem.bike, problem.environment, problem.velodrome
    inputs = [
        (
            "rider",
            f"{r.mass_kg:g} kg, CdA {r.drag_area_m2:.4f} m², CP {r.cp_w:g} W, "
            f"W' {r.w_prime_j:,.0f} J, peak {r.peak_power_w:g} W at {r.optimal_cadence_rpm:g} rpm",
        ),
        (
            "bike",
            f"{b.mass_kg:g} kg, {b.chainring_teeth}x{b.sprocket_teeth} "
            f"({b.gear_inches:.1f} in, {b.development_m:.2f} m), efficiency {b.efficiency:.4f}, "
            f"rolling resistance {b.rolling_resistance:g}",
        ),
        (
            "air",
            f"{e.temperature_c:g} °C, {e.air_pressure_pa:,.0f} Pa, "
            f"{e.relative_humidity_pct:g} % RH: density {e.air_density:.4f} kg/m³",
        ),
        (
            "velodrome",
            f"{v.name}: {v.lap_length_m:g} m, bends {v.bend_radius_m:g} m radius, "
            f"banking {v.straight_banking_deg:g}-{v.bend_banking_deg:g}°",
        ),
    ]

    parts = [
        f"<h1>{_e(title)}</h1>",
        f'<p class="subtitle">{_e(_describe(problem))}</p>',
        "<h2>Result</h2>",
        _table(facts),
        "<h2>Inputs</h2>",
        _table(inputs),
    ]

    if replay is not None and optimum:
        figures["replay_check"] = figure_png(plots.agreement_figure(result, replay))
        agree = _agreement(result, replay)
        summary["agreement"] = agree
        good = abs(agree["difference_s"]) < 0.05
        parts += [
            "<h2>Check: the optimum replayed by the simulator</h2>",
            "<p>The optimal power against time was ridden through the forward simulator (time "
            "steps, RK4), an integration independent of the optimiser's collocation. "
            f'<span class="{"ok" if good else "warn"}">Replay finish '
            f"{_e(clock(agree['replay_s']))}, optimum "
            f"{_e(clock(agree['optimum_s']))}: {agree['difference_s'] * 1000:+.1f} ms; "
            f"largest half-lap difference {agree['max_split_difference_s'] * 1000:.1f} ms."
            "</span></p>",
        ]

    if actual is not None:
        rows = split_comparison_rows(result, actual)
        figures["splits"] = figure_png(
            plots.splits_figure(result, actual, problem, label="optimum" if optimum else "model")
        )
        final = rows[-1]
        summary["splits"] = {
            "source": actual.source,
            "count": len(rows),
            "final_difference_s": final["difference_s"],
        }
        body = "".join(
            f"<tr><td>{row['distance_m']:g}</td><td>{clock(row['actual_s'], 2)}</td>"
            f"<td>{clock(row['predicted_s'], 2)}</td>"
            f"<td>{_number(row['difference_s'], 2)}</td>"
            f"<td>{_number(row['interval_difference_s'], 2)}</td></tr>"
            for row in rows
        )
        who = "optimum" if optimum else "model"
        if math.isfinite(final["difference_s"]):
            verdict = (
                f"At {final['distance_m']:g} m the {who} is {abs(final['difference_s']):.2f} s "
                f"{'slower' if final['difference_s'] > 0 else 'faster'} than the ride."
            )
        else:
            verdict = f"The {who} does not reach the last split ({final['distance_m']:g} m)."
        parts += [
            "<h2>Predicted against ridden splits</h2>",
            f"<p>{len(rows)} splits from {_e(actual.source or 'the splits file')}. "
            f"{_e(verdict)}</p>",
            "<table><thead><tr><th>distance [m]</th><th>ridden</th><th>predicted</th>"
            "<th>difference [s]</th><th>over the interval [s]</th></tr></thead>"
            f"<tbody>{body}</tbody></table>",
        ]

    if sensitivity is not None:
        figures["sensitivity"] = figure_png(plots.sensitivity_figure(sensitivity))
        ranked = sorted(sensitivity.rows, key=lambda x: abs(x.seconds_per_step), reverse=True)
        body = "".join(
            f'<tr><td class="text">{_e(x.label)}</td><td>{x.value:g} {_e(x.unit)}</td>'
            f"<td>{_e(getattr(x, 'step_text', None) or f'{x.step:g} {x.step_unit}')}</td>"
            f"<td>{x.seconds_per_step:+.3f}</td></tr>"
            for x in ranked
        )
        parts += [
            "<h2>What each parameter is worth</h2>",
            f"<p>Method: {_e(sensitivity.method)}.</p>",
            '<table><thead><tr><th class="text">parameter</th><th>value</th><th>step</th>'
            f"<th>seconds per step</th></tr></thead><tbody>{body}</tbody></table>",
        ]

    parts.append("<h2>Figures</h2>")
    for name, png in figures.items():
        caption = FIGURE_CAPTIONS[name]
        if name == "lap" and lap_label:
            caption += f" Averaged: {lap_label}."
        parts.append(
            f'<figure id="{name}"><img src="{_data_uri(png)}" alt="{_e(name)}">'
            f"<figcaption>{_e(caption)}</figcaption></figure>"
        )

    rows = schedule_rows(result, lap_length)
    parts += [
        "<h2>Lap schedule</h2>",
        "<p>Target times at every half lap (the printable page and the CSV beside this "
        f"report: {REPORT_FILES['schedule']}, {REPORT_FILES['csv']}).</p>",
        _schedule_table(rows),
    ]
    notes = list(getattr(result, "warnings", ()))
    if replay is not None:
        notes += [f"replay: {w}" for w in replay.warnings]
    other_notes = list(getattr(result, "notes", ())) + list(notes)
    if notes or other_notes:
        parts.append("<h2>Warnings and notes</h2><ul>")
        parts += [f'<li class="warn">{_e(w)}</li>' for w in notes]
        parts += [f"<li>{_e(n)}</li>" for n in other_notes]
        parts.append("</ul>")
    parts.append(f"<footer>Made with pacing {_e(__version__)}. Model: {_e(CITATION)}.</footer>")
    page = (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{_e(title)}</title><style>{_BASE_CSS}</style></head><body>"
        + "\n".join(parts)
        + "</body></html>\n"
    )
    return Report(
        title=title,
        html=page,
        figures=figures,
        schedule_csv=schedule_csv(result, lap_length),
        schedule_html=schedule_html(result, problem),
        summary=summary,
    )


# --------------------------------------------------------------------------------------------
# Computing and writing


def replay_optimum(optimum, **simulate_options):
    """Ride an optimum's power against time through :func:`pacing.simulate.simulate`.

    The last power is held for :data:`REPLAY_HOLD_S` after the optimum's finish, so a replay
    that is a little slower still finishes.
    """
    from pacing.io.power import PowerProfile
    from pacing.simulate import simulate

    t, p = optimum.power_against_time()
    t = np.append(np.asarray(t, dtype=float), t[-1] + REPLAY_HOLD_S)
    p = np.append(np.asarray(p, dtype=float), p[-1])
    profile = PowerProfile.from_points(t, p, source="optimal pacing")
    return simulate(optimum.problem, profile, **simulate_options)


def build_report(
    problem,
    *,
    power=None,
    actual: ActualSplits | None = None,
    sensitivity: bool = False,
    method=None,
    continue_with_generic: bool = False,
) -> Report:
    """Compute what a report needs and render it.

    Without ``power``, the optimum (:class:`pacing.optimize.PacingOptimizer`) and its replay
    through the simulator as a check; with ``power`` (a
    :class:`pacing.io.power.PowerProfile`), the replay of that profile.

    Parameters
    ----------
    problem : Problem
        The race.
    power : PowerProfile, optional
        A measured power file to replay instead of optimising.
    actual : ActualSplits, optional
        Ridden splits to compare with the prediction.
    sensitivity : bool
        Add the ranking of parameters (:mod:`pacing.sensitivity`): of the optimum
        (re-pacing for every change) or of the replayed profile (the same watts).
    method : pacing.optimize.Collocation, optional
        Discretisation for the optimum.
    continue_with_generic : bool
        With ``power``: ride on with the generic profile if the file ends early.

    Returns
    -------
    Report
        Also in ``summary``: ``"result"``, ``"replay"`` and ``"sensitivity"`` hold the
        result objects (None where not computed), ``"notes"`` what was left out and why.
    """
    notes = []
    ranking = None
    if power is None:
        from pacing.optimize import PacingOptimizer

        optimizer = PacingOptimizer(problem, method)
        result = optimizer.solve()
        replay = replay_optimum(result)
        if sensitivity:
            from pacing.sensitivity import optimum_sensitivities

            ranking = optimum_sensitivities(problem, optimizer)
    else:
        from pacing.simulate import simulate

        result = simulate(problem, power, continue_with_generic=continue_with_generic)
        replay = None
        if sensitivity:
            from pacing.sensitivity import simulation_sensitivities

            if continue_with_generic and power.end_s < (result.time_reached_s or 0):
                notes.append(
                    "sensitivities left out: the power file ends before the finish (they are "
                    "taken for the file's own power only)"
                )
            elif result.finished:
                ranking = simulation_sensitivities(problem, power)
            else:
                notes.append("sensitivities left out: the ride does not finish")
    report = render_report(
        problem, result, replay=replay, actual=actual, sensitivity=ranking, notes=notes
    )
    report.summary.update(result=result, replay=replay, sensitivity=ranking, notes=notes)
    return report


def write_report(report: Report, out_dir: str | Path) -> dict[str, Path]:
    """Write the report into ``out_dir`` (created if needed).

    Files: ``report.html`` (self-contained), one ``<figure>.png`` per figure,
    ``lap_schedule.csv`` and ``lap_schedule.html`` (printable).

    Returns
    -------
    dict
        Path of each file by name (``"html"``, ``"csv"``, ``"schedule"`` and the figure
        names).
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        written = {}
        for key, text in (
            ("html", report.html),
            ("csv", report.schedule_csv),
            ("schedule", report.schedule_html),
        ):
            path = out / REPORT_FILES[key]
            path.write_text(text, encoding="utf-8")
            written[key] = path
        for name, png in report.figures.items():
            path = out / f"{name}.png"
            path.write_bytes(png)
            written[name] = path
    except OSError as exc:
        raise ValueError(f"cannot write the report to {out}: {exc.strerror or exc}") from None
    return written
