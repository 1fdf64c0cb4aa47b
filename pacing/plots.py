"""Figures, drawn with matplotlib's object API (no pyplot, no global state, no display).

Every function returns a :class:`matplotlib.figure.Figure` that belongs to no pyplot
window, so importing this module selects no backend and leaves a notebook's alone;
:func:`save` writes a figure to a file. Ride figures take any :class:`pacing.ride.Ride` (an
:class:`pacing.optimize.OptimalPacing`, a :class:`pacing.simulate.SimulationResult`...) and
draw its problem's track and rider (``problem=`` draws another's, or gives the problem to a
result that does not carry it) from the series of :data:`pacing.ride.SERIES_NAMES`.
A series that is not finite or beyond :data:`PLOT_LIMITS` is refused with a ValueError.

Race distance is on the wheel path (the measurement line); bends (entry to exit) are shaded
grey; speeds are drawn in km/h.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from matplotlib.ticker import MultipleLocator

from pacing.analysis import ActualSplits, predicted_times, ride_of
from pacing.optimize import OptimalPacing
from pacing.problem import Problem
from pacing.ride import SERIES_UNITS, Ride, clock
from pacing.simulate import SimulationResult
from pacing.velodrome import Velodrome

__all__ = [
    "PLOT_LIMITS",
    "agreement_figure",
    "clock",
    "comparison_figure",
    "lap_average",
    "lap_figure",
    "lean_w_prime_figure",
    "power_speed_figure",
    "predicted_times",
    "ride_figure",
    "save",
    "sensitivity_figure",
    "shade_bends",
    "simulation_figure",
    "splits_figure",
    "track_figure",
]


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


def _coloured_path(ax, x, y, values, cmap, label, *, linewidth=4, shrink=0.8):
    points = np.column_stack([x, y]).reshape(-1, 1, 2)
    segments = np.concatenate([points[:-1], points[1:]], axis=1)
    # Projecting caps overlap neighbouring segments, so no seams show between them.
    lines = LineCollection(segments, cmap=cmap, linewidths=linewidth, capstyle="projecting")
    lines.set_array(0.5 * (values[:-1] + values[1:]))
    ax.add_collection(lines)
    ax.figure.colorbar(lines, ax=ax, label=label, shrink=shrink)
    ax.set_aspect("equal")
    ax.autoscale_view()
    return lines


def shade_bends(ax, velodrome: Velodrome, distance_max: float) -> None:
    """Shade the bends (entry to exit) on an axis whose x is race distance [m]."""
    edges = velodrome.breakpoints()
    laps = math.ceil(distance_max / velodrome.lap_length_m)
    for lap in range(laps):
        base = lap * velodrome.lap_length_m
        for start, end in ((edges[1], edges[4]), (edges[5], edges[8])):
            a, b = base + start, min(base + end, distance_max)
            if a < distance_max:
                ax.axvspan(a, b, color="0.9", lw=0, zorder=0)


def track_figure(velodrome: Velodrome) -> Figure:
    """Plan view coloured by banking, and curvature and banking against lap distance."""
    fig = Figure(figsize=(11, 4.8), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=[1.1, 1])
    plan = fig.add_subplot(grid[:, 0])
    s, x, y = velodrome.layout(1001)
    banking = np.degrees(velodrome.banking(s))
    _coloured_path(plan, x, y, banking, "viridis", "banking [deg]")
    plan.plot([0], [0], "k|", ms=16, mew=2)
    plan.annotate("pursuit line (lap 0 m)", (0, 0), (4, -6), fontsize=8)
    plan.set_xlabel("x [m]")
    plan.set_ylabel("y [m]")
    plan.set_title(f"{velodrome.name}: {velodrome.lap_length_m:g} m lap (wheel path)")

    ax_k = fig.add_subplot(grid[0, 1])
    ax_b = fig.add_subplot(grid[1, 1], sharex=ax_k)
    fine = np.linspace(0, velodrome.lap_length_m, 2001)
    ax_k.plot(fine, velodrome.curvature(fine), color="C0")
    ax_k.set_ylabel("curvature [1/m]")
    ax_b.plot(fine, np.degrees(velodrome.banking(fine)), color="C2")
    ax_b.set_ylabel("banking [deg]")
    ax_b.set_xlabel("lap distance [m]")
    for ax in (ax_k, ax_b):
        shade_bends(ax, velodrome, velodrome.lap_length_m)
        for edge in velodrome.breakpoints()[1:-1]:
            ax.axvline(edge, color="0.6", lw=0.6, ls=":")
        ax.grid(alpha=0.3)
    return fig


def save(fig: Figure, path: str | Path) -> Path:
    """Write a figure to ``path`` (format from the suffix)."""
    path = Path(path)
    try:
        fig.savefig(path, dpi=130)
    except (OSError, ValueError) as exc:
        raise ValueError(f"cannot write figure {path}: {exc}") from None
    return path


# --------------------------------------------------------------------------------------------
# Helpers for ride figures


def _ride_and_problem(result: Ride, problem: Problem | None) -> tuple[Ride, Problem]:
    """The ride, and the problem to draw: ``problem``, else the ride's own."""
    ride = ride_of(result, problem)
    return ride, problem if problem is not None else ride.problem


