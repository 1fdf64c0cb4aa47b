"""A given turn plan ridden forward in time: a coach's schedule checked against W'.

:func:`simulate_team` rides a :class:`pacing.problem.TurnPlan` with one of three targets:

- ``speed_kmh``: a steady speed, the lap's mean wheel speed (reached from the start at the
  riders' limits);
- ``half_lap_times_s``: a target time for every half lap, read as a schedule on the clock:
  the team rides to be at each half-lap mark at the sum of the times up to it (the first
  half lap's time includes the standing start, which is ridden at the riders' limits until
  the team is on schedule; :data:`CATCH_RAD_S` says how it keeps the clock);
- ``leader_power``: the leader's power against time, ``(time_s, power_w)`` (an optimum's,
  :func:`replay_optimum`, or a power plan).

The team's acceleration follows the target: for a speed, ``(V - v) / TAU_S`` with ``v`` the
team's centre-of-mass speed and ``V`` the even one that rides the target's mean wheel speed
(:func:`com_speed`: the riders hold an even effort through the bends); for a schedule, ``V``
the half lap's even speed and the acceleration the clock-keeping of :data:`CATCH_RAD_S` asks
for the distance the team is behind the schedule's clock, held over each time step;
for a power, the acceleration at which the leader's pedal force is the commanded one. It is
held within what every rider still in the race can give (no rider over their pedalling
limit at their cadence, none below zero), so a target faster than the riders can ride is
ridden at their limits. Each rider's power and W' balance follow from the team's speed and
acceleration and their position (:func:`pacing.team.statement.team_quantities`, the optimiser's
own expressions, with its W' smoothing); classic RK4 in time, the step of one rider's
simulation (:func:`pacing.integrate.step.rk4_step`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from pacing._arguments import check_type
from pacing.integrate.step import rk4_step
from pacing.model import physics, velodrome
from pacing.model.dynamics import PARAMETER_NAMES, build_model
from pacing.optimal.ocp import W_SCALE
from pacing.optimal.optimum import crossed_splits, ride_quantities
from pacing.problem import Problem, TurnPlan, check_problem
from pacing.ride import Ride, laps_from_splits
from pacing.team.result import (
    TeamPacing,
    TeamRiderResult,
    TeamTurn,
    _TeamSamples,
    team_document,
)
from pacing.team.schedule import plan_laps
from pacing.team.segments import _team_of
from pacing.team.statement import _track_function, team_layout, team_quantities

__all__ = [
    "TAU_S",
    "TeamSimulation",
    "check_lap_times",
    "replay_optimum",
    "simulate_team",
    "top_wheel_speed_mps",
]

TAU_S = 1.0
"""Time constant of the speed-following acceleration [s]."""

CATCH_RAD_S = 1.5
"""Natural frequency of the schedule's clock-keeping [rad/s]. With ``g`` the distance the
team is behind the schedule's clock and ``V`` the half lap's even speed (:func:`_schedule`),
the team is asked for
``a = 2 w (V - v) + w^2 g``: then ``g'' + 2 w g' + w^2 g = 0``, critically damped (the marks
are met without swinging about them) with a time constant ``1 / w`` of 0.7 s. A control
design of this module (as :data:`TAU_S`), not a number of the physics."""

EASE_MPS2 = 0.15
"""The deceleration a team ahead of the schedule is assumed to make by easing off [m/s^2]:
the speed it catches up at is held to ``sqrt(2 EASE_MPS2 g)`` above the schedule's, so it
can lose the excess by the mark instead of overshooting it. A line at 55-60 km/h coasting
loses about 0.2-0.3 m/s^2 (drag 1/2 rho CdA v^2 of a drafted CdA of 0.12-0.2 m^2 with
rolling resistance, over about 85 kg, eq. 5-7); 0.15 stays below it. A control design."""

DT_S = 0.02
"""Time step [s]."""

REST_MPS = 0.05
"""Below this speed a power command is read as a force at the riders' limits [m/s]."""


@dataclass(frozen=True, eq=False, kw_only=True)
class TeamSimulation(Ride):
    """A team riding a plan: a :class:`pacing.ride.Ride` (the leader's series) and the team."""

    plan: TurnPlan
    riders: tuple[TeamRiderResult, ...]
    turns: tuple[TeamTurn, ...]
    finish_rider: str
    leader: np.ndarray = field(default_factory=lambda: np.zeros(0, int), repr=False)
    kind = "simulation"

    def to_dict(self) -> dict:
        """:meth:`pacing.ride.Ride.to_dict` with the ``team`` block (``team_document``)."""
        return {**super().to_dict(), "team": team_document(self)}


