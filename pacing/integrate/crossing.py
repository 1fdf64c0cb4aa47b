"""Crossings: where a roll-out's distance reaches given values, and how they move.

- :func:`hermite`: the cubic Hermite interpolant over a step, through both ends with the
  slopes there (fourth order, like the RK4 step);
- :func:`hermite_crossing` and :func:`crossings`: the fraction of a step at which distance
  reaches each target, on that interpolant of distance against time with the wheel speeds
  as slopes (linearly within a step on a grid of the paper's procedure);
- :func:`crossing_function`: the interpolant and its derivatives as a CasADi function, for
  the derivative of a crossing time by the implicit function theorem.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from pacing._backend import Numeric
from pacing.integrate.rollout import Grid
from pacing.integrate.step import REC, check_dt, record_function
from pacing.model.dynamics import PARAMETER_NAMES

__all__ = ["crossing_function", "crossings", "hermite", "hermite_crossing"]


def hermite(
    tau: Numeric, h: Numeric, y0: Numeric, y1: Numeric, m0: Numeric, m1: Numeric
) -> tuple[Numeric, Numeric]:
    """Cubic Hermite interpolant over a step of length ``h`` at fraction ``tau``.

    Values ``y0``, ``y1`` and slopes ``m0``, ``m1`` (per unit of the step's variable) at its
    ends; returns the value and its derivative in ``tau``. Plain arithmetic, so it also
    builds CasADi expressions.

    Parameters
    ----------
    tau : float, array or casadi.MX
        Fraction of the step [-], 0 at its start and 1 at its end.
    h : float, array or casadi.MX
        Length of the step, in the step's variable (a time step [s]).
    y0, y1 : float, array or casadi.MX
        Values at the step's ends (distances [m]).
    m0, m1 : float, array or casadi.MX
        Slopes there, per unit of the step's variable (wheel speeds [m/s]).

    Returns
    -------
    value, slope
        The interpolant at ``tau`` [unit of y] and its derivative in ``tau`` [unit of y].
    """
    return _value(tau, h, y0, y1, m0, m1), _slope(tau, h, y0, y1, m0, m1)


def _value(tau, h, y0, y1, m0, m1):
    """:func:`hermite`'s value."""
    t2, t3 = tau * tau, tau * tau * tau
    return (
        (2 * t3 - 3 * t2 + 1) * y0
        + (t3 - 2 * t2 + tau) * h * m0
        + (-2 * t3 + 3 * t2) * y1
        + (t3 - t2) * h * m1
    )


def _slope(tau, h, y0, y1, m0, m1):
    """:func:`hermite`'s derivative in ``tau``."""
    t2 = tau * tau
    return (
        (6 * t2 - 6 * tau) * y0
        + (3 * t2 - 4 * tau + 1) * h * m0
        + (-6 * t2 + 6 * tau) * y1
        + (3 * t2 - 2 * tau) * h * m1
    )


CROSSING_ITERATIONS = 60
"""Most iterations :func:`hermite_crossing` takes (Newton's converges in three or four)."""


def hermite_crossing(
    targets: ArrayLike,
    h: ArrayLike,
    s0: ArrayLike,
    s1: ArrayLike,
    m0: ArrayLike,
    m1: ArrayLike,
) -> np.ndarray:
    """Fraction ``tau`` in [0, 1] of a step at which :func:`hermite` reaches each target.

    Newton's method kept inside a shrinking bracket (bisection when it leaves it), to
    ``1e-13`` of the target. Arguments broadcast; targets must lie in ``(s0, s1]``: the
    distances [m] to reach, the step [s], the distances [m] and wheel speeds [m/s] at its
    ends. Every target takes the iterations the slowest needs (all stop together). One
    target is solved in Python floats, the same operations on the same doubles (so the same
    bits) without numpy's cost per call.
    """
    targets = np.asarray(targets, dtype=float)
    s0, s1 = np.asarray(s0, dtype=float), np.asarray(s1, dtype=float)
    shape = np.broadcast_shapes(targets.shape, s0.shape, s1.shape)
    if math.prod(shape) == 1 and shape == np.broadcast_shapes(shape, *map(np.shape, (h, m0, m1))):
        scalars = (float(np.ravel(a)[0]) for a in (targets, h, s0, s1, m0, m1))
        return np.full(shape, _scalar_crossing(*scalars))
    lo, hi = np.zeros_like(targets), np.ones_like(targets)
    tau = (targets - s0) / (s1 - s0)
    scale = np.maximum(np.abs(targets), 1.0)
    tolerance = 1e-13 * scale
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(CROSSING_ITERATIONS):
            f = _value(tau, h, s0, s1, m0, m1) - targets
            if np.all(np.abs(f) <= tolerance):
                break
            lo = np.where(f < 0, tau, lo)
            hi = np.where(f > 0, tau, hi)
            newton = tau - f / _slope(tau, h, s0, s1, m0, m1)
            # NaN and infinities fail one of the two comparisons: no isfinite needed.
            tau = np.where((newton > lo) & (newton < hi), newton, 0.5 * (lo + hi))
    return tau


def _scalar_crossing(target: float, h: float, s0: float, s1: float, m0: float, m1: float):
    """:func:`hermite_crossing` of one target, in Python floats (the same bits)."""
    lo, hi = 0.0, 1.0
    tau = _divided(target - s0, s1 - s0)
    tolerance = 1e-13 * max(abs(target), 1.0)
    for _ in range(CROSSING_ITERATIONS):
        f = _value(tau, h, s0, s1, m0, m1) - target
        if abs(f) <= tolerance:
            break
        lo = tau if f < 0 else lo
        hi = tau if f > 0 else hi
        newton = tau - _divided(f, _slope(tau, h, s0, s1, m0, m1))
        tau = newton if lo < newton < hi else 0.5 * (lo + hi)
    return tau


def _divided(a: float, b: float) -> float:
    """``a / b`` as numpy divides doubles: infinite or NaN where ``b`` is zero."""
    if b != 0 or b != b:
        return a / b
    if a == 0 or a != a:
        return math.nan
    return math.copysign(math.inf, a) * math.copysign(1.0, b)


def crossings(grid: Grid, targets: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Step index k and fraction tau in (0, 1] at which distance reaches each target.

    On the Hermite interpolant for an RK4 grid, linearly within the step otherwise. Targets
    are race distances [m] in ``(s[0], s[-1]]``.
    """
    targets = np.asarray(targets, dtype=float)
    k = np.searchsorted(grid.s, targets, side="left") - 1
    s0, s1 = grid.s[k], grid.s[k + 1]
    if not grid.hermite:
        return k, (targets - s0) / (s1 - s0)
    vw = grid.rec[REC["v_wheel_mps"]]
    return k, hermite_crossing(targets, grid.t[1] - grid.t[0], s0, s1, vw[k], vw[k + 1])


# --------------------------------------------------------------------------------------------
# Crossings and their derivatives


_CROSSING: dict[tuple[float, int | None], ca.Function] = {}


def crossing_function(dt: float, lean_iterations: int | None = None) -> ca.Function:
    """``(tau, x_k, x_k1, P_k, P_k1, p) -> (H, dH/dtau, dH/dx_k, dH/dx_k1, dH/dp)``.

    ``H`` is the Hermite interpolant of distance over the step ``[t_k, t_k + dt]`` through
    ``s_k`` and ``s_k1`` with the wheel speeds there as slopes, as :func:`crossings` places
    a crossing. By the implicit function theorem a crossing time ``T = (k + tau) dt`` of a
    distance ``D = H(tau, z)`` moves with ``dT/dz = -dt (dH/dz) / (dH/dtau)``. The wheel
    speeds come from the model with ``lean_iterations`` Newton steps on the lean
    (:func:`pacing.integrate.step.record_function`), as the roll-out's grid had them.
    """
    dt = check_dt(dt)
    key = (dt, lean_iterations)
    if key not in _CROSSING:
        record = record_function(lean_iterations)
        wheel = REC["v_wheel_mps"]
        tau = ca.SX.sym("tau")
        xk, xk1 = ca.SX.sym("x_k", 2), ca.SX.sym("x_k1", 2)
        pk, pk1 = ca.SX.sym("P_k"), ca.SX.sym("P_k1")
        p = ca.SX.sym("p", len(PARAMETER_NAMES))
        h, _ = hermite(tau, dt, xk[0], xk1[0], record(xk, pk, p)[wheel], record(xk1, pk1, p)[wheel])
        _CROSSING[key] = ca.Function(
            "crossing",
            [tau, xk, xk1, pk, pk1, p],
            [h, ca.gradient(h, tau), ca.gradient(h, xk), ca.gradient(h, xk1), ca.gradient(h, p)],
        )
    return _CROSSING[key]
