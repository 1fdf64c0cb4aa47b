"""Figures that set things side by side: prediction and ridden splits, optimum and replay.

Also the ranking of parameters by their worth, and two scenarios lap by lap.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MultipleLocator

from pacing.plots._base import distance_step, drawable
from pacing.ridden import ActualSplits, predicted_times
from pacing.ride import Ride, clock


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
        ax.xaxis.set_major_locator(MultipleLocator(distance_step(float(distance[-1]) * 1.01)))
    return fig


def splits_figure(ride: Ride, actual: ActualSplits, *, label: str = "model") -> Figure:
    """Predicted minus actual split times against distance (Lukes et al. 2012, Figure 8).

    Parameters
    ----------
    ride : Ride
        The prediction.
    actual : ActualSplits
        The ridden splits (:class:`pacing.analysis.ActualSplits`).
    label : str
        Name of the prediction in labels.

    Returns
    -------
    matplotlib.figure.Figure
        Top: the cumulative difference at each split (positive: the model is slower than
        the ride). Bottom: the difference gained or lost over each split interval.
    """
    drawable(ride)
    distance = np.asarray(actual.distance_m, dtype=float)
    ridden = np.asarray(actual.time_s, dtype=float)
    predicted = predicted_times(ride, distance)
    source = actual.source
    title = f"{ride.problem.name}: {label} against ridden splits"
    title += f" ({source})" if source else ""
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
        Its power against time ridden through :func:`pacing.simulation.simulate`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    distance = np.array([s.distance_m for s in optimum.splits])
    reference = np.array([s.time_s for s in optimum.splits])
    replayed = predicted_times(replay, distance)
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
    """Ranking of parameters by their effect on the result: horizontal bars.

    The result is the finish time, or for a time-limited event (the hour: the report's
    ``time_limited``) the distance at the gun.

    Parameters
    ----------
    report : SensitivityReport-like
        Anything with ``rows`` (each with ``label``, ``value``, ``unit``, ``step``,
        ``step_text``, ``effect``: seconds, or metres for a time-limited event, and
        optionally ``changeable``), ``finish_time_s``, ``method`` and, for a time-limited
        event, ``time_limited`` and ``finish_distance_m``.
    top : int, optional
        Show only the ``top`` largest effects.

    Returns
    -------
    matplotlib.figure.Figure
        One bar per changeable parameter, the effect of its realistic step (the step the
        label names, signed): seconds of finish time (red bars cost time, blue bars save
        it), or metres at the gun (red bars lose distance, blue bars gain it). The rows
        fixed for the race (``changeable`` false: the venue, physics) are left out, and the
        axis label says how many.
    """
    metres = bool(getattr(report, "time_limited", False))
    rows = [r for r in report.rows if getattr(r, "changeable", True)]
    fixed = len(report.rows) - len(rows)
    rows = sorted(rows, key=lambda r: abs(r.effect), reverse=True)
    if top is not None:
        rows = rows[:top]
    if not rows:
        raise ValueError("the sensitivity report has no rows to plot")
    rows = rows[::-1]  # largest at the top
    values = np.array([r.effect for r in rows], dtype=float)
    labels = [
        f"{r.label}\n{'-' if r.step < 0 else '+'}{r.step_text} "
        f"(now {_quantity(float(f'{r.value:.4g}'), r.unit)})"
        for r in rows
    ]
    fig = Figure(figsize=(10, 1.0 + 0.55 * len(rows)), layout="constrained")
    ax = fig.subplots()
    worse = values < 0 if metres else values > 0
    ax.barh(np.arange(len(rows)), values, color=np.where(worse, "C3", "C0"), alpha=0.85)
    ax.set_yticks(np.arange(len(rows)), labels, fontsize=9)
    ax.axvline(0.0, color="k", lw=0.9)
    _annotate_bars(ax, values, "m" if metres else "s")
    apart = f"\n{fixed} rows fixed for the race (venue, physics) not shown" if fixed else ""
    if metres:
        ax.set_xlabel("change in distance at the gun per step [m]  "
                      f"(red: shorter, blue: farther){apart}")  # fmt: skip
        result = f"{report.finish_distance_m:,.1f} m at the gun"
    else:
        ax.set_xlabel(f"change in finish time per step [s]  (red: slower, blue: faster)"
                      f"{apart}")  # fmt: skip
        result = f"finish {clock(report.finish_time_s)}"
    ax.grid(alpha=0.35, axis="x")
    ax.set_title(f"What a realistic step of each parameter is worth ({result}, {report.method})")
    return fig


def _annotate_bars(ax, values: np.ndarray, unit: str) -> None:
    """Each bar's value at its end, and room for it within the axes."""
    span = float(np.max(np.abs(values))) or 1.0
    for i, value in enumerate(values):
        ax.annotate(
            f"{value:+.2f} {unit}",
            (value, i),
            (4 if value >= 0 else -4, 0),
            textcoords="offset points",
            ha="left" if value >= 0 else "right",
            va="center",
            fontsize=9,
        )
    ax.set_xlim(-1.3 * span if values.min() < 0 else 0, 1.3 * span if values.max() > 0 else 0)


def comparison_figure(comparison: Any) -> Figure:
    """Two scenarios lap by lap: lap times, and the gap (other minus base) lap by lap.

    Parameters
    ----------
    comparison : pacing.comparison.Comparison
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