def _rhs_function(layout):
    """``(y, p, lead, speed_mode, v_target, p_cmd) -> (ydot, a, powers, w_rates, v_wheel)``."""
    import casadi as ca

    n = layout.riders
    y, p = ca.SX.sym("y", 2 + n), ca.SX.sym("p", len(layout.names))
    lead, mode, v_target, p_cmd = (
        ca.SX.sym("lead", n),
        ca.SX.sym("m"),
        ca.SX.sym("vt"),
        ca.SX.sym("P"),
    )
    trk = _track_function(layout)(y[0], p)
    quantities = team_quantities(layout)
    f0, _, _, f_lim, _, v_wheel = quantities(y[1], y[2:], 0, trk, p)
    f1 = quantities(y[1], y[2:], 1, trk, p)[0]
    slope = f1 - f0  # the force is affine in the acceleration
    present = trk[2 + n : 2 + 2 * n]
    big = 1e3
    a_max = ca.mmin((f_lim - f0) / slope + (1 - present) * big)
    a_min = ca.mmax(-f0 / slope - (1 - present) * big)
    force_cmd = ca.if_else(y[1] < REST_MPS, ca.dot(lead, f_lim), p_cmd / ca.fmax(y[1], REST_MPS))
    a_power = (force_cmd - ca.dot(lead, f0)) / ca.dot(lead, slope)
    a_speed = (v_target - y[1]) / TAU_S  # the centre of mass's: even power through the bends
    a = ca.fmin(ca.fmax(ca.if_else(mode > 0.5, a_speed, a_power), a_min), a_max)
    _, power, _, _, rate, _ = quantities(y[1], y[2:], a, trk, p)
    ydot = ca.vertcat(v_wheel / trk[-1], a, present * rate / W_SCALE)
    return ca.Function(
        "team_rhs", [y, p, lead, mode, v_target, p_cmd], [ydot, a, present * power, v_wheel]
    )


def com_speed(problem: Problem, wheel_speed: float, points: int = 400) -> float:
    """The steady centre-of-mass speed whose mean wheel speed over a lap is ``wheel_speed``.

    Riders hold an even effort, so their centre of mass keeps an even speed while the wheels,
    on the longer line, run faster through the bends (eq. 11). A lap at a wheel speed ``u``
    takes ``L / u``; at an even centre-of-mass speed ``V`` it takes ``(1/V) * integral of
    ds / r(s)`` with ``r`` the wheel-to-centre-of-mass ratio at ``V``, so ``V = u * mean(1/r)``,
    solved by a few fixed-point steps (the lean, hence ``r``, depends on ``V``) for the
    reference rider's centre-of-mass height [m/s].
    """
    v = problem.velodrome
    s = (np.arange(points) + 0.5) * v.lap_length_m / points
    kappa = velodrome.curvature(s, v.lap_length_m, v.bend_radius_m, v.transition_length_m)
    height, speed = problem.rider.com_height_m, wheel_speed
    for _ in range(4):
        alpha = physics.tipping_angle(speed, kappa, height)
        speed = wheel_speed * float(
            np.mean(1 / physics.wheel_to_com_distance_ratio(kappa, alpha, height))
        )
    return speed


def top_wheel_speed_mps(rider, bike) -> float:
    """The fastest wheel speed the pedalling limit lets a rider hold on a fixed gear [m/s].

    The limit's torque falls linearly to zero at twice the optimal cadence
    (:mod:`pacing.model.pedalling`); on a fixed gear the cadence is the wheel speed over the
    development, so above ``2 c_opt / 60 * development`` the legs give nothing: no lap is
    ridden faster than the lap length at this speed.

    Parameters
    ----------
    rider : pacing.problem.Rider
        Its ``optimal_cadence_rpm`` [rpm].
    bike : pacing.problem.Bike
        Its ``development_m``, the distance a crank turn rides [m].
    """
    return 2.0 * rider.optimal_cadence_rpm / 60.0 * bike.development_m