def _drawable(ride: Ride) -> dict[str, np.ndarray]:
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


def _kind(result: Ride) -> str:
    """What rode, for titles: ``"optimum"``, ``"simulation, <procedure>"`` or ``"ride"``."""
    if isinstance(result, OptimalPacing):
        return "optimum"
    if isinstance(result, SimulationResult):
        return f"simulation, {result.mode}"
    return "ride"


def _title(result: Ride, problem: Problem, what: str) -> str:
    finish = result.finish_time_s
    done = f"finish {clock(finish)}" if finish is not None else "not finished"
    return f"{problem.name} ({_kind(result)}): {what}; {done}"


def _distance_axis(ax, problem, end: float) -> None:
    """Race-distance x axis: bends shaded, ticks every 500 m, minor ticks every lap."""
    shade_bends(ax, problem.velodrome, end)
    ax.set_xlim(0, end)
    ax.xaxis.set_major_locator(MultipleLocator(500 if end > 1500 else 100))
    ax.xaxis.set_minor_locator(MultipleLocator(problem.velodrome.lap_length_m))
    ax.grid(alpha=0.35, which="major")
    ax.grid(alpha=0.15, which="minor", axis="x")


def _bend_legend_patch() -> Patch:
    return Patch(facecolor="0.9", edgecolor="none", label="bends (shaded)")


def _speed_limits(speed_kmh: np.ndarray, distance: np.ndarray, lap: float) -> tuple[float, float]:
    """Speed-axis limits that show the bends' few km/h, letting the standing start run off."""
    after = speed_kmh[distance > lap] if np.any(distance > lap) else speed_kmh
    top = float(np.nanmax(speed_kmh)) + 1.0
    low = float(np.nanmin(after)) - 4.0
    return max(0.0, math.floor(low)), math.ceil(top)


# --------------------------------------------------------------------------------------------
# Ride figures


def _power_panel(ax, s, problem, *, limit=True):
    d = s["distance_m"]
    if "power_requested_w" in s and np.any(np.abs(s["power_requested_w"] - s["power_w"]) > 1):
        ax.plot(d, s["power_requested_w"], color="0.5", lw=0.8, ls="--", label="requested")
    ax.plot(d, s["power_w"], color=POWER_COLOUR, lw=1.4, label="crank power")
    if limit and "power_limit_w" in s:
        ax.plot(d, s["power_limit_w"], color="C1", lw=0.9, ls=":", label="pedalling limit")
    ax.axhline(problem.rider.cp_w, color="k", lw=0.9, ls="--", label="CP")
    ax.set_ylabel("power [W]")
    ax.set_ylim(0, 1.08 * max(float(np.nanmax(s["power_w"])), problem.rider.cp_w))
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=[*handles, _bend_legend_patch()], loc="center right", fontsize=9)


def _speed_panel(ax, s, problem):
    d = s["distance_m"]
    wheel, com = KMH * s["speed_wheel_mps"], KMH * s["speed_com_mps"]
    ax.plot(d, wheel, color=WHEEL_COLOUR, lw=1.1, label="wheels (what a lap timer sees)")
    ax.plot(d, com, color=COM_COLOUR, lw=1.1, label="centre of mass")
    low, top = _speed_limits(wheel, d, problem.velodrome.lap_length_m)
    ax.set_ylim(low, top)
    ax.set_ylabel("speed [km/h]")
    ax.legend(loc="lower right", fontsize=9)
    if low > 0:
        ax.annotate(
            "standing start\nbelow the axis",
            (0.035, 0.04),
            xycoords="axes fraction",
            fontsize=8,
            color="0.35",
        )


