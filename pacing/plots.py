"""Figures, drawn with matplotlib's object API (no global state, no display needed)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection

from pacing.velodrome import Velodrome


def _coloured_path(ax, x, y, values, cmap, label):
    points = np.column_stack([x, y]).reshape(-1, 1, 2)
    segments = np.concatenate([points[:-1], points[1:]], axis=1)
    lines = LineCollection(segments, cmap=cmap, linewidths=4)
    lines.set_array(0.5 * (values[:-1] + values[1:]))
    ax.add_collection(lines)
    ax.figure.colorbar(lines, ax=ax, label=label, shrink=0.8)
    ax.set_aspect("equal")
    ax.autoscale_view()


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


def track_figure(velodrome: Velodrome):
    """Plan view coloured by banking, and curvature and banking against lap distance."""
    fig = plt.figure(figsize=(11, 4.8), layout="constrained")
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


def save(fig, path: str | Path) -> Path:
    """Write a figure to ``path`` (format from the suffix) and close it."""
    path = Path(path)
    try:
        fig.savefig(path, dpi=130)
    except (OSError, ValueError) as exc:
        raise ValueError(f"cannot write figure {path}: {exc}") from None
    finally:
        plt.close(fig)
    return path