def check_lap_times(problem: Problem, plan: TurnPlan, lap_times_s: Sequence[float]) -> None:
    """ValueError for the first turn whose lap time no rider in its line can ride.

    A turn's lap time is ridden by everyone in the line at that turn, so it is refused if
    the lap is shorter in time than the lap length at the slowest of their
    :func:`top_wheel_speed_mps`; the message names the turn, its leader and laps, the speed
    asked and the bound (with the rider and the gear it comes from).
    """
    riders, lap = _team_of(problem).riders, problem.velodrome.lap_length_m
    turns = plan_laps(problem, plan)
    for k, (line, (name, start, end), time_s) in enumerate(
        zip(plan.lines(), turns, lap_times_s, strict=True), 1
    ):
        slowest = min(line, key=lambda i: top_wheel_speed_mps(riders[i].rider, riders[i].bike))
        who = riders[slowest]
        top = top_wheel_speed_mps(who.rider, who.bike)
        if time_s < lap / top:
            raise ValueError(
                f"turn {k} (rider {name}, laps {start:.2f}-{end:.2f}): lap_time_s {time_s:g} s is "
                f"{3.6 * lap / time_s:,.0f} km/h; a lap of this track ({lap:g} m) takes at least "
                f"{lap / top:.2f} s at the pedalling limit's top speed ({3.6 * top:.0f} km/h: "
                f"twice {who.name}'s optimal cadence of {who.rider.optimal_cadence_rpm:g} rpm "
                f"on a {who.bike.development_m:.2f} m development)"
            )


SCHEDULE_STEP_M = 0.25
"""Spacing of the race distance a schedule's clock is tabulated at [m]."""