def _lean_panel(ax, s, problem, end):
    fine = np.linspace(0, end, max(2000, int(end * 2)))
    ax.plot(
        fine,
        np.degrees(problem.velodrome.banking(fine)),
        color="0.45",
        lw=0.9,
        ls="--",
        label="track banking",
    )
    ax.plot(s["distance_m"], s["lean_deg"], color="C4", lw=1.2, label="lean from vertical")
    ax.set_ylabel("angle [deg]")
    ax.set_ylim(0, max(60.0, float(np.nanmax(s["lean_deg"])) + 5))
    ax.legend(loc="upper right", ncols=2, fontsize=9)


def _w_prime_panel(ax, s, problem):
    d = s["distance_m"]
    w0 = problem.rider.w_prime_j / 1000
    ax.plot(d, s["w_prime_balance_j"] / 1000, color="C5", lw=1.4, label="differential model")
    low = min(0.0, float(np.nanmin(s["w_prime_balance_j"])) / 1000)
    if "w_prime_balance_integral_j" in s:
        integral = s["w_prime_balance_integral_j"] / 1000
        ax.plot(d, integral, color="C6", lw=1.1, ls="--", label="integral model")
        low = min(low, float(np.nanmin(integral)))
    ax.axhline(w0, color="0.5", lw=0.8, ls=":", label=f"W' = {w0:g} kJ")
    ax.axhline(0.0, color="k", lw=0.9)
    ax.set_ylim(low - 0.05 * w0, 1.12 * w0)
    ax.set_ylabel("W' balance [kJ]")
    ax.legend(loc="upper right", fontsize=9, ncols=3)


def _ride_panels(result, problem, panels, what, heights=None) -> Figure:
    ride, problem = _ride_and_problem(result, problem)
    s = _drawable(ride)
    d = s["distance_m"]
    end = float(d[-1]) if d.size else problem.event.distance_m
    fig = Figure(figsize=(11, 1.0 + 2.9 * len(panels)), layout="constrained")
    axes = fig.subplots(len(panels), 1, sharex=True, height_ratios=heights, squeeze=False)[:, 0]
    for ax, panel in zip(axes, panels, strict=True):
        if panel == "power":
            _power_panel(ax, s, problem)
        elif panel == "speed":
            _speed_panel(ax, s, problem)
        elif panel == "lean":
            _lean_panel(ax, s, problem, end)
        else:
            _w_prime_panel(ax, s, problem)
        _distance_axis(ax, problem, end)
    axes[0].set_title(_title(result, problem, what))
    axes[-1].set_xlabel("race distance [m] (wheel path)")
    return fig


def power_speed_figure(result: Ride, problem: Problem | None = None) -> Figure:
    """Power and speed (wheels and centre of mass) against race distance, bends shaded.

    Parameters
    ----------
    result : Ride
        The ride.
    problem : Problem, optional
        The problem to draw; default the ride's own.

    Returns
    -------
    matplotlib.figure.Figure
    """
    return _ride_panels(result, problem, ("power", "speed"), "power and speed")


def lean_w_prime_figure(result: Ride, problem: Problem | None = None) -> Figure:
    """Lean angle (with the track's banking) and W' balance against race distance.

    Lean is from the vertical (0 upright); where it equals the banking the bicycle stands
    square to the track (no camber, no scrub, eq. 16).

    Parameters
    ----------
    result : Ride
        The ride.
    problem : Problem, optional
        The problem to draw; default the ride's own.

    Returns
    -------
    matplotlib.figure.Figure
    """
    return _ride_panels(result, problem, ("lean", "w_prime"), "lean and W' balance")


def ride_figure(result: Ride, problem: Problem | None = None) -> Figure:
    """Power, speed, lean and W' balance against race distance in one figure.

    The figure of ``pacing optimize --plot``.

    Parameters
    ----------
    result : Ride
        The ride.
    problem : Problem, optional
        The problem to draw; default the ride's own.

    Returns
    -------
    matplotlib.figure.Figure
    """
    return _ride_panels(
        result,
        problem,
        ("power", "speed", "lean", "w_prime"),
        "power, speed, lean and W' balance",
        heights=[1.2, 1.2, 0.9, 0.9],
    )


