"""Scenarios as points of parameter space: an order through them and a start for each solve.

A sweep solves its scenarios along paths through parameter space, each scenario warm-started
(primal and dual) from its solved neighbours (:mod:`pacing.sweeps`). Here are the pieces that
know nothing of the NLP: the scenarios' coordinates (each key scaled to its range over the
sweep, so a step of CdA and a step of CP weigh alike), a nearest-neighbour path through
scenarios that come in no order, the path cut into one lane per worker, and the start
predicted for a point from the solutions of the points solved near it: the nearest one moved
along a linear fit of its neighbours (on a grid, ``x(i, j-1) + x(i-1, j) - x(i-1, j-1)``).

Measured on the default 4 km pursuit, 40 steps of a CdA x CP snake (CP the inner axis):
warm-started from the last solution alone, 40.6 IPOPT iterations a scenario; from the
prediction of its neighbours, 17.8 (benchmarks/README.md, "Sweeps that warm-start").
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = [
    "HISTORY",
    "PATH_MAX",
    "SOLUTION_KEYS",
    "coordinates",
    "lanes",
    "nearest_path",
    "predicted",
]

HISTORY = 30
"""Solved points of a lane kept for its predictions: a snake row back on grids of rows of
up to 15 points."""

PATH_MAX = 5000
"""Most scenarios ordered by :func:`nearest_path` (its cost grows as the square); more keep
their given order."""

SOLUTION_KEYS = ("x", "lam_x", "lam_g")
"""A solution's arrays: the primal point and the bounds' and constraints' multipliers."""


def _number(value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def coordinates(scenarios: Sequence[Mapping[str, Any]]) -> np.ndarray:
    """Each scenario as a point, one column per key, every key scaled to [0, 1] over them.

    A key a scenario does not set (or a value that is no number) is at 0; a key that takes one
    value only is at 0 everywhere.
    """
    keys = list(dict.fromkeys(key for scenario in scenarios for key in scenario))
    table = np.array([[_number(s.get(k)) for k in keys] for s in scenarios], dtype=float)
    table = table.reshape(len(scenarios), len(keys))
    out = np.zeros_like(table)
    for column in range(table.shape[1]):
        values = table[:, column]
        known = values[np.isfinite(values)]
        if known.size and known.max() > known.min():
            out[:, column] = (values - known.min()) / (known.max() - known.min())
    return np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)


def nearest_path(points: np.ndarray) -> list[int]:
    """An order of the points, each next the nearest not yet taken, from the lowest corner.

    Ties go to the earlier point, so a grid given as a snake keeps its snake. More than
    :data:`PATH_MAX` points keep their order.
    """
    count = len(points)
    if count <= 2 or count > PATH_MAX:
        return list(range(count))
    left = np.ones(count, dtype=bool)
    at = int(np.argmin(points.sum(axis=1)))
    order = [at]
    left[at] = False
    for _ in range(count - 1):
        distance = np.linalg.norm(points - points[at], axis=1).round(9)  # ties as ties
        distance[~left] = np.inf
        at = int(np.argmin(distance))
        order.append(at)
        left[at] = False
    return order


def lanes(order: Sequence[int], count: int) -> list[list[int]]:
    """The path ``order`` cut into ``count`` contiguous lanes of sizes that differ by one."""
    count = max(1, min(count, len(order)))
    edges = [round(k * len(order) / count) for k in range(count + 1)]
    return [list(order[a:b]) for a, b in itertools.pairwise(edges)]


def predicted(
    point: np.ndarray, history: Sequence[tuple[np.ndarray, Mapping[str, np.ndarray]]]
) -> dict[str, np.ndarray] | None:
    """A start for ``point`` from the solved ``(point, solution)`` pairs of ``history``.

    The nearest solution, moved by the least-squares linear fit of its neighbours (up to two
    per dimension, within three times the nearest's distance) to ``point``; the nearest alone
    where they do not reach it or reach it only by a long extrapolation. None without history.
    """
    if not history:
        return None
    points = np.array([p for p, _ in history], dtype=float)
    distance = np.linalg.norm(points - point, axis=1)
    order = np.argsort(distance, kind="stable")
    nearest = int(order[0])
    base_point, base = history[nearest]
    near = [int(k) for k in order[1 : 1 + 2 * points.shape[1]]]
    near = [k for k in near if distance[k] <= 3 * distance[nearest] + 1e-12]
    if not near or distance[nearest] == 0:
        return {k: np.asarray(base[k]) for k in SOLUTION_KEYS}
    steps = points[near] - base_point
    weights, *_ = np.linalg.lstsq(steps.T, point - base_point, rcond=1e-8)
    reached = steps.T @ weights
    if np.linalg.norm(reached - (point - base_point)) > 1e-6 or np.abs(weights).sum() > 3:
        return {k: np.asarray(base[k]) for k in SOLUTION_KEYS}
    return {
        k: base[k]
        + sum(w * (history[j][1][k] - base[k]) for w, j in zip(weights, near, strict=True))
        for k in SOLUTION_KEYS
    }
