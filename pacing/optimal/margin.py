"""The W' margin and the power floor as parts of an optimal-control statement.

A target plan (:mod:`pacing.optimal.targets`) is the plan that keeps the largest W' margin
all the way: of the plans that reach the target, the one whose *lowest* W' balance along the
ride is as high as it can be, a max-min. :func:`with_margin` states it in the vocabulary of
:mod:`pacing.optimal.ocp`, with no new transcription: the margin ``m`` is one more entry of
the statement's parameter vector (:attr:`OptimalControlProblem.parameter_names` goes on
after the model's, as a team pursuit's does), a free parameter (a decision variable), and
every phase gains the path rows

- ``m - w_bal <= 0`` (the W' balance never below the margin), and
- ``min(floor, F_max v) - F v <= 0`` (the power, pedal force times speed as in the model's
  :attr:`pacing.model.dynamics.Model.dynamics`, never below the floor, or below what the
  legs can give at the cadence where that is less: at a low speed after a slow start the
  pedalling limit ``F_max v``, the first path row of a rider's phase,
  :func:`pacing.optimal.rider.rider_rates`, may lie below the floor) in every phase but
  the first of a standing start, which begins at rest (0 W): a pursuit's first 10 m or so
  (:func:`pacing.optimal.rider.pursuit`); a statement of one phase from rest has no floor.

Path rows hold at the collocation points; on Radau points (the default scheme) every
interval's end is one, so they hold at every knot but the ride's first (full W'). The floor
is a fixed entry of the same vector, so one NLP serves every floor.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import cache

import casadi as ca

from pacing.optimal.ocp import W_SCALE, OptimalControlProblem, Phase

__all__ = ["FLOOR", "MARGIN", "with_margin"]

MARGIN = "w_prime_margin_kj"
"""Name of the margin's entry of the parameter vector: the lowest W' balance [kJ] (the
state's unit, :data:`pacing.optimal.ocp.W_SCALE`)."""
FLOOR = "power_floor_w"
"""Name of the power floor's entry of the parameter vector [W]."""


def with_margin(statement: OptimalControlProblem, floor_w: float) -> OptimalControlProblem:
    """``statement`` with the W' margin free and held below every W' balance, and a floor.

    Parameters
    ----------
    statement : OptimalControlProblem
        A single rider's statement (states with a speed and a W' balance).
    floor_w : float
        The lowest power the rider may ride after a standing start's first phase [W].

    Returns
    -------
    OptimalControlProblem
        The same phases with the two path rows, the parameter vector extended by
        :data:`MARGIN` (free in ``[0, W']``, from 0) and :data:`FLOOR`; the objective is
        left to the caller (the margin is ``q[MARGIN]`` in kJ).
    """
    names = statement.parameter_names
    size = len(names) + 2
    margin, floor = len(names), len(names) + 1
    standing = statement.problem.event.standing_start
    start = statement.phases[0] if standing else None  # it begins at rest: 0 W
    phases = tuple(
        _held_phase(ph, size, margin, None if ph is start else floor) for ph in statement.phases
    )
    top = statement.problem.rider.w_prime_j / W_SCALE
    return replace(
        statement,
        phases=phases,
        track=_wider(statement.track, size),
        parameter_names=(*names, MARGIN, FLOOR),
        parameter_values=(*(float(v) for v in statement.parameters), 0.0, float(floor_w)),
        free_parameters={**statement.free_parameters, MARGIN: (0.0, top, 0.0)},
    )


def _wider(track: ca.Function, size: int) -> ca.Function:
    """``track`` taking a parameter vector of ``size`` entries (its own lead)."""
    s, p = ca.SX.sym("s", track.size1_in(0)), ca.SX.sym("p", size)
    return ca.Function("track", [s, p], [track(s, p[: track.size1_in(1)])], ["s", "p"], ["track"])


def _held_phase(phase: Phase, size: int, margin: int, floor: int | None) -> Phase:
    """``phase`` with the margin's path row, and the floor's unless ``floor`` is None."""
    rows = 2 if floor is None else 3
    return replace(
        phase,
        rate=_held_rate(phase.rate, size, margin, floor, phase.w_prime_state, phase.speed_state),
        path_lower=(*phase.path_lower, *(-math.inf,) * (rows - 1)),
        path_upper=(*phase.path_upper, *(0.0,) * (rows - 1)),
    )


@cache
def _held_rate(
    rate: ca.Function, size: int, margin: int, floor: int | None, w_prime: int, speed: int
) -> ca.Function:
    """``rate`` with the margin's path row, and the floor's unless ``floor`` is None.

    One function for phases of one rate (a long race's parts and blocks of laps), so the
    NLP's code holds it once.
    """
    x = ca.SX.sym("x", rate.size1_in(0))
    u, k = ca.SX.sym("u", rate.size1_in(1)), ca.SX.sym("track", rate.size1_in(2))
    p = ca.SX.sym("p", size)
    xdot, path = rate(x, u, k, p[: rate.size1_in(3)])
    rows = [path, p[margin] - x[w_prime]]
    if floor is not None:  # the floor, or what the legs can give at this cadence if less
        v = x[speed]
        legs = (u - path[0]) * v  # the first row is u - F_max (pacing.optimal.rider)
        rows.append(ca.fmin(p[floor], legs) - u * v)
    return ca.Function(f"{rate.name()}_held", [x, u, k, p], [xdot, ca.vertcat(*rows)])