def simulation_figure(result: Ride, problem: Problem | None = None) -> Figure:
    """Power, speeds and W' balance against race distance, bends shaded.

    The figure of ``pacing simulate --plot`` (formerly ``pacing.plots_ride``).

    Parameters
    ----------
    result : Ride
        The ride.
    problem : Problem, optional
        The problem to draw; default the ride's own.

    Returns
    -------
    matplotlib.figure.Figure
    """
    return _ride_panels(
        result,
        problem,
        ("power", "speed", "w_prime"),
        "power, speed and W' balance",
        heights=[1.2, 1.2, 1],
    )


def lap_average(
    result: Ride, problem: Problem | None = None, *, lap: int | None = None, points: int = 501
) -> dict[str, Any]:
    """Speeds over one lap, or averaged over the laps of the race's steady middle.

    Parameters
    ----------
    result : Ride
        The ride.
    problem : Problem, optional
        The problem to draw; default the ride's own.
    lap : int, optional
        Lap number from 1. None averages laps 2 to N-1 of the N whole laps ridden (laps 2-15
        of a 4 km pursuit on a 250 m track), leaving out the standing start and the finish;
        with fewer than three whole laps, the last whole lap.
    points : int
        Lap-distance samples.

    Returns
    -------
    dict
        ``lap_distance_m``; ``speed_wheel_mps`` and ``speed_com_mps`` (mean over the laps),
        ``speed_wheel_laps_mps`` (one row per lap),
        ``power_w`` (mean), ``laps`` (the lap numbers used) and ``label`` (e.g.
        ``"mean of laps 2-15"``).
    """
    ride, problem = _ride_and_problem(result, problem)
    s = _drawable(ride)
    length = problem.velodrome.lap_length_m
    whole = math.floor(float(s["distance_m"][-1]) / length + 1e-9)
    if whole < 1:
        raise ValueError(
            f"the ride covers {float(s['distance_m'][-1]):.1f} m, less than one {length:g} m lap"
        )
    if lap is None:
        laps = list(range(2, whole)) if whole >= 3 else [whole]
        label = f"mean of laps {laps[0]}-{laps[-1]}" if len(laps) > 1 else f"lap {laps[0]}"
    else:
        if not isinstance(lap, int) or not 1 <= lap <= whole:
            raise ValueError(f"lap must be a whole lap ridden, 1 to {whole}, got {lap!r}")
        laps, label = [lap], f"lap {lap}"
    x = np.linspace(0.0, length, points)
    d = s["distance_m"]
    # Distance never decreases, but a start from rest can repeat it: keep the last of equals.
    keep = np.append(np.diff(d) > 0, True)
    rows = {name: [] for name in ("speed_wheel_mps", "speed_com_mps", "power_w")}
    for k in laps:
        at = (k - 1) * length + x
        for name in rows:
            rows[name].append(np.interp(at, d[keep], s[name][keep]))
    stack = {name: np.vstack(values) for name, values in rows.items()}
    return {
        "lap_distance_m": x,
        "speed_wheel_mps": stack["speed_wheel_mps"].mean(axis=0),
        "speed_com_mps": stack["speed_com_mps"].mean(axis=0),
        "speed_wheel_laps_mps": stack["speed_wheel_mps"],
        "power_w": stack["power_w"].mean(axis=0),
        "laps": laps,
        "label": label,
    }


