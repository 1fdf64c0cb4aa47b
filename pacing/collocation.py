"""Direct collocation: the method apart from the problem.

:class:`Collocation` says how the optimiser discretises a race (intervals, degree, scheme,
mesh grading, smoothing, solver settings). The helpers here build the Lagrange collocation
matrices and a race-phase mesh whose knots sit on the velodrome's region boundaries and
half-lap marks, written as recipes so knot positions can be CasADi expressions of the track
geometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import casadi as ca
import numpy as np

from pacing import velodrome as track_geometry
from pacing.problem import Problem


@dataclass(frozen=True)
class Collocation:
    """How the problem is discretised and solved.

    Parameters
    ----------
    intervals : int
        Collocation intervals over the race phase (distance), as a target: each velodrome
        piece (a region, or half a straight) gets a share in proportion to its length,
        finer over the first lap, and at least one, so a 4 km race on a 250 m track never
        has fewer than 162 (the default 160 gives 196).
    degree : int
        Collocation points per interval (1-9).
    scheme : {"radau", "legendre"}
        Collocation points: Radau IIA (stiffly accurate, includes the interval end) or
        Gauss-Legendre.
    start_intervals : int
        Intervals of the start phase (time), graded finer towards the gun.
    start_phase_m : float or None
        Length of the start phase [m]; default ``min(10, 0.8 * half the straight)`` so that
        the start phase lies on the home straight.
    first_lap_refinement : float
        How much finer the mesh is over the first lap than later.
    smoothing : float
        Weight ``eps`` of the penalty ``eps * integral (dF/ds)^2 ds`` on the pedal force over
        the race phase [s m/N^2], from differences between successive collocation points so
        that it does not depend on the mesh. It removes the chattering a singular arc invites
        and makes IPOPT converge in a few dozen iterations; the default costs about 1 ms of
        finish time (measured: 250.6832 s against 250.6821 s at a tenth of it).
    tolerance : float
        IPOPT's convergence tolerance.
    max_iterations : int
        IPOPT's iteration limit.
    """

    intervals: int = 160
    degree: int = 3
    scheme: Literal["radau", "legendre"] = "radau"
    start_intervals: int = 12
    start_phase_m: float | None = None
    first_lap_refinement: float = 2.0
    smoothing: float = 1e-5
    tolerance: float = 1e-8
    max_iterations: int = 1000

    def __post_init__(self):
        if not isinstance(self.intervals, int) or not 16 <= self.intervals <= 20000:
            raise ValueError(
                f"collocation.intervals must be in [16, 20000], got {self.intervals!r}"
            )
        if not isinstance(self.degree, int) or not 1 <= self.degree <= 9:
            raise ValueError(f"collocation.degree must be in [1, 9], got {self.degree!r}")
        if self.scheme not in ("radau", "legendre"):
            raise ValueError(
                f"collocation.scheme must be 'radau' or 'legendre', got {self.scheme!r}"
            )
        if not isinstance(self.start_intervals, int) or not 2 <= self.start_intervals <= 200:
            raise ValueError(
                f"collocation.start_intervals must be in [2, 200], got {self.start_intervals!r}"
            )
        for name, low, high in (
            ("smoothing", 0.0, 1.0),
            ("tolerance", 1e-14, 1e-2),
            ("first_lap_refinement", 1.0, 20.0),
        ):
            value = getattr(self, name)
            number = isinstance(value, int | float) and not isinstance(value, bool)
            if not number or not math.isfinite(value) or not low <= value <= high:
                raise ValueError(
                    f"collocation.{name} must be in [{low:g}, {high:g}], got {value!r}"
                )
        bad_iterations = not isinstance(self.max_iterations, int) or isinstance(
            self.max_iterations, bool
        )
        if bad_iterations or not 1 <= self.max_iterations <= 100000:
            raise ValueError(
                f"collocation.max_iterations must be in [1, 100000], got {self.max_iterations!r}"
            )
        start = self.start_phase_m
        if start is not None and (
            not isinstance(start, int | float)
            or isinstance(start, bool)
            or not math.isfinite(start)
            or start <= 0
        ):
            raise ValueError(f"collocation.start_phase_m must be a length > 0 m, got {start!r}")


def lagrange_basis(nodes: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Values of the Lagrange basis polynomials on ``nodes`` at points ``at``."""
    basis = np.ones((nodes.size, at.size))
    for j in range(nodes.size):
        for r in range(nodes.size):
            if r != j:
                basis[j] *= (at - nodes[r]) / (nodes[j] - nodes[r])
    return basis


def collocation_matrices(degree: int, scheme: str):
    """Lagrange-basis derivative matrix C, continuity weights D and the points tau."""
    tau = np.append(0.0, ca.collocation_points(degree, scheme))
    n = degree + 1
    c = np.zeros((n, n))
    d = np.zeros(n)
    for j in range(n):
        basis = np.poly1d([1.0])
        for r in range(n):
            if r != j:
                basis *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        d[j] = basis(1.0)
        derivative = np.polyder(basis)
        for r in range(n):
            c[j, r] = derivative(tau[r])
    return tau, c, d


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


def build_mesh(problem: Problem, method: Collocation, start_m: float) -> Mesh:
    """Knots on every region boundary and half-lap mark; pieces shared out by length."""
    v = problem.velodrome
    lap = v.lap_length_m
    edges = edges_with_half_lap(lap, v.bend_radius_m, v.transition_length_m)
    finish = problem.event.distance_m
    points = [(start_m, 0, -1)]
    for i in range(math.ceil(finish / lap) + 1):
        for j, e in enumerate(edges[:-1]):
            if start_m + 1e-6 < i * lap + e < finish - 1e-6:
                points.append((i * lap + e, i, j))
    points.append((finish, 0, -2))
    starts = np.array([pt[0] for pt in points[:-1]])
    share = np.diff([pt[0] for pt in points]) * np.where(
        starts < lap, method.first_lap_refinement, 1.0
    )
    counts = np.maximum(1, np.round(share / share.sum() * method.intervals)).astype(int)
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


def knot_positions(mesh: Mesh, lap_length, bend_radius, transition_length) -> list:
    """Knot positions [m], numbers or CasADi expressions of the geometry."""
    edges = edges_with_half_lap(lap_length, bend_radius, transition_length)

    def point(lap, index):
        if index == -1:
            return mesh.start_m + 0 * lap_length
        if index == -2:
            return mesh.finish_m + 0 * lap_length
        return lap * lap_length + edges[index]

    out = []
    for la, ea, lb, eb, frac in mesh.recipes:
        pa, pb = point(la, ea), point(lb, eb)
        out.append(pa + frac * (pb - pa))
    return out
