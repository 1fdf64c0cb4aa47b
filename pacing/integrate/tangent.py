"""Tangents: the roll-out with the state's sensitivities carried forward with it.

- :func:`tangent_rollout_function`: the RK4 step (:func:`pacing.integrate.step.step_function`)
  with its forward sensitivity to chosen model parameters, the start speed and a shift of the
  power profile in time, rolled out like :func:`pacing.integrate.rollout.rollout_function`;
- :func:`roll_out_tangent`: that roll-out to a distance, with the sensitivities at every
  step time;
- :func:`crossing_derivatives`: the crossing times of given distances and their derivatives,
  by the implicit function theorem on the crossing's interpolant
  (:func:`pacing.integrate.crossing.crossing_function`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import lru_cache

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from pacing.integrate.crossing import crossing_function, crossings
from pacing.integrate.rollout import CHUNK_S, Grid, _accumulated, _chunks, _grid, function_tag
from pacing.integrate.step import check_dt, step_function
from pacing.model.dynamics import PARAMETER_NAMES

__all__ = [
    "TANGENT_EXTRA",
    "crossing_derivatives",
    "roll_out_tangent",
    "tangent_rollout_function",
]

TANGENT_EXTRA: tuple[str, ...] = ("start_speed_mps", "time_shift_s")
"""Directions every tangent roll-out carries after its parameters: the start speed (the
initial centre-of-mass speed) and a shift of the power profile in time (power ridden at
``t`` is the profile's at ``t + shift``)."""

_TANGENT_ROLLOUTS: dict[
    tuple[float, int, tuple[str, ...], bool, int | None], tuple[ca.Function, str]
] = {}


def _build_tangent_step(
    dt: float, parameters: tuple[str, ...], lean_iterations: int | None
) -> ca.Function:
    """The RK4 step with its forward sensitivity ``S' = (dF/dx) S + (dF/dp) E + (dF/dP) Q``.

    The step's Jacobian by the state, the parameters named and the three power samples comes
    from two reverse sweeps (one per state), and is then multiplied into the directions:
    about 1,850 instructions a step against 2,900 for one forward sweep per direction (the
    same derivatives to round-off).
    """
    n, m = len(PARAMETER_NAMES), len(parameters) + len(TANGENT_EXTRA)
    x, power, p = ca.SX.sym("x", 2 + 2 * m), ca.SX.sym("power", 6), ca.SX.sym("p", n)
    state, tangent = x[:2], ca.reshape(x[2:], 2, m)
    x_next, record = step_function(dt, lean_iterations=lean_iterations)(state, power[:3], p)
    named = [p[PARAMETER_NAMES.index(name)] for name in parameters]
    inputs = ca.vertcat(state, *named, power[:3])
    jacobian = ca.jtimes(x_next, inputs, ca.DM.eye(2), True).T
    seeds = np.eye(len(parameters), m)
    shift = np.zeros((1, m))
    shift[0, m - 1] = 1.0
    moved = jacobian @ ca.vertcat(tangent, ca.DM(seeds), power[3:] @ ca.DM(shift))
    return ca.Function(
        "rk4_tangent_step",
        [x, power, p],
        [ca.vertcat(x_next, ca.reshape(moved, 2 * m, 1)), record],
        ["x", "power", "p"],
        ["x_next", "record"],
        {"cse": True},
    )


def tangent_rollout_function(
    dt: float,
    steps: int,
    parameters: tuple[str, ...],
    jit: bool = True,
    lean_iterations: int | None = None,
) -> tuple[ca.Function, str]:
    """``steps`` RK4 steps carrying the state's derivatives along (forward-mode AD).

    ``(x0 = [s, v, vec(S)], power (6 x steps), p) -> (x (2 + 2m x steps), record)``, like
    :func:`rollout_function` with the sensitivity ``S = d[s, v]/d(theta)`` (2 x m, column-
    major) of the state to ``m = len(parameters) + 2`` directions: the model parameters
    named, then :data:`TANGENT_EXTRA`. Rows 3-5 of ``power`` are the power profile's time
    derivative [W/s] at the three sample times of a step (the direction of a time shift).
    With a few directions this costs a few simulations and gives every crossing's
    derivative at once, where reverse mode needs one backward sweep per crossing.

    Parameters
    ----------
    dt : float
        Step [s].
    steps : int
        Steps per call.
    parameters : tuple of str
        Names of :data:`pacing.model.dynamics.PARAMETER_NAMES` to differentiate by.
    jit : bool
        Compile with gcc (:func:`compiled_or_vm`).
    lean_iterations : int, optional
        Newton steps on the lean (:func:`pacing.integrate.step.step_function`); None takes
        the optimiser's.
    """
    dt = check_dt(dt)
    unknown = [name for name in parameters if name not in PARAMETER_NAMES]
    if unknown:
        raise ValueError(f"tangent_rollout_function: unknown parameters {unknown}")
    repeated = sorted({name for name in parameters if parameters.count(name) > 1})
    if repeated:  # one symbol twice among the step's inputs: no Jacobian to take
        raise ValueError(f"tangent_rollout_function: parameters named twice {repeated}")
    key = (dt, int(steps), tuple(parameters), bool(jit), lean_iterations)
    if key not in _TANGENT_ROLLOUTS:
        step = _build_tangent_step(dt, tuple(parameters), lean_iterations)
        lean = "" if lean_iterations is None else f"_lean{int(lean_iterations)}"
        name = f"rk4_tangent_rollout_{function_tag(dt, steps)}_{len(parameters)}{lean}"
        _TANGENT_ROLLOUTS[key] = _accumulated(step, name, 6, int(steps), jit)
    return _TANGENT_ROLLOUTS[key]


def roll_out_tangent(
    x0: Sequence[float],
    power_at: Callable[[np.ndarray], np.ndarray],
    slope_at: Callable[[np.ndarray], np.ndarray],
    pv: np.ndarray,
    dt: float,
    parameters: tuple[str, ...],
    *,
    distance_m: float,
    stop_s: float,
    jit: bool = True,
    lean_iterations: int | None = None,
) -> tuple[Grid, np.ndarray]:
    """:func:`roll_out` with the state's sensitivities (:func:`tangent_rollout_function`).

    Starts with ``dv/d(start speed) = 1`` and every other sensitivity 0; ``slope_at`` is the
    power profile's time derivative [W/s] at an array of times [s]. Returns the grid and
    the sensitivities ``(2, m, K+1)`` of ``[s, v]`` at every step time. ``lean_iterations``
    as for :func:`tangent_rollout_function` (the grid records it, and
    :func:`crossing_derivatives` takes the same).
    """
    steps = max(1, round(CHUNK_S / dt))
    rollout, _ = tangent_rollout_function(dt, steps, parameters, jit, lean_iterations)
    m = len(parameters) + len(TANGENT_EXTRA)
    pv = np.ascontiguousarray(pv, dtype=float)
    tangent = np.zeros((2, m))
    tangent[1, m - 2] = 1.0
    x = np.concatenate([np.asarray(x0, dtype=float), tangent.ravel(order="F")])
    xs, records = _chunks(
        rollout, x, power_at, pv, dt, steps,
        lambda x, t: x[0] >= distance_m or t >= stop_s, slope_at, horizon_s=stop_s,
    )  # fmt: skip
    grid = _grid(xs, records, power_at, pv, dt, lean_iterations)
    return grid, xs[:, 2:].T.reshape(2, m, -1, order="F")


def crossing_derivatives(
    grid: Grid, tangent: np.ndarray, targets: ArrayLike, pv: np.ndarray, seeds: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Times at which distance reaches each target, and their derivatives.

    Parameters
    ----------
    grid : Grid
        An RK4 grid (:func:`roll_out_tangent`) whose distance passes every target.
    tangent : numpy.ndarray
        ``(2, m, K+1)`` sensitivities of ``[s, v]`` at the step times.
    targets : array_like
        Distances [m], in ``(s[0], s[-1]]``.
    pv : numpy.ndarray
        The parameter vector.
    seeds : numpy.ndarray
        ``(len(PARAMETER_NAMES), m)``: which parameter each direction moves (zero columns
        for the start speed and the time shift).

    Returns
    -------
    times, jacobian : numpy.ndarray
        Crossing times [s] ``(M,)`` and ``dT/d(theta)`` ``(M, m)``.
    """
    targets = np.asarray(targets, dtype=float)
    k, tau = crossings(grid, targets)
    dt = float(grid.t[1] - grid.t[0])
    xk, xk1 = np.vstack([grid.s[k], grid.v[k]]), np.vstack([grid.s[k + 1], grid.v[k + 1]])
    power = grid.requested
    mapped = _mapped_crossing(dt, grid.lean_iterations, targets.size)
    _, slope, dh_xk, dh_xk1, dh_p = (
        np.asarray(out) for out in mapped(tau, xk, xk1, power[k], power[k + 1], pv)
    )
    moved = (
        np.einsum("im,ijm->mj", dh_xk, tangent[:, :, k])
        + np.einsum("im,ijm->mj", dh_xk1, tangent[:, :, k + 1])
        + dh_p.T @ seeds
    )
    return (k + tau) * dt, -dt * moved / slope.reshape(-1, 1)


@lru_cache(maxsize=8)
def _mapped_crossing(dt: float, lean_iterations: int | None, size: int) -> ca.Function:
    """:func:`crossing_function` mapped over ``size`` crossings, built once for a fit's calls."""
    return crossing_function(dt, lean_iterations).map(size)