def lap_figure(result: Ride, problem: Problem | None = None, *, lap: int | None = None) -> Figure:
    """The lap in plan view coloured by wheel speed, and speeds and power around the lap.

    Race distance is mapped to lap distance (modulo the lap length) onto the plan view of
    :meth:`pacing.velodrome.Velodrome.layout`.

    Parameters
    ----------
    result : Ride
        The ride.
    problem : Problem, optional
        The problem to draw; default the ride's own.
    lap : int, optional
        One lap (from 1), or None for the mean of the middle laps (see :func:`lap_average`);
        the title says which.

    Returns
    -------
    matplotlib.figure.Figure
    """
    ride, problem = _ride_and_problem(result, problem)
    v = problem.velodrome
    mean = lap_average(ride, problem, lap=lap)
    fig = Figure(figsize=(12, 5.6), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=[1.15, 1])
    plan = fig.add_subplot(grid[:, 0])
    s, x, y = v.layout(1001)
    wheel = KMH * np.interp(s, mean["lap_distance_m"], mean["speed_wheel_mps"])
    _coloured_path(plan, x, y, wheel, "plasma", "wheel speed [km/h]", linewidth=8, shrink=0.6)
    plan.plot([0], [0], "k|", ms=22, mew=2.5)
    plan.annotate(
        "pursuit line",
        (0, 0),
        (0, -16),
        textcoords="offset points",
        fontsize=9,
        ha="center",
        va="top",
    )
    # Direction of travel (anticlockwise, infield on the rider's left) and the fastest point.
    plan.annotate(
        "direction of travel",
        (12.0, 6.0),
        (-12.0, 6.0),
        arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.5},
        fontsize=9,
        va="center",
        ha="right",
    )
    fastest = int(np.argmax(wheel))
    plan.plot(x[fastest], y[fastest], "o", mfc="none", mec="k", ms=12, mew=1.5)
    plan.annotate(
        f"fastest {wheel[fastest]:.1f} km/h\nat {s[fastest]:.0f} m",
        (x[fastest], y[fastest]),
        (8, 8),
        textcoords="offset points",
        fontsize=9,
    )
    plan.set_xlabel("x [m]")
    plan.set_ylabel("y [m]")
    pad = 0.12 * (x.max() - x.min())
    plan.set_xlim(x.min() - pad, x.max() + pad)
    plan.set_ylim(y.min() - pad, y.max() + pad)
    plan.set_title(f"{v.name}: wheel speed, {mean['label']}")

    ax_v = fig.add_subplot(grid[0, 1])
    ax_p = fig.add_subplot(grid[1, 1], sharex=ax_v)
    d = mean["lap_distance_m"]
    if len(mean["laps"]) > 1:
        for i, single in enumerate(mean["speed_wheel_laps_mps"]):
            label = "wheels, each lap" if i == 0 else None
            ax_v.plot(d, KMH * single, color=WHEEL_COLOUR, lw=0.5, alpha=0.3, label=label)
    ax_v.plot(d, KMH * mean["speed_wheel_mps"], color=WHEEL_COLOUR, lw=1.6, label="wheels")
    ax_v.plot(d, KMH * mean["speed_com_mps"], color=COM_COLOUR, lw=1.6, label="centre of mass")
    ax_v.set_ylabel("speed [km/h]")
    ax_v.legend(loc="best", fontsize=8)
    ax_v.set_title(f"around the lap ({mean['label']})")
    ax_p.plot(d, mean["power_w"], color=POWER_COLOUR, lw=1.6, label="crank power")
    ax_p.axhline(problem.rider.cp_w, color="k", lw=0.9, ls="--", label="CP")
    ax_p.set_ylabel("power [W]")
    ax_p.set_xlabel("lap distance from the pursuit line [m]")
    ax_p.legend(loc="lower center", fontsize=8, ncols=2)
    for ax in (ax_v, ax_p):
        shade_bends(ax, v, v.lap_length_m)
        ax.set_xlim(0, v.lap_length_m)
        ax.grid(alpha=0.35)
    return fig


