"""The mesh of a distance-domain phase: knots on region boundaries and half-lap marks.

Knots are written as recipes, so their positions can be CasADi expressions of the track
geometry (and the optimum differentiated with respect to it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from pacing.model import velodrome as track_geometry
from pacing.optimal.collocation import Collocation
from pacing.problem import Problem

__all__ = ["Mesh", "build_mesh", "edges_with_half_lap", "knot_positions"]


@dataclass(frozen=True)
class Mesh:
    """Race-phase knots as recipes that can be evaluated for any track geometry.

    Knot ``k`` lies at ``P(lap_a, a) + frac (P(lap_b, b) - P(lap_a, a))`` where
    ``P(lap, e) = lap * L + e-th edge`` (edges: the lap's piece boundaries with the half-lap
    mark inserted at index 5), or the start-phase end (``e = -1``) or the finish (``e = -2``).
    Written this way, knot positions are CasADi expressions of the bend radius and
    transition length, so the optimum can be differentiated with respect to the geometry.
    """

    recipes: tuple[tuple[int, int, int, int, float], ...]
    start_m: float
    finish_m: float
    lap_marks: tuple[int, ...]
    """Knot indices of every half-lap mark."""
    lap_flags: tuple[bool, ...]
    """For each of ``lap_marks``: True at a whole lap."""


def edges_with_half_lap(lap_length, bend_radius, transition_length) -> list:
    """The lap's piece boundaries with the half-lap mark inserted at index 5."""
    edges = track_geometry.breakpoints(lap_length, bend_radius, transition_length)
    return [*edges[:5], lap_length / 2, *edges[5:]]


def build_mesh(
    problem: Problem,
    method: Collocation,
    start_m: float,
    finish_m: float | None = None,
    span: tuple[float, float] | None = None,
) -> Mesh:
    """Knots on every region boundary and half-lap mark; pieces shared out by length.

    The mesh runs from ``start_m`` to ``finish_m`` (default the event's distance) [m]; the
    method's intervals are shared out over ``span`` [m] (default the mesh's own run), of
    which this mesh may be a part (:attr:`pacing.optimal.ocp.Phase.mesh_span`). A
    ``method.coarse`` mesh keeps only the half-lap marks between the first and the last lap
    (one interval per half lap there): the quick solve that starts a long race's
    (:mod:`pacing.optimal.warm`).
    """
    v = problem.velodrome
    lap = v.lap_length_m
    edges = edges_with_half_lap(lap, v.bend_radius_m, v.transition_length_m)
    finish = problem.event.require_distance("build_mesh") if finish_m is None else finish_m
    points = [(start_m, 0, -1)]
    for i in range(math.ceil(finish / lap) + 1):
        for j, e in enumerate(edges[:-1]):
            at = i * lap + e
            kept = not method.coarse or j in (0, 5) or at < lap or at > finish - lap
            if kept and start_m + 1e-6 < at < finish - 1e-6:
                points.append((at, i, j))
    points.append((finish, 0, -2))
    starts = np.array([pt[0] for pt in points[:-1]])
    share = np.diff([pt[0] for pt in points]) * np.where(
        starts < lap, method.first_lap_refinement, 1.0
    )
    total = share.sum() if span is None else _weighted_length(span, lap, method)
    counts = np.maximum(1, np.round(share / total * method.intervals)).astype(int)
    recipes = []
    for (_, la, ea), (_, lb, eb), n in zip(points[:-1], points[1:], counts, strict=True):
        recipes += [(la, ea, lb, eb, k / n) for k in range(n)]
    recipes.append((0, -2, 0, -2, 0.0))
    marks = [(i, r[1] == 0) for i, r in enumerate(recipes) if r[4] == 0.0 and r[1] in (0, 5)]
    half_laps = finish / (lap / 2)
    if abs(half_laps - round(half_laps)) < 1e-9:
        marks.append((len(recipes) - 1, round(half_laps) % 2 == 0))
    return Mesh(
        tuple(recipes), start_m, finish, tuple(i for i, _ in marks), tuple(f for _, f in marks)
    )


def _weighted_length(span: tuple[float, float], lap: float, method: Collocation) -> float:
    """The length of ``span`` [m] with its part in the first lap weighted as it is refined."""
    start, end = span
    first_lap = max(0.0, min(lap, end) - start)
    return end - start + (method.first_lap_refinement - 1.0) * first_lap


def knot_positions(mesh: Mesh, lap_length, bend_radius, transition_length):
    """Knot positions [m]: a numpy array, or a CasADi column of expressions of the geometry.

    Each knot is a fixed linear combination of the lap length, the lap's edges, the start
    and the finish, so all of them are one matrix product (one CasADi node, not one per knot).
    """
    edges = edges_with_half_lap(lap_length, bend_radius, transition_length)
    n_edges = len(edges)
    weights = np.zeros((len(mesh.recipes), 2 + n_edges))  # [1, lap length, edges...]

    def add(row, lap, index, share):
        if index == -1:
            weights[row, 0] += share * mesh.start_m
        elif index == -2:
            weights[row, 0] += share * mesh.finish_m
        else:
            weights[row, 1] += share * lap
            weights[row, 2 + index] += share

    for row, (la, ea, lb, eb, frac) in enumerate(mesh.recipes):
        add(row, la, ea, 1 - frac)
        add(row, lb, eb, frac)
    if all(isinstance(e, int | float | np.floating) for e in [lap_length, *edges]):
        return weights @ np.array([1.0, lap_length, *edges], dtype=float)
    basis = ca.vertcat(1, lap_length, *edges)
    return ca.mtimes(ca.DM(weights), basis)