def _schedule(problem, layout, pvec, times: np.ndarray) -> tuple[Callable, Callable]:
    """A half-lap schedule's clock ``t_ref(s)`` [s] and even speed ``V(s)`` [m/s].

    Within each half lap the clock runs as an even centre-of-mass speed rides it: the
    centre of mass covers ``ds stretch / r`` for ``ds`` of race distance, ``r`` the wheel's
    path over the centre of mass's (eq. 11, at the half lap's lean) and ``stretch`` the
    path the changes add (the track's last entry), so a team at the even speed is on the
    clock all along, not only at the marks; ``V`` is that distance over the half lap's time.
    """
    half = problem.velodrome.lap_length_m / 2
    marks_m = half * np.arange(times.size + 1)
    s = np.linspace(0.0, marks_m[-1], int(np.ceil(marks_m[-1] / SCHEDULE_STEP_M)) + 1)
    track = np.asarray(_track_function(layout)(s[None, :], pvec)).T
    kappa, stretch = track[:, 0], track[:, -1]
    height = problem.rider.com_height_m
    k = np.minimum((s // half).astype(int), times.size - 1)
    lean = physics.tipping_angle(
        np.array([com_speed(problem, half / t) for t in times])[k], kappa, height
    )
    per_m = stretch / physics.wheel_to_com_distance_ratio(kappa, lean, height)
    com_m = np.concatenate([[0.0], np.cumsum(np.diff(s) * (per_m[1:] + per_m[:-1]) / 2)])
    marks_com = np.interp(marks_m, s, com_m)
    marks_s = np.concatenate([[0.0], np.cumsum(times)])
    speeds = np.diff(marks_com) / times
    t_ref = np.interp(com_m, marks_com, marks_s)

    def clock(x: float) -> float:
        return float(np.interp(x, s, t_ref))

    def speed(x: float) -> float:
        return float(speeds[min(int(x // half), speeds.size - 1)])

    return clock, speed


class _Command:
    """The target at a race distance: a speed, or the leader's power (per segment)."""

    speed: Callable[[float], float]
    """The target centre-of-mass speed at a race distance [m/s] (a speed target)."""
    power: tuple[np.ndarray, np.ndarray] | None = None
    """The leader's power [W] against race distance [m] (a power target)."""

    def __init__(self, layout, problem, speed_kmh, half_lap_times_s, leader_power, pvec):
        self.edges = np.array(layout.edges)
        self.mode = 1.0
        given = sum(x is not None for x in (speed_kmh, half_lap_times_s, leader_power))
        if given != 1:
            raise ValueError(
                "simulate_team needs exactly one of speed_kmh, half_lap_times_s and leader_power"
            )
        half = problem.velodrome.lap_length_m / 2
        if speed_kmh is not None:
            if not 10 <= speed_kmh <= 90:
                raise ValueError(f"simulate_team: speed_kmh must be in [10, 90], got {speed_kmh!r}")
            steady = com_speed(problem, speed_kmh / 3.6)
            self.speed = lambda s: steady
        elif half_lap_times_s is not None:
            times = np.asarray(half_lap_times_s, dtype=float)
            count = int(np.ceil(problem.event.distance_m / half - 1e-9))
            if times.size != count or np.any(times <= 0):
                raise ValueError(
                    f"simulate_team: half_lap_times_s must give {count} positive times (one per "
                    f"half lap), got {times.size}"
                )
            self.clock, self.speed = _schedule(problem, layout, pvec, times)
        else:
            self.mode = 0.0
            dist, power = (np.asarray(x, dtype=float) for x in leader_power)
            self.power = (dist, power)

    clock: Callable[[float], float] | None = None
    """A schedule's time at a race distance [s] (a half-lap schedule), else None."""

    def __call__(self, s: float, behind_s: float = 0.0, v: float = 0.0) -> tuple[float, float]:
        """(target centre-of-mass speed [m/s], leader power [W]) at race distance ``s``.

        ``behind_s``: how far the team at speed ``v`` [m/s] is behind a schedule's clock [s]
        (:meth:`behind`); the target is then the speed that gives the acceleration of
        :data:`CATCH_RAD_S` through ``(target - v) / TAU_S``.
        """
        if self.power is None and self.clock is None:
            return float(self.speed(s)), 0.0
        if self.power is None:
            steady, w = float(self.speed(s)), CATCH_RAD_S
            gap = steady * behind_s  # [m]
            catch = np.sign(gap) * min(w * abs(gap) / 2, np.sqrt(2 * EASE_MPS2 * abs(gap)))
            return v + TAU_S * 2 * w * (steady + catch - v), 0.0
        dist, power = self.power
        k = int(np.searchsorted(self.edges[1:-1], s - 1e-6, side="right"))
        low, high = self.edges[k], self.edges[k + 1]
        inside = (dist >= low - 1e-9) & (dist <= high + 1e-9)
        d, pw = dist[inside], power[inside]
        if k > 0 and d.size > 1:  # at the segment's start the new leader's value
            d, pw = d[1:], pw[1:]
        return 0.0, float(np.interp(s, d, pw))

    def behind(self, t: float, s: float) -> float:
        """The time the team at ``s`` [m] at ``t`` [s] is behind a schedule's clock [s]."""
        return 0.0 if self.clock is None else t - self.clock(s)


def _integrate(rhs, problem, layout, plan, pvec, command, dt, max_time_s):
    """RK4 from rest to the finish (or ``max_time_s``): samples of t, y, a, powers, v_wheel.

    Each step is :func:`pacing.integrate.step.rk4_step` of the team's right-hand side
    (:func:`_rhs_function`), its first stage the sample at the step's start.
    """
    n, finish = layout.riders, problem.event.distance_m
    lines = plan.segment_lines()
    inner = np.array(layout.edges[1:-1])
    full = np.array([r.rider.w_prime_j for r in problem.team.riders]) / W_SCALE

    behind = (0.0, 0.0)  # a schedule's gap and the speed, held over each step

    def f(y, sample=0):  # the target and the leader follow the distance, not the time
        k = int(np.searchsorted(inner, y[0] - 1e-6, side="right"))
        lead = np.zeros(n)
        lead[lines[min(k, len(lines) - 1)][0]] = 1.0
        v_target, p_cmd = command(float(y[0]), *behind)
        out = rhs(y, pvec, lead, command.mode, v_target, p_cmd)
        return np.asarray(out[0]).ravel(), out

    y, t = np.concatenate([[0.0, 0.0], full]), 0.0
    samples = []
    while t < max_time_s:
        behind = (command.behind(t, float(y[0])), float(y[1]))
        first = f(y)
        out = first[1]
        samples.append((t, y.copy(), float(out[1]), np.asarray(out[2]).ravel(), float(out[3])))
        if y[0] >= finish:
            break
        y, t = rk4_step(f, y, dt, first)[0], t + dt
    return samples


def simulate_team(
    problem: Problem,
    plan: TurnPlan,
    *,
    speed_kmh: float | None = None,
    half_lap_times_s: Sequence[float] | None = None,
    leader_power: tuple[ArrayLike, ArrayLike] | None = None,
    dt: float = DT_S,
    max_time_s: float = 600.0,
) -> TeamSimulation:
    """Ride ``plan`` forward in time with one target (see the module) and every rider's W'.

    Parameters
    ----------
    problem : Problem
        The squad and race.
    plan : TurnPlan
        Order, turns and pull-off (:func:`pacing.team.schedule.plan_from_laps` builds one from
        a coach's schedule in laps).
    speed_kmh : float, optional
        A steady target wheel speed [km/h].
    half_lap_times_s : sequence of float, optional
        A target time for each half lap [s].
    leader_power : (distance_m, power_w), optional
        The leader's power against race distance (per segment; at a segment's start the
        new leader's).
    dt : float
        RK4 time step [s].
    max_time_s : float
        The ride stops here if it has not finished [s].

    Returns
    -------
    TeamSimulation
        ``finish_time_s`` None if the team did not finish in ``max_time_s``; each rider's W'
        balance, negative where the plan asks more than a rider has.
    """
    check_problem("simulate_team", problem)
    check_type("simulate_team", "plan", plan, TurnPlan, "a pacing.TurnPlan")
    layout = team_layout(problem)
    plan.check(_team_of(problem), layout.segments)
    pvec = layout.vector(problem, plan)
    command = _Command(layout, problem, speed_kmh, half_lap_times_s, leader_power, pvec)
    samples = _integrate(
        _rhs_function(layout), problem, layout, plan, pvec, command, dt, max_time_s
    )
    return _simulation(problem, layout, plan, pvec, samples)


def _simulation(problem, layout, plan, pvec, samples) -> TeamSimulation:
    t = np.array([x[0] for x in samples])
    y = np.array([x[1] for x in samples]).T
    power = np.array([x[3] for x in samples]).T
    finish = problem.event.require_distance("simulate_team")
    finish_t = float(np.interp(finish, y[0], t)) if y[0, -1] >= finish else None
    if finish_t is not None:  # end the series on the line, interpolated across it
        line = np.array([np.interp(finish_t, t, row) for row in y])[:, None]
        line[0] = finish
        keep = y[0] < finish
        t, y, power = t[keep], y[:, keep], power[:, keep]
        t = np.append(t, finish_t)
        y = np.hstack([y, line])
        power = np.hstack([power, power[:, -1:]])
    inner = np.array(layout.edges[1:-1])
    lines = plan.segment_lines()
    seg = np.minimum(np.searchsorted(inner, y[0] - 1e-6, side="right"), len(lines) - 1)
    lead = np.array([lines[k][0] for k in seg])
    cols = np.arange(t.size)
    ref = {"time_s": t, "distance_m": y[0], "speed_com_mps": y[1]}
    ref["pedal_force_n"] = power[lead, cols] / np.maximum(y[1], REST_MPS)
    ref["w_prime_balance_j"] = y[2:][lead, cols] * W_SCALE
    series = ride_quantities(ref, build_model().track, pvec[: len(PARAMETER_NAMES)])
    series["power_w"] = power[lead, cols]
    splits = crossed_splits(series, problem.velodrome.lap_length_m)
    work = np.concatenate(
        [[0.0], np.cumsum(np.diff(t) * (series["power_w"][1:] + series["power_w"][:-1]) / 2)]
    )
    team = _team_of(problem)
    ridden = _TeamSamples(team, plan, np.array(layout.edges), series, power, y[2:])
    return TeamSimulation(
        problem=problem,
        finish_time_s=finish_t,
        splits=splits,
        laps=laps_from_splits(
            splits, t, work, finish=None if finish_t is None else (finish, finish_t)
        ),
        series=series,
        plan=plan,
        leader=lead,
        riders=ridden.riders(),
        turns=() if finish_t is None else ridden.turns(),
        finish_rider=team.names[plan.timed_rider(team)],
    )


def replay_optimum(ride: TeamPacing, dt: float = DT_S) -> TeamSimulation:
    """The optimum's leader power ridden forward in time (it finishes within 0.05 s of it)."""
    check_type(
        "replay_optimum",
        "ride",
        ride,
        TeamPacing,
        "a pacing.TeamPacing (from pacing.optimize_team or TeamOptimizer.solve)",
    )
    s = ride.series
    return simulate_team(
        ride.problem, ride.plan, leader_power=(s["distance_m"], s["power_w"]), dt=dt
    )
