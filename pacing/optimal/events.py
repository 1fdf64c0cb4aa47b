"""Statements of every timed track event, and the rolled-out initial guess they share.

:func:`pacing.optimal.rider.pursuit` states a race over a distance from a standing start or at
a given entry speed. This module adds the other events, from the same public pieces of
:mod:`pacing.optimal.ocp`, and :func:`statement_for`, which picks the statement an event needs:

- :func:`race`: :func:`pacing.optimal.rider.pursuit` with a smoothing weight for the race's length
  and, for a long race, the rolled-out guess (both measured in benchmarks/README.md).
- :func:`flying_start`: a flying start after a run-up the rider builds from rest
  (``Event.run_up_m``: the flying 200 m, the flying lap). Phases: the standing start in time
  and a wind-up in distance, both at most at CP, the jump at least at CP over the last
  :data:`JUMP_M` before the line, the timed race in distance over ``distance_m``; the
  objective is the time from the line at ``run_up_m`` to the finish.
- :func:`time_limited`: the longest distance in ``Event.duration_s`` from a standing start
  (the hour record). A distance-domain phase needs a fixed end (its mesh follows the track,
  whose curvature is not smooth in the distance: read from a state, it stalls the solver,
  measured in benchmarks/README.md), so the ride is the standing start in time, the race in
  distance to a half-lap mark ``D0`` a little short of the distance a steady ride reaches,
  and a short ``"tail"`` in time, of free duration, that ends at the gun; the objective is
  the distance at the gun.

The initial guess of a flying start, a time-limited event and a race beyond
:data:`ROLLED_GUESS_FROM_M` is the ride the simulator's roll-out
(:func:`pacing.integrate.roll_out`) gives at a steady power that spends W' over the event
(:func:`steady_guess`): a ride that obeys the dynamics and the pedalling limit everywhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cache
from itertools import pairwise

import casadi as ca
import numpy as np

from pacing.integrate import REC, roll_out
from pacing.model.dynamics import PARAMETER_NAMES, parameter_vector
from pacing.model.energy import w_prime_balance_differential
from pacing.optimal.collocation import SMOOTHING, Collocation
from pacing.optimal.envelope import enveloped
from pacing.optimal.ocp import W_SCALE, Constraint, OptimalControlProblem, Phase, StatementBuilder
from pacing.optimal.rider import (
    MAX_SPEED_MPS,
    MIN_RACE_SPEED_MPS,
    pursuit,
    rider_phase,
    rider_rates,
)
from pacing.problem import Problem, check_problem

__all__ = [
    "GUESS_DT_S",
    "GUESS_W_PRIME_SHARE",
    "JUMP_M",
    "ROLLED_GUESS_FROM_M",
    "SMOOTHING_LENGTH_M",
    "TAIL_DURATION_S",
    "TAIL_INTERVALS",
    "TAIL_MARGIN_M",
    "WIND_UP_TIME_WEIGHT",
    "SteadyRide",
    "flying_start",
    "guessed",
    "race",
    "race_end_m",
    "smoothing_for",
    "statement_for",
    "steady_guess",
    "time_limited",
]

GUESS_DT_S = 0.05
"""Time step of the guess's roll-out [s] (the simulator's default)."""
GUESS_W_PRIME_SHARE = 0.9
"""Share of W' the guess's steady power spends over the event (above CP by that share of W'
over the event's duration): all of it would leave the guess on the W' bound."""
SMOOTHING_LENGTH_M = 4000.0
"""Up to this race length [m] the smoothing weight is
:data:`pacing.optimal.collocation.SMOOTHING`; beyond, it grows with the square of the length
(:func:`smoothing_for`)."""
ROLLED_GUESS_FROM_M = 10000.0
"""Races longer than this [m] start from the rolled-out guess; shorter ones, decided by the
start, from :func:`pacing.optimal.rider.pursuit`'s own (fewer iterations at 4 km, measured)."""
JUMP_M = 250.0
"""Length of a flying start's jump [m]: the part of the run-up before the line ridden at or
above CP (a sprinter jumps half a lap to a lap out); before it the wind-up is at most CP.
The optimum of the built-in flying 200 m jumps about 200 m out, inside it."""
WIND_UP_TIME_WEIGHT = 1e-3
"""Weight of the wind-up's duration in a flying start's objective [-]: without it any slow
wind-up that keeps W' full is as good (its duration is not determined)."""
TAIL_MARGIN_M = 150.0
"""How far short of the steady ride's distance a time-limited race phase ends [m]."""
TAIL_DURATION_S = (0.5, 120.0)
"""Bounds on the duration of a time-limited event's tail [s]."""
TAIL_INTERVALS = 16
"""Collocation intervals of the tail (about a lap, in time)."""
STEADY_REACH_BISECTIONS = 12
"""Bisections of the steady power that covers a time-limited target's distance (to 0.03 %
of the bracket, a few metres in an hour: the guess only lays the mesh)."""


@dataclass(frozen=True)
class SteadyRide:
    """A ride at one commanded power from the start, as the simulator's roll-out rides it."""

    time_s: np.ndarray
    distance_m: np.ndarray
    speed_mps: np.ndarray
    w_prime_kj: np.ndarray
    """W' balance by the differential model, held at >= 0 [kJ]."""
    pedal_force_n: np.ndarray
    """The force the roll-out applied: power over speed, the limit's force at rest [N]."""

    def at_time(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``([distance, speed, W' kJ], force)`` at times ``t`` [s] (a time phase's guess)."""
        return self._at(self.time_s, t)

    def at_distance(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``([time, speed, W' kJ], force)`` at distances ``s`` [m] (a distance phase's)."""
        return self._at(self.distance_m, s)

    def time_at(self, s: float) -> float:
        """Time [s] at distance ``s`` [m]."""
        return float(np.interp(s, self.distance_m, self.time_s))

    def _at(self, base: np.ndarray, at: np.ndarray):
        other = self.distance_m if base is self.time_s else self.time_s
        states = [np.interp(at, base, y) for y in (other, self.speed_mps, self.w_prime_kj)]
        return np.vstack(states), np.interp(at, base, self.pedal_force_n)


def _roll(problem: Problem, power_w: float, *, distance_m: float, stop_s: float) -> SteadyRide:
    pv = parameter_vector(problem.parameters())
    x0 = [0.0, problem.event.start_speed_mps]
    grid, _ = roll_out(
        x0, lambda t: np.full(np.shape(t), power_w), pv, GUESS_DT_S,
        distance_m=distance_m, stop_s=stop_s,
    )  # fmt: skip
    power = grid.rec[REC["power_w"]]
    r = problem.rider
    w = w_prime_balance_differential(grid.t, power, r.cp_w, r.w_prime_j).balance_j
    moving = grid.v > MIN_RACE_SPEED_MPS
    force = np.where(
        moving, power / np.maximum(grid.v, MIN_RACE_SPEED_MPS), grid.rec[REC["force_limit_n"]]
    )
    return SteadyRide(grid.t, grid.s, grid.v, np.maximum(w, 0.0) / W_SCALE, force)


def steady_guess(
    problem: Problem, *, distance_m: float | None = None, duration_s: float | None = None
) -> SteadyRide:
    """The roll-out at the steady power that spends :data:`GUESS_W_PRIME_SHARE` of W'.

    Over a distance the duration is first estimated by a roll-out at CP; the power is then
    ``CP + share * W' / duration``, ridden to the distance (and a little beyond) or for the
    duration (and a little beyond).
    """
    r = problem.rider
    if duration_s is None:
        if distance_m is None:
            raise TypeError("steady_guess needs a distance_m or a duration_s")
        duration_s = _roll(problem, r.cp_w, distance_m=distance_m, stop_s=1e6).time_at(distance_m)
    power = r.cp_w + GUESS_W_PRIME_SHARE * r.w_prime_j / duration_s
    reach = math.inf if distance_m is None else distance_m + 50.0
    return _roll(problem, power, distance_m=reach, stop_s=duration_s + 30.0)


def steady_reach(problem: Problem, reach_m: float, duration_s: float) -> SteadyRide:
    """The roll-out at the steady power that covers ``reach_m`` [m] in ``duration_s`` [s].

    The power is found by bisection between a tenth of CP and the power that spends all of
    W' in the duration (the distance at the gun grows with the power); a reach beyond that
    gives the ride at that power.
    """
    r = problem.rider
    low, high = 0.1 * r.cp_w, r.cp_w + r.w_prime_j / duration_s

    def reach(power: float) -> tuple[float, SteadyRide]:
        ride = _roll(problem, power, distance_m=math.inf, stop_s=duration_s + 30.0)
        return float(np.interp(duration_s, ride.time_s, ride.distance_m)), ride

    ride = reach(high)[1]
    for _ in range(STEADY_REACH_BISECTIONS):
        middle = 0.5 * (low + high)
        covered, trial = reach(middle)
        low, high, ride = (middle, high, ride) if covered < reach_m else (low, middle, trial)
    return ride


def smoothing_for(length_m: float, method: Collocation | None = None) -> float:
    """The smoothing weight of a race phase of ``length_m`` [s m/N^2].

    The method's weight (default :data:`pacing.optimal.collocation.SMOOTHING`) up to
    :data:`SMOOTHING_LENGTH_M`, growing with the square of the length beyond: the penalty's
    curvature is what makes the nearly singular steady middle well conditioned, and the
    middle's share of the ride grows with its length (benchmarks/README.md measures it).
    """
    base = SMOOTHING if method is None else method.smoothing
    return base * max(1.0, length_m / SMOOTHING_LENGTH_M) ** 2


def guessed(statement: OptimalControlProblem, ride: SteadyRide) -> OptimalControlProblem:
    """``statement`` with every phase's initial guess from ``ride``.

    A free-ended time phase from the gun (a standing start) ends, in the guess, where the
    ride reaches the statement's ``start_phase_m``.
    """
    phases = []
    for phase in statement.phases:
        if phase.domain == "distance":
            phases.append(replace(phase, guess=ride.at_distance))
            continue
        end = phase.end_guess
        if phase.end is None and phase.start == 0 and statement.start_phase_m > 0:
            end = ride.time_at(statement.start_phase_m)
        phases.append(replace(phase, guess=ride.at_time, end_guess=end))
    return replace(statement, phases=tuple(phases))


def _smoothed(method: Collocation | None, length_m: float) -> Collocation:
    method = Collocation() if method is None else method
    return replace(method, smoothing=smoothing_for(length_m, method))


def race(problem: Problem, method: Collocation | None = None, **options) -> OptimalControlProblem:
    """:func:`pacing.optimal.rider.pursuit` with the length's smoothing and a long race's guess.

    The smoothing weight is :func:`smoothing_for` the length; beyond
    :data:`ROLLED_GUESS_FROM_M` the initial guess is the rolled-out :func:`steady_guess`.
    """
    length = problem.event.require_distance("race")
    method = _smoothed(method, length)
    statement = pursuit(problem, method, **options)
    if length <= ROLLED_GUESS_FROM_M:
        return statement
    ride = steady_guess(problem, distance_m=length)
    return _in_blocks(replace(guessed(statement, ride), feasible_guess=True), method)


def _in_blocks(statement: OptimalControlProblem, method: Collocation) -> OptimalControlProblem:
    """The race phase's middle laps in blocks of ``method.block_laps`` (0: as it is)."""
    if not method.block_laps:
        return statement
    return enveloped(statement, "race", method.block_laps)


def _link(a: str, b: str) -> Constraint:
    """Phase ``b`` starts where distance-domain phase ``a`` ends (states in the same order)."""
    return Constraint(f"link_{a}_{b}", lambda e, q: e[b].x0 - e[a].xf)


def _standing(problem: Problem, method, finish_m: float, start_phase_m):
    """:func:`pacing.optimal.rider.pursuit`'s standing start and race phase to ``finish_m`` [m]."""
    event = replace(problem.event, distance_m=finish_m, duration_s=None, run_up_m=0.0,
                    standing_start=True, start_speed_mps=0.0)  # fmt: skip
    return pursuit(replace(problem, event=event), method, start_phase_m=start_phase_m)


def flying_start(
    problem: Problem, method: Collocation | None = None, *, start_phase_m: float | None = None
) -> OptimalControlProblem:
    """The fastest timed distance after a run-up from rest (``Event.run_up_m``).

    The rider starts at rest on the line (lap distance 0) with a full W' and is timed from
    the line at ``run_up_m`` over ``distance_m``. The run-up is a wind-up at most at CP
    (the standing start in time, as :func:`pacing.optimal.rider.pursuit`'s, and the ``"wind_up"`` in
    distance), then the ``"jump"``, at least at CP, over the last :data:`JUMP_M` before the
    line; the timed ``"race"`` follows in distance. The objective is the time from the line
    to the finish: the rider builds the speed with the same W' (and pedalling limit) that
    the timed distance then spends.

    Below CP a full W' stays full, so any wind-up power up to CP costs nothing and the
    free optimum rides on CP until it jumps, where the W' model switches from recovery to
    expenditure: IPOPT wandered there for hundreds of iterations and failed for some riders.
    Held below CP before the jump and above it in the jump, the ride is on CP only where
    one of these ordinary constraints is active.
    """
    event = problem.event
    run_up, total = event.run_up_m, event.run_up_m + event.require_distance("flying_start")
    method = _smoothed(method, total)
    base = _standing(problem, method, total, start_phase_m)
    start, race = base.phases
    jump_from = max(run_up - JUMP_M, base.start_phase_m)
    jump = replace(race, name="jump", start=jump_from, end=run_up)
    phases: tuple[Phase, ...] = (
        _held(start, -1.0),
        _held(replace(race, name="wind_up", end=jump_from), -1.0),
        _held(jump, 1.0),
        replace(race, start=run_up),
    )
    first = "wind_up"
    if jump_from <= base.start_phase_m:  # a run-up of a lap or less: all of it the jump
        jump = _held(replace(jump, start=base.start_phase_m), 1.0)
        phases, first = (start, jump, phases[3]), "jump"
    boundary = (
        *(c for c in base.boundary if c.name != "link"),
        Constraint(
            "link",
            lambda e, q: (
                e[first].x0 - ca.vertcat(e["start"].end, e["start"].xf[1], e["start"].xf[2])
            ),
        ),
        *(_link(a.name, b.name) for a, b in pairwise(phases[1:])),
    )
    statement = replace(
        base,
        problem=problem,
        phases=phases,
        boundary=boundary,
        objective=lambda e, q: (
            e["race"].xf[0] - e["race"].x0[0] + WIND_UP_TIME_WEIGHT * e["jump"].x0[0]
        ),
        splits_phase=first,
        timed_from_m=run_up,
        performance=lambda e, q: e["race"].xf[0] - e["race"].x0[0],
    )
    return guessed(statement, steady_guess(replace(problem, event=base.problem.event),
                                           distance_m=total))  # fmt: skip


@cache
def _held_rate(rate: ca.Function, side: float) -> ca.Function:
    x, u = ca.SX.sym("x", rate.size1_in(0)), ca.SX.sym("u")
    k, p = ca.SX.sym("track", 2), ca.SX.sym("p", rate.size1_in(3))
    out, path = rate(x, u, k, p)
    held = side * (p[PARAMETER_NAMES.index("cp_w")] - u * x[1])
    return ca.Function(f"{rate.name()}_held", [x, u, k, p], [out, ca.vertcat(path, held)])


def _held(phase: Phase, side: float) -> Phase:
    """``phase`` with its power held below CP (``side = -1``) or above it (``side = 1``).

    One more path row, ``side (CP - P) <= 0``; the speed is state 1 in either domain.
    """
    return replace(
        phase,
        rate=_held_rate(phase.rate, side),
        path_lower=(*phase.path_lower, -math.inf),
        path_upper=(*phase.path_upper, 0.0),
    )


@cache
def _clocked_rate(fatigue: bool) -> ca.Function:
    """:func:`pacing.optimal.rider.rider_rates`' time-domain rate, the clock a fourth state."""
    f_time, _ = rider_rates(fatigue)
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u")
    k, p = ca.SX.sym("track", 2), ca.SX.sym("p", f_time.size1_in(3))
    rate, path = f_time(x[:3], u, k, p)
    return ca.Function("f_clocked", [x, u, k, p], [ca.vertcat(rate, 1), path])


def _tail(problem: Problem, d0: float, t0: float, duration: float, ride: SteadyRide) -> Phase:
    """The last seconds of a time-limited event, in time from the race phase's end."""
    w0 = problem.rider.w_prime_j / W_SCALE

    def guess(sigma):
        states, force = ride.at_time(t0 + sigma)
        return np.vstack([states, t0 + sigma]), force

    return rider_phase(
        problem,
        _clocked_rate(problem.rider.power_limit_falls_with_w_prime),
        name="tail",
        domain="time",
        states=("distance_m", "speed_mps", "w_prime_balance_kj", "time_s"),
        state_lower=(d0, MIN_RACE_SPEED_MPS, 0.0, 0.0),
        state_upper=(d0 + MAX_SPEED_MPS * TAIL_DURATION_S[1], MAX_SPEED_MPS, 1.01 * w0, math.inf),
        start=0.0,
        end=None,
        end_bounds=TAIL_DURATION_S,
        end_guess=duration - t0,
        distance_state=0,
        time_state=3,
        intervals=TAIL_INTERVALS,
        guess=guess,
    )


def _duration(problem: Problem, where: str) -> float:
    """The event's duration [s]; ValueError naming ``where`` for a race over a distance."""
    event = problem.event
    if event.duration_s is None:
        raise ValueError(
            f"{where} needs a time-limited event, got a race over a distance "
            f"(event.distance_m = {event.distance_m:g} m): give event.duration_s instead"
        )
    return event.duration_s


def race_end_m(problem: Problem, ride: SteadyRide) -> float:
    """Where a time-limited event's race phase ends [m].

    A half-lap mark about :data:`TAIL_MARGIN_M` short of the steady ride's distance at the
    gun (two half laps at least).
    """
    half = problem.velodrome.lap_length_m / 2
    reach = float(np.interp(_duration(problem, "race_end_m"), ride.time_s, ride.distance_m))
    return max(2 * half, math.floor((reach - TAIL_MARGIN_M) / half) * half)


def time_limited(
    problem: Problem,
    method: Collocation | None = None,
    *,
    start_phase_m: float | None = None,
    reach_m: float | None = None,
) -> OptimalControlProblem:
    """The longest distance in ``Event.duration_s`` from a standing start (the hour record).

    Phases: :func:`pacing.optimal.rider.pursuit`'s standing start and race (in distance, to
    :func:`race_end_m`), then the ``"tail"`` in time (its own clock a fourth state, free
    duration) that ends at the gun. The objective is minus the distance at the gun over the
    steady ride's mean speed (so it is of the size of a time [s], like a pursuit's, and the
    smoothing weighs alike).

    The race phase's end is laid for the distance the ride is expected to reach at the gun:
    the steady ride's (:func:`steady_guess`), or ``reach_m`` [m] when given (a target
    distance, :mod:`pacing.optimal.targets`: a ride held to at least ``reach_m`` must be able to
    stop short of the rider's own best).
    """
    duration = _duration(problem, "time_limited")
    ride = (
        steady_guess(problem, duration_s=duration)
        if reach_m is None
        else steady_reach(problem, reach_m, duration)
    )
    d0 = race_end_m(problem, ride)
    method = _smoothed(method, d0)
    base = guessed(_standing(problem, method, d0, start_phase_m), ride)
    tail = _tail(problem, d0, ride.time_at(d0), duration, ride)
    speed = d0 / ride.time_at(d0)
    boundary = (
        *base.boundary,
        Constraint(
            "link_race_tail",
            lambda e, q: (
                e["tail"].x0 - ca.vertcat(d0, e["race"].xf[1], e["race"].xf[2], e["race"].xf[0])
            ),
        ),
        Constraint("gun", lambda e, q: e["tail"].xf[3] - duration),
    )
    statement = replace(
        base,
        problem=problem,
        phases=(*base.phases, tail),
        boundary=boundary,
        objective=lambda e, q: -e["tail"].xf[0] / speed,
        result="distance",
        performance=lambda e, q: e["tail"].xf[0],
        feasible_guess=True,
    )
    return _in_blocks(statement, method)


def statement_for(problem: Problem) -> StatementBuilder:
    """The statement builder ``problem``'s event needs.

    :func:`time_limited` for a duration, :func:`flying_start` for a run-up, else
    :func:`race` (:func:`pacing.optimal.rider.pursuit` with the rolled-out guess and the length's
    smoothing).
    """
    event = check_problem("statement_for", problem).event
    if event.time_limited:
        return time_limited
    if event.run_up_m:
        return flying_start
    return race