def _difference_figure(
    distance, predicted, actual, *, title: str, predicted_label: str, actual_label: str
) -> Figure:
    distance = np.asarray(distance, dtype=float)
    diff = np.asarray(predicted, dtype=float) - np.asarray(actual, dtype=float)
    # Milliseconds when the differences are small (a check), else seconds.
    small = np.all(np.abs(diff[np.isfinite(diff)]) < 0.1)
    scale, unit = (1000.0, "ms") if small else (1.0, "s")
    diff = diff * scale
    fig = Figure(figsize=(11, 7), layout="constrained")
    ax_c, ax_i = fig.subplots(2, 1, sharex=True)
    ax_c.axhline(0.0, color="k", lw=0.9)
    ax_c.plot(distance, diff, "o-", color="C0", lw=1.4, ms=4)
    finite = np.flatnonzero(np.isfinite(diff))
    if finite.size:
        last = finite[-1]
        low, high = ax_c.get_ylim()
        upper = diff[last] < 0.5 * (low + high)
        ax_c.text(
            0.99,
            0.95 if upper else 0.05,
            f"{diff[last]:+.{1 if small else 2}f} {unit} at {distance[last]:g} m",
            transform=ax_c.transAxes,
            ha="right",
            va="top" if upper else "bottom",
            fontsize=11,
            fontweight="bold",
            bbox={"facecolor": "white", "edgecolor": "0.7", "alpha": 0.9},
        )
    ax_c.set_ylabel(f"{predicted_label} − {actual_label}\ncumulative time [{unit}]")
    ax_c.set_title(title)
    ax_c.annotate(
        f"above 0: {predicted_label} behind (slower)\nbelow 0: {predicted_label} ahead (faster)",
        (0.01, 0.97),
        xycoords="axes fraction",
        va="top",
        fontsize=8,
        color="0.35",
        bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8},
    )
    start = np.concatenate([[0.0], distance[:-1]])
    interval = np.diff(np.concatenate([[0.0], diff]))
    colours = np.where(interval > 0, "C3", "C0")
    ax_i.bar(start, interval, width=distance - start, align="edge", color=colours, alpha=0.8)
    ax_i.axhline(0.0, color="k", lw=0.9)
    ax_i.set_ylabel(f"difference per split\ninterval [{unit}]")
    ax_i.set_xlabel("race distance [m]")
    for ax in (ax_c, ax_i):
        ax.grid(alpha=0.35)
        ax.set_xlim(0, float(distance[-1]) * 1.01)
        if distance[-1] > 1500:
            ax.xaxis.set_major_locator(MultipleLocator(500))
    return fig


def splits_figure(
    result: Ride, actual: ActualSplits, problem: Problem | None = None, *, label: str = "model"
) -> Figure:
    """Predicted minus actual split times against distance (Lukes et al. 2012, Figure 8).

    Parameters
    ----------
    result : Ride
        The prediction.
    actual : ActualSplits
        The ridden splits (:class:`pacing.analysis.ActualSplits`).
    problem : Problem, optional
        The problem ridden; default the ride's own.
    label : str
        Name of the prediction in labels.

    Returns
    -------
    matplotlib.figure.Figure
        Top: the cumulative difference at each split (positive: the model is slower than
        the ride). Bottom: the difference gained or lost over each split interval.
    """
    ride, problem = _ride_and_problem(result, problem)
    _drawable(ride)
    distance = np.asarray(actual.distance_m, dtype=float)
    ridden = np.asarray(actual.time_s, dtype=float)
    predicted = predicted_times(ride, distance)
    source = actual.source
    title = f"{problem.name}: {label} against ridden splits" + (f" ({source})" if source else "")
    return _difference_figure(
        distance, predicted, ridden, title=title, predicted_label=label, actual_label="ridden"
    )


