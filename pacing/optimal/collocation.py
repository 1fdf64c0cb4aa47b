"""Direct collocation: the method apart from the problem.

:class:`Collocation` says how the optimiser discretises an event (intervals, degree, scheme,
mesh grading, smoothing); :func:`collocation_matrices` and :func:`lagrange_basis` are the
method's polynomials on its points. It knows nothing of a statement:
:class:`pacing.optimal.transcription.Transcription` applies the method to any
:class:`pacing.optimal.ocp.OptimalControlProblem`, on the mesh of :mod:`pacing.optimal.mesh`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import casadi as ca
import numpy as np

from pacing._arguments import ArgumentTypeError, shown

__all__ = [
    "BLOCK_LAPS",
    "SMOOTHING",
    "Collocation",
    "collocation_matrices",
    "lagrange_basis",
]

SMOOTHING = 1e-5
"""Default weight of the penalty on the pedal force's variation [s m/N^2]
(:attr:`Collocation.smoothing`, which documents what it costs)."""
BLOCK_LAPS = 12
"""Most laps of a long race's middle that one lap of its statement stands for
(:attr:`Collocation.block_laps`, :mod:`pacing.optimal.envelope`)."""


@dataclass(frozen=True)
class Collocation:
    """How the problem is discretised (IPOPT's own settings: :class:`IpoptSettings`).

    Parameters
    ----------
    intervals : int
        Collocation intervals of a distance-domain phase, as a target: each velodrome
        piece (a region, or half a straight) gets a share in proportion to its length,
        finer over the first lap, and at least one, so a 4 km race on a 250 m track never
        has fewer than 162 (the default 160 gives 196).
    degree : int
        Collocation points per interval (1-9).
    scheme : {"radau", "legendre"}
        Collocation points: Radau IIA (stiffly accurate, includes the interval end) or
        Gauss-Legendre.
    time_intervals : int
        Intervals of a time-domain phase that does not state its own
        (:attr:`pacing.optimal.ocp.Phase.intervals`): enough for a pursuit's start of a few seconds;
        a long time-domain phase states its count, graded by its ``grading``.
    first_lap_refinement : float
        How much finer the mesh is over the first lap than later.
    smoothing : float
        Weight ``eps`` of the penalty ``eps * integral (dF/ds)^2 ds`` on the pedal force that
        a statement gives its phases (:func:`pacing.optimal.rider.pursuit`: the race phase)
        [s m/N^2], from differences between successive collocation points so that it does not
        depend on the mesh. It removes the chattering a singular arc invites
        and makes IPOPT converge in a few dozen iterations; the default costs about 1 ms of
        finish time (measured: 250.6832 s against 250.6821 s at a tenth of it). The
        statements of :mod:`pacing.optimal.events` scale it for a race longer than 4 km
        (:func:`pacing.optimal.events.smoothing_for`).
    coarse : bool
        Lay a distance phase's knots on the half-lap marks only between its first and last
        lap (one interval per half lap, the track's pieces inside it): a mesh for a quick
        solve whose optimum starts a long race's solve on the full mesh
        (:mod:`pacing.optimal.warm`), not for an answer.
    block_laps : int
        In a race over more than 10 km and a time-limited event, the middle laps are stated
        in blocks of at most this many, each by its middle lap
        (:func:`pacing.optimal.envelope.enveloped`): the NLP's size then follows what
        happens in the race, not its length. 0 puts every lap on the mesh. Measured
        (benchmarks/README.md), blocks of 12 put the 20-100 km finishes within 0.25 ms of
        the full mesh's and the hour's distance within 4 mm.
    """

    intervals: int = 160
    degree: int = 3
    scheme: Literal["radau", "legendre"] = "radau"
    time_intervals: int = 12
    first_lap_refinement: float = 2.0
    smoothing: float = SMOOTHING
    coarse: bool = False
    block_laps: int = BLOCK_LAPS

    def __post_init__(self):
        check_integer("collocation.intervals", self.intervals, 16, 20000)
        check_integer("collocation.degree", self.degree, 1, 9)
        if self.scheme not in ("radau", "legendre"):
            raise ValueError(
                f"collocation.scheme must be 'radau' or 'legendre', got {self.scheme!r}"
            )
        check_integer("collocation.time_intervals", self.time_intervals, 2, 20000)
        check_number("collocation.smoothing", self.smoothing, 0.0, 1.0)
        check_number("collocation.first_lap_refinement", self.first_lap_refinement, 1.0, 20.0)
        check_integer("collocation.block_laps", self.block_laps, 0, 10000)
        if not isinstance(self.coarse, bool):
            raise ArgumentTypeError(
                f"collocation.coarse must be True or False, got {shown(self.coarse)}"
            )


def check_number(name: str, value: object, low: float, high: float) -> None:
    """ValueError unless ``value`` is a real number in ``[low, high]``.

    A value that is not a number (a bool neither) is an :class:`ArgumentTypeError`, a
    TypeError and a ValueError.
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ArgumentTypeError(
            f"{name} must be in [{low:g}, {high:g}] (a number), got {shown(value)}"
        )
    if not math.isfinite(value) or not low <= value <= high:
        raise ValueError(f"{name} must be in [{low:g}, {high:g}], got {value!r}")


def check_integer(name: str, value: object, low: int, high: int) -> None:
    """ValueError unless ``value`` is an integer (not a bool) in ``[low, high]``.

    A value of another type is an :class:`ArgumentTypeError`, a TypeError and a ValueError.
    """
    if isinstance(value, bool) or not isinstance(value, int):
        raise ArgumentTypeError(
            f"{name} must be in [{low}, {high}] (a whole number), got {shown(value)}"
        )
    if not low <= value <= high:
        raise ValueError(f"{name} must be in [{low}, {high}], got {value!r}")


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
