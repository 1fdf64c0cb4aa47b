"""Shared pieces of the figures: colours, limits, the checks on a ride, axes helpers."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from matplotlib.ticker import MultipleLocator

from pacing._atomic import atomic_open
from pacing.model.velodrome import Velodrome
from pacing.problem import Problem
from pacing.ride import SERIES_UNITS, Ride, clock

KMH = 3.6
"""km/h per m/s."""

WHEEL_COLOUR = "C3"
COM_COLOUR = "C0"
POWER_COLOUR = "C2"

PLOT_LIMITS: Mapping[str, float] = {
    "distance_m": 1e6,
    "time_s": 1e6,
    "power_w": 1e5,
    "power_requested_w": 1e5,
    "power_limit_w": 1e5,
    "speed_com_mps": 200.0,
    "speed_wheel_mps": 200.0,
    "lean_deg": 180.0,
    "w_prime_balance_j": 1e8,
    "w_prime_balance_integral_j": 1e8,
}
"""Largest magnitude of each drawn series that a ride figure accepts (in the series' unit):
far beyond any ride (100 kW, 720 km/h), so only broken input is refused."""


def coloured_path(
    ax: Axes,
    x: np.ndarray,
    y: np.ndarray,
    values: np.ndarray,
    cmap: str,
    label: str,
    *,
    linewidth: float = 4,
    shrink: float = 0.8,
) -> LineCollection:
    """Draw the path ``(x, y)`` [m] coloured by ``values``, with a colour bar labelled ``label``.

    ``linewidth`` is in points; ``shrink`` scales the colour bar.
    """
    points = np.column_stack([x, y]).reshape(-1, 1, 2)
    segments = np.concatenate([points[:-1], points[1:]], axis=1)
    # Projecting caps overlap neighbouring segments, so no seams show between them.
    # matplotlib's stubs want a Sequence; it takes an (n, 2, 2) array as documented
    lines = LineCollection(segments, cmap=cmap, linewidths=linewidth, capstyle="projecting")  # type: ignore[arg-type]
    lines.set_array(0.5 * (values[:-1] + values[1:]))
    ax.add_collection(lines)
    ax.figure.colorbar(lines, ax=ax, label=label, shrink=shrink)
    ax.set_aspect("equal")
    ax.autoscale_view()
    return lines


def shade_bends(ax: Axes, velodrome: Velodrome, distance_max: float) -> None:
    """Shade the bends (entry to exit) on an axis whose x is race distance [m]."""
    edges = velodrome.breakpoints()
    laps = math.ceil(distance_max / velodrome.lap_length_m)
    for lap in range(laps):
        base = lap * velodrome.lap_length_m
        for start, end in ((edges[1], edges[4]), (edges[5], edges[8])):
            a, b = base + start, min(base + end, distance_max)
            if a < distance_max:
                ax.axvspan(a, b, color="0.9", lw=0, zorder=0)


def save(fig: Figure, path: str | Path) -> Path:
    """Write a figure to ``path`` (format from the suffix), replacing the file atomically.

    matplotlib draws into a temporary file beside ``path`` that replaces it only when the
    figure is whole (:func:`pacing._atomic.atomic_open`): a failed or interrupted write
    leaves the old file as it was.
    """
    path = Path(path)
    fmt = path.suffix[1:].lower() or None  # None: matplotlib's default format, as before
    try:
        with atomic_open(path, "wb") as file:
            fig.savefig(file, format=fmt, dpi=130)
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise ValueError(f"cannot write figure {path}: {reason}") from None
    return path


# --------------------------------------------------------------------------------------------
# Helpers for ride figures


def drawable(ride: Ride) -> dict[str, np.ndarray]:
    """The ride's series as float arrays, refusing drawn ones that are broken.

    Raises
    ------
    ValueError
        If a series of :data:`PLOT_LIMITS` holds a value that is not finite or beyond its
        limit (matplotlib would fail on it, or draw nothing readable).
    """
    series = {name: np.asarray(values, dtype=float) for name, values in ride.series.items()}
    for name, limit in PLOT_LIMITS.items():
        values = series.get(name)
        if values is None or values.size == 0:
            continue
        unit = SERIES_UNITS.get(name, "")
        if not np.all(np.isfinite(values)):
            bad = int(np.count_nonzero(~np.isfinite(values)))
            raise ValueError(f"cannot plot {name}: {bad} of its values are not finite")
        worst = float(np.max(np.abs(values)))
        if worst > limit:
            raise ValueError(
                f"cannot plot {name}: {worst:.3g} {unit} is beyond the {limit:g} {unit} a ride "
                f"can reach"
            )
    return series


def ride_title(ride: Ride, what: str) -> str:
    """``"<problem> (<label>): <what>; finish m:ss.sss"`` (or ``"not finished"``)."""
    finish = ride.finish_time_s
    done = f"finish {clock(finish)}" if finish is not None else "not finished"
    return f"{ride.problem.name} ({ride.label}): {what}; {done}"


DISTANCE_TICKS_M = (100.0, 500.0, 1000.0, 2000.0, 5000.0, 10000.0, 20000.0)
"""Steps of a distance axis's labelled ticks [m]: the finest that labels at most
:data:`MOST_DISTANCE_TICKS` (a 4 km every 500 m, an hour's 55 km every 5 km)."""
MOST_DISTANCE_TICKS = 12


def distance_step(end: float) -> float:
    """The step [m] of a distance axis to ``end`` [m] (:data:`DISTANCE_TICKS_M`)."""
    fits = [step for step in DISTANCE_TICKS_M if end / step <= MOST_DISTANCE_TICKS]
    return fits[0] if fits else DISTANCE_TICKS_M[-1]


def distance_axis(ax: Axes, problem: Problem, end: float) -> None:
    """Race-distance x axis to ``end`` [m]: bends shaded, ticks by :func:`distance_step`.

    Minor ticks mark every lap.
    """
    shade_bends(ax, problem.velodrome, end)
    ax.set_xlim(0, end)
    ax.xaxis.set_major_locator(MultipleLocator(distance_step(end)))
    ax.xaxis.set_minor_locator(MultipleLocator(problem.velodrome.lap_length_m))
    ax.grid(alpha=0.35, which="major")
    ax.grid(alpha=0.15, which="minor", axis="x")


def bend_legend_patch() -> Patch:
    return Patch(facecolor="0.9", edgecolor="none", label="bends (shaded)")


def speed_limits(speed_kmh: np.ndarray, distance: np.ndarray, lap: float) -> tuple[float, float]:
    """Speed-axis limits that show the bends' few km/h, letting the standing start run off."""
    after = speed_kmh[distance > lap] if np.any(distance > lap) else speed_kmh
    top = float(np.nanmax(speed_kmh)) + 1.0
    low = float(np.nanmin(after)) - 4.0
    return max(0.0, math.floor(low)), math.ceil(top)
