"""The RK4 step: one classic fourth-order Runge-Kutta step, of the model and of any system.

- :func:`rk4_step`: the step of ``x' = f(x)`` from a right-hand side, written in plain
  arithmetic so that it builds CasADi expressions (one rider's step, :func:`step_function`)
  and steps numpy arrays alike (the squad's, :mod:`pacing.team.simulation`);
- :func:`step_function`: one step of ``pacing.model.dynamics.build_model().dynamics`` on the
  state (wheel distance ``s``, centre-of-mass speed ``v``), the commanded power sampled at
  ``t``, ``t + dt/2`` and ``t + dt`` and clipped to the pedalling limit inside each stage
  (``pedal_force``), with the quantities :data:`RECORD_NAMES` at its start;
- :func:`record_function`: those quantities at one state;
- :func:`check_dt` and :func:`time_limit_s`: the allowed steps and the longest ride.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np

from pacing.model.dynamics import AUX_NAMES, PARAMETER_NAMES, build_model

__all__ = [
    "DT_RANGE_S",
    "REC",
    "RECORD_NAMES",
    "check_dt",
    "record_at",
    "record_function",
    "rk4_step",
    "step_function",
    "time_limit_s",
]

DT_RANGE_S: tuple[float, float] = (0.001, 1.0)
"""Allowed RK4 and paper steps [s]. The floor: the default 4 km time has converged to a
tenth of a microsecond at 0.00125 s (benchmarks/README.md), so finer steps buy nothing;
they cost time and memory in proportion (``dt = 1e-5`` took 139 s, 13 GB and a 176 MB
compiled roll-out), while 0.001 s rides 4 km in about 0.3 s."""

RECORD_NAMES: tuple[str, ...] = ("v_wheel_mps", "accel_mps2", *AUX_NAMES)
"""Quantities recorded at the start of each step: wheel speed, acceleration and the model's
``aux`` output (:data:`pacing.model.dynamics.AUX_NAMES`)."""

REC: dict[str, int] = {name: i for i, name in enumerate(RECORD_NAMES)}
"""Row of each of :data:`RECORD_NAMES` in a record."""

_W_PRIME = PARAMETER_NAMES.index("w_prime_j")


def check_dt(dt: float) -> float:
    """``dt`` as a float in :data:`DT_RANGE_S`; TypeError or ValueError naming it."""
    if isinstance(dt, bool) or not isinstance(dt, int | float | np.integer | np.floating):
        raise TypeError(f"dt must be a number of seconds, got {type(dt).__name__} {dt!r}")
    value = float(dt)
    low, high = DT_RANGE_S
    if not (math.isfinite(value) and low <= value <= high):
        raise ValueError(f"dt must be in [{low:g}, {high:g}] s, got {dt!r}")
    return value


def time_limit_s(distance: float) -> float:
    """Longest simulated time [s]: slower than 1 m/s on average is not a race."""
    return 60.0 + distance / 1.0


def rk4_step(
    f: Callable[[Any, int], tuple[Any, Any]],
    x: Any,
    dt: float,
    first: tuple[Any, Any] | None = None,
) -> tuple[Any, Any]:
    """One classic fourth-order Runge-Kutta step of ``x' = f(x)`` from ``x``.

    Plain arithmetic, so that it builds CasADi expressions or steps numpy arrays alike.

    Parameters
    ----------
    f : callable
        ``f(x, sample) -> (xdot, extra)``: the right-hand side at a stage's state, and
        anything else the caller wants of the step's first stage. ``sample`` is which of
        the step's times the stage is at: 0 at ``t``, 1 at ``t + dt/2`` (the second and
        third stages), 2 at ``t + dt`` (for inputs sampled in time, such as power).
    x : numpy.ndarray or casadi.SX
        The state at ``t``.
    dt : float
        Step [unit of ``t``].
    first : (xdot, extra), optional
        ``f(x, 0)``, when the caller has it already.

    Returns
    -------
    x_next, extra
        The state at ``t + dt`` and the first stage's ``extra``.
    """
    k1, extra = f(x, 0) if first is None else first
    k2, _ = f(x + dt / 2 * k1, 1)
    k3, _ = f(x + dt / 2 * k2, 1)
    k4, _ = f(x + dt * k3, 2)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), extra


def _stage(model, track: ca.Function, s, v, power, p):
    """Wheel speed, acceleration and aux of the model at one state and commanded power."""
    kb = track(s, p)
    force = model.pedal_force(power, v, kb[0], p)
    xdot, v_wheel, aux = model.dynamics(ca.vertcat(v, p[_W_PRIME]), force, kb, p)
    return v_wheel, xdot[0], aux


def _symbols():
    x = ca.SX.sym("x", 2)
    power = ca.SX.sym("power", 3)
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    return x, power, p


def _build_step(dt: float, track: ca.Function | None, lean_iterations: int | None) -> ca.Function:
    model = build_model(lean_iterations)
    track = model.track if track is None else track
    x, power, p = _symbols()

    def rhs(state, sample):
        v_wheel, accel, aux = _stage(model, track, state[0], state[1], power[sample], p)
        return ca.vertcat(v_wheel, accel), ca.vertcat(v_wheel, accel, aux)

    stepped, record = rk4_step(rhs, x, dt)
    # At rest with too little power the model's acceleration is negative (rolling resistance
    # acts whatever the speed); a bicycle at rest stays at rest instead of rolling backwards.
    x_next = ca.vertcat(ca.fmax(stepped[0], x[0]), ca.fmax(stepped[1], 0))
    return ca.Function(
        "rk4_step",
        [x, power, p],
        [x_next, record],
        ["x", "power", "p"],
        ["x_next", "record"],
        {"cse": True},
    )


_STEPS: dict[tuple[float, int | None], ca.Function] = {}
_RECORD: dict[int | None, ca.Function] = {}


def step_function(
    dt: float, track: ca.Function | None = None, lean_iterations: int | None = None
) -> ca.Function:
    """One classic RK4 step of the model as a CasADi function.

    ``(x=[s, v], power=[P(t), P(t + dt/2), P(t + dt)], p) -> (x_next, record)``: wheel
    distance ``s`` [m] and centre-of-mass speed ``v`` [m/s] after ``dt``, and the quantities
    :data:`RECORD_NAMES` at the start of the step. Power is the commanded crank power [W],
    clipped to the pedalling limit inside each stage; ``p`` is
    :func:`pacing.model.dynamics.parameter_vector`. Speed and distance may not decrease: a rider at
    rest with too little power stays at rest.

    Parameters
    ----------
    dt : float
        Step [s], in :data:`DT_RANGE_S`.
    track : casadi.Function, optional
        ``(s, p) -> [kappa, beta]``; the velodrome of the parameters by default
        (:attr:`pacing.model.dynamics.Model.track`). Tests pass a straight or a constant bend.
    lean_iterations : int, optional
        Newton steps on the lean (:func:`pacing.model.dynamics.build_model`); None takes the
        optimiser's, :data:`pacing.model.physics.LEAN_NEWTON_ITERATIONS`.
    """
    dt = check_dt(dt)
    if track is not None:
        return _build_step(dt, track, lean_iterations)
    key = (dt, lean_iterations)
    if key not in _STEPS:
        _STEPS[key] = _build_step(dt, None, lean_iterations)
    return _STEPS[key]


def record_function(lean_iterations: int | None = None) -> ca.Function:
    """``(x=[s, v], power, p) -> record``: :data:`RECORD_NAMES` at one state (CasADi VM).

    ``lean_iterations`` as for :func:`step_function`: a roll-out's records and this one's
    agree when both take the same.
    """
    if lean_iterations not in _RECORD:
        model = build_model(lean_iterations)
        x, power, p = _symbols()
        v_wheel, accel, aux = _stage(model, model.track, x[0], x[1], power[0], p)
        _RECORD[lean_iterations] = ca.Function(
            "record",
            [x, power[0], p],
            [ca.vertcat(v_wheel, accel, aux)],
            ["x", "power", "p"],
            ["record"],
        )
    return _RECORD[lean_iterations]


def record_at(
    x: np.ndarray, power: float, pv: np.ndarray, lean_iterations: int | None = None
) -> np.ndarray:
    """:func:`record_function` at the state ``x = [s, v]`` and the commanded power [W].

    Evaluated on numpy buffers (no ``casadi.DM`` on the way, the same numbers); ``pv`` is
    the parameter vector, float64 and contiguous. Returns :data:`RECORD_NAMES` in their units.
    """
    buffer, evaluate = record_function(lean_iterations).buffer()
    state = np.ascontiguousarray(x[:2], dtype=float)
    command = np.array([float(power)])
    parameters = np.ascontiguousarray(pv, dtype=float)
    record = np.empty(len(RECORD_NAMES))
    for i, array in enumerate((state, command, parameters)):
        buffer.set_arg(i, array.data)
    buffer.set_res(0, record.data)
    evaluate()
    return record