def agreement_figure(optimum: Ride, replay: Ride) -> Figure:
    """Replay minus optimum at each half lap: the forward simulation as a check.

    Parameters
    ----------
    optimum : OptimalPacing
        The optimiser's result.
    replay : SimulationResult
        Its power against time ridden through :func:`pacing.simulate.simulate`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    optimum = ride_of(optimum)
    distance = np.array([s.distance_m for s in optimum.splits])
    reference = np.array([s.time_s for s in optimum.splits])
    replayed = predicted_times(replay, distance, optimum.problem)
    replayed_finish = (
        clock(replay.finish_time_s) if replay.finish_time_s is not None else "(not finished)"
    )
    title = (
        f"{optimum.problem.name}: optimum {clock(optimum.finish_time_s)} replayed by the "
        f"simulator {replayed_finish}"
    )
    return _difference_figure(
        distance,
        replayed,
        reference,
        title=title,
        predicted_label="replay",
        actual_label="optimum",
    )


def _quantity(value, unit: str) -> str:
    """``"0.01 m^2"``, or the bare number for a dimensionless unit ("", "-", "1")."""
    unit = (unit or "").strip()
    return f"{value:g}" if unit in ("", "-", "1") else f"{value:g} {unit}"


def sensitivity_figure(report: Any, *, top: int | None = None) -> Figure:
    """Ranking of parameters by their effect on finish time: horizontal bars.

    Parameters
    ----------
    report : SensitivityReport-like
        Anything with ``rows`` (each with ``label``, ``value``, ``unit``, ``step``,
        ``step_unit`` and ``seconds_per_step``), ``finish_time_s`` and ``method``.
    top : int, optional
        Show only the ``top`` largest effects.

    Returns
    -------
    matplotlib.figure.Figure
        One bar per parameter, seconds of finish time per practical step (the step the
        label names, in the direction of an increase); red bars cost time, blue bars save
        it.
    """
    rows = sorted(report.rows, key=lambda r: abs(r.seconds_per_step), reverse=True)
    if top is not None:
        rows = rows[:top]
    if not rows:
        raise ValueError("the sensitivity report has no rows to plot")
    rows = rows[::-1]  # largest at the top
    values = np.array([r.seconds_per_step for r in rows], dtype=float)
    labels = [
        f"{r.label}\n+{getattr(r, 'step_text', None) or _quantity(r.step, r.step_unit)} "
        f"(now {_quantity(float(f'{r.value:.4g}'), r.unit)})"
        for r in rows
    ]
    fig = Figure(figsize=(10, 1.0 + 0.55 * len(rows)), layout="constrained")
    ax = fig.subplots()
    colours = np.where(values > 0, "C3", "C0")
    ax.barh(np.arange(len(rows)), values, color=colours, alpha=0.85)
    ax.set_yticks(np.arange(len(rows)), labels, fontsize=9)
    ax.axvline(0.0, color="k", lw=0.9)
    span = float(np.max(np.abs(values))) or 1.0
    for i, value in enumerate(values):
        ax.annotate(
            f"{value:+.2f} s",
            (value, i),
            (4 if value >= 0 else -4, 0),
            textcoords="offset points",
            ha="left" if value >= 0 else "right",
            va="center",
            fontsize=9,
        )
    ax.set_xlim(-1.3 * span if values.min() < 0 else 0, 1.3 * span if values.max() > 0 else 0)
    ax.set_xlabel("change in finish time per step [s]  (red: slower, blue: faster)")
    ax.grid(alpha=0.35, axis="x")
    ax.set_title(
        f"What a practical step of each parameter is worth (finish {clock(report.finish_time_s)},"
        f" {report.method})"
    )
    return fig


def comparison_figure(comparison: Any) -> Figure:
    """Two scenarios lap by lap: lap times, and the gap (other minus base) lap by lap.

    Parameters
    ----------
    comparison : pacing.compare.Comparison
        The two optima.

    Returns
    -------
    matplotlib.figure.Figure
    """
    rows = comparison.lap_rows()
    laps = np.array([r["lap"] for r in rows])
    base = np.array([r["base_lap_s"] for r in rows])
    other = np.array([r["other_lap_s"] for r in rows])
    gap = np.array([r["cumulative_difference_s"] for r in rows])
    fig = Figure(figsize=(11, 7), layout="constrained")
    ax_t, ax_d = fig.subplots(2, 1, sharex=True)
    ax_t.plot(laps, base, "o-", color="C0", label=f"base: {comparison.base_label}")
    ax_t.plot(laps, other, "s-", color="C3", label=f"other: {comparison.other_label}")
    ax_t.set_ylabel("lap time [s]")
    ax_t.legend(loc="upper right", fontsize=9)
    steady = np.concatenate([base[1:], other[1:]]) if base.size > 1 else base
    ax_t.set_ylim(float(steady.min()) - 0.5, float(steady.max()) + 0.5)
    if base.size > 1:
        ax_t.annotate(
            f"lap 1 (standing start, off the axis): {base[0]:.2f} s and {other[0]:.2f} s",
            (0.45, 0.95),
            xycoords="axes fraction",
            va="top",
            ha="center",
            fontsize=8,
            color="0.35",
        )
    ax_t.set_title(
        f"{comparison.other_label} against {comparison.base_label}: "
        f"{comparison.finish_difference_s:+.3f} s at the finish"
    )
    per_lap = np.array([r["difference_s"] for r in rows])
    ax_d.bar(laps, per_lap, color=np.where(per_lap > 0, "C3", "C0"), alpha=0.8, label="per lap")
    ax_d.plot(laps, gap, "k.-", label="cumulative")
    ax_d.axhline(0.0, color="k", lw=0.9)
    ax_d.set_ylabel("other − base [s]")
    ax_d.set_xlabel("lap")
    ax_d.legend(loc="best", fontsize=9)
    for ax in (ax_t, ax_d):
        ax.grid(alpha=0.35)
        ax.xaxis.set_major_locator(MultipleLocator(1))
        ax.set_xlim(0.4, laps[-1] + 0.6)
    return fig
