"""The team pursuit as an optimal-control statement: four riders, one speed, a turn plan.

The riders ride in line at one centre-of-mass speed ``v``, the team's state; the control is
the team's acceleration ``a`` along its path [m/s^2]. Each rider's pedal force follows from
the single-rider model (:attr:`pacing.model.dynamics.Model.dynamics`, linear in the force):
``a = a0_i + eta_i F_i / m_i`` with ``a0_i`` the rider's acceleration without pedalling
(drag at their CdA times the drafting factor of their position, rolling resistance and
scrub), so ``F_i = m_i (a - a0_i) / eta_i``; no physics is written twice. Each rider's W'
balance is a state (Skiba et al. 2015) driven by their own power ``F_i v``, CP and W'. Path
constraints hold each rider's force between 0 and the pedalling limit at their own cadence
(their gear), and below the fatigue blend for a rider whose limit falls with W'.

The race distance and the time are those of the problem's reference rider's wheel path (the
``[rider]`` and ``[bike]`` of the problem file; their lean differs from each team rider's by
a fraction of a percent). The team is one point: the few metres between the leader's and the
third rider's front wheels are neglected (they start side by side on the line, and the time
is taken on the third rider's wheel, so the point is that wheel; the changes then happen a
few metres before the leader's bend exit).

The plan enters as parameters, not as phases: per rider and segment (the stretches between
bend exits, :func:`pacing.team.segments.segment_edges`) the drafting factor of the rider's position
and whether the rider is still in the race (``present``: 0 after the pull-off switches off
their W' rate and path constraints and freezes their balance), and per segment whether it
begins with a change. A change costs the line :attr:`pacing.problem.Team.change_distance_m` of
extra path ridden over the segment that begins with it (its ``dt/ds`` and every rate stretched
by ``(L_k + c) / L_k``), and the rider who swung off the front
:attr:`pacing.problem.Team.change_energy_j` of extra crank work, an extra pedal force
``E / (L_k + c)`` over that segment (``swung``: 1 for that rider), so it counts in their W' and
against their force limit. One NLP
then serves every plan of a squad size and event, and the multipliers of these parameters
rank every change of plan by first order from one solve (:mod:`pacing.team.search`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache, lru_cache

import casadi as ca
import numpy as np

from pacing.model import physics
from pacing.model.dynamics import (
    AUX_NAMES,
    PARAMETER_NAMES,
    build_model,
    parameter_vector,
    w_prime_rate,
)
from pacing.optimal.collocation import SMOOTHING, Collocation
from pacing.optimal.ocp import W_SCALE, Constraint, OptimalControlProblem, Phase
from pacing.optimal.rider import (
    MAX_SPEED_MPS,
    MIN_RACE_SPEED_MPS,
    START_ACCELERATION_MPS2,
    fatigue_limit,
    start_phase_length,
)
from pacing.problem import Problem, Team, TurnPlan
from pacing.team.segments import _team_of, segment_edges

__all__ = [
    "RIDER_KEYS",
    "TeamLayout",
    "rider_values",
    "team_layout",
    "team_pursuit",
    "team_quantities",
]

RIDER_KEYS = (
    "rider_mass_kg",
    "bike_mass_kg",
    "cda_m2",
    "com_height_m",
    "rolling_resistance",
    "scrub_per_deg",
    "eta_stiffness",
    "eta_bearings",
    "eta_drivetrain",
    "cp_w",
    "w_prime_j",
    "peak_power_w",
    "optimal_cadence_rpm",
    "development_m",
)
"""Model parameters each team rider has of their own; the air and the track are shared."""

ACCELERATION_BOUND_MPS2 = 10.0
"""Bound on the team's acceleration [m/s^2]: the riders' pedalling limits bind long before."""

W_SMOOTHING = 10.0
"""Width of the smooth switch between W' expenditure and recovery at CP [W], for the team.

Five times the single rider's (:data:`pacing.model.dynamics.W_PRIME_SMOOTHING_W`): a follower's
optimum sits *at* CP over long stretches (Skiba's rate has a kink there), and with 2 W IPOPT
wandered for hundreds of iterations; with 10 W it converges in about 50. The rate's error is
at most 5 W, within 10 W of CP only (measured: 15 ms on the finish of two riders without
changes, 247.611 s against 247.597 s)."""

SEGMENT_SHIFT_M = 1e-6
"""A point at a segment's end takes that segment's values (Radau points lie in (0, 1])."""

PLAN_VALUES_KEPT = 1024
"""Plans whose parameter values :meth:`TeamLayout.plan_values` keeps (3.3 kB each for the
4 km's 32 segments; a search ranks a few hundred)."""

GUESS_SPEED_MPS = 16.5
"""Speed the initial guess settles to [m/s] (59 km/h, a team pursuit's pace)."""


def track_rows(n: int) -> int:
    """Rows of :func:`_track_function`'s output for ``n`` riders."""
    return 2 + 3 * n + 1


@dataclass(frozen=True)
class TeamLayout:
    """Where each number sits in a team statement's parameter vector.

    The model's own (:data:`~pacing.model.dynamics.PARAMETER_NAMES`, the reference rider's) first,
    then
    :data:`RIDER_KEYS` per rider, the change distance and energy, and per segment each rider's
    drafting factor, presence and swing flag and the segment's change flag.
    """

    riders: int
    segments: int
    fatigue: tuple[bool, ...]
    """Each rider's ``power_limit_falls_with_w_prime`` (it adds a path constraint)."""
    edges: tuple[float, ...]
    """Segment boundaries [m], from 0 to the finish."""

    @property
    def names(self) -> tuple[str, ...]:
        """Every parameter's name, in the order of the vector."""
        out = list(PARAMETER_NAMES)
        out += [f"rider{i}.{key}" for i in range(self.riders) for key in RIDER_KEYS]
        out += ["change_distance_m", "change_energy_j"]
        for k in range(self.segments):
            for entry in ("factor", "present", "swung"):
                out += [f"segment{k}.{entry}{i}" for i in range(self.riders)]
            out.append(f"segment{k}.change")
        return tuple(out)

    def rider_index(self, i: int, key: str) -> int:
        """Index of rider ``i``'s ``key`` in the vector."""
        return len(PARAMETER_NAMES) + i * len(RIDER_KEYS) + RIDER_KEYS.index(key)

    @property
    def change_index(self) -> int:
        """Index of ``change_distance_m``."""
        return len(PARAMETER_NAMES) + self.riders * len(RIDER_KEYS)

    @property
    def energy_index(self) -> int:
        """Index of ``change_energy_j``."""
        return self.change_index + 1

    def segment_slice(self, k: int) -> slice:
        """Entries of segment ``k``: factors, presences, swing flags, change flag."""
        start = self.energy_index + 1 + k * (3 * self.riders + 1)
        return slice(start, start + 3 * self.riders + 1)

    def plan_values(self, team: Team, plan: TurnPlan) -> np.ndarray:
        """The segment entries of the vector for ``plan``: the one place they are built.

        Per segment each rider's drafting factor (:meth:`pacing.problem.Drafting.line_factors`:
        by position, the leader's by how many ride behind), presence, whether they swung off
        the front at the change the segment begins with, and the change flag. Kept for the
        last :data:`PLAN_VALUES_KEPT` plans (read-only): a search ranks every candidate by
        them, again in each replay of it (:mod:`pacing.team.ahead`).
        """
        return _plan_values(self, team, plan)

    def vector(self, problem: Problem, plan: TurnPlan) -> np.ndarray:
        """The whole parameter vector of ``problem`` (its team) riding ``plan``."""
        team = _team_of(problem)
        riders = [value for i in range(self.riders) for value in rider_values(problem, i)]
        reference = parameter_vector(problem.parameters())
        change = [team.change_distance_m, team.change_energy_j]
        return np.concatenate([reference, riders, change, self.plan_values(team, plan)])


@lru_cache(maxsize=PLAN_VALUES_KEPT)
def _plan_values(layout: TeamLayout, team: Team, plan: TurnPlan) -> np.ndarray:
    plan.check(team, layout.segments)
    lines, changes = plan.segment_lines(), set(plan.change_segments())
    masses = [r.rider.mass_kg for r in team.riders]
    out = []
    for k, line in enumerate(lines):
        in_line = dict(zip(line, team.drafting.line_factors(line, masses), strict=True))
        factor = [in_line.get(i, 1.0) for i in range(layout.riders)]
        present = [1.0 if i in line else 0.0 for i in range(layout.riders)]
        left = lines[k - 1][0] if k in changes else None
        swung = [1.0 if i == left and i in line else 0.0 for i in range(layout.riders)]
        out += [*factor, *present, *swung, 1.0 if k in changes else 0.0]
    values = np.array(out)
    values.flags.writeable = False
    return values


def rider_values(problem: Problem, i: int) -> tuple[float, ...]:
    """Team rider ``i``'s own model parameters, by :data:`RIDER_KEYS`."""
    member = _team_of(problem).riders[i]
    values = Problem(
        rider=member.rider,
        bike=member.bike,
        environment=problem.environment,
        velodrome=problem.velodrome,
        event=problem.event,
    ).parameters()
    return tuple(float(values[key]) for key in RIDER_KEYS)


def team_layout(problem: Problem) -> TeamLayout:
    """The parameter layout of ``problem``'s team pursuit (ValueError without a team)."""
    team = _team_of(problem)
    if not problem.event.standing_start:
        raise ValueError("a team pursuit starts from a standing start (event.standing_start)")
    edges = segment_edges(problem)
    fatigue = tuple(r.rider.power_limit_falls_with_w_prime for r in team.riders)
    return TeamLayout(len(team.riders), len(edges) - 1, fatigue, tuple(edges))


def _rider_vector(layout: TeamLayout, p, i: int, factor):
    """Rider ``i``'s full model vector: their own keys, the shared air and track, CdA x factor."""
    rows = []
    for j, name in enumerate(PARAMETER_NAMES):
        value = p[layout.rider_index(i, name)] if name in RIDER_KEYS else p[j]
        rows.append(value * factor if name == "cda_m2" else value)
    return ca.vertcat(*rows)


@cache
def _track_function(layout: TeamLayout) -> ca.Function:
    """``(s, p) -> [curvature, banking, factor_i..., present_i..., swing_i..., stretch]``.

    ``swing_i`` is rider ``i``'s extra pedal force for the change [N]: ``E / (L_k + c)``
    over a segment that begins with their swing off the front, else 0.
    """
    s = ca.SX.sym("s")
    p = ca.SX.sym("p", len(layout.names))
    kappa_beta = build_model().track(s, p[: len(PARAMETER_NAMES)])
    edges = np.array(layout.edges)
    inner, lengths = ca.DM(edges[1:-1]), np.diff(edges)
    at = s - SEGMENT_SHIFT_M
    rows = []
    c, energy, n = p[layout.change_index], p[layout.energy_index], layout.riders
    blocks = [p[layout.segment_slice(k)] for k in range(layout.segments)]
    for r in range(2 * n):
        rows.append(ca.pw_const(at, inner, ca.vertcat(*[b[r] for b in blocks])))
    for i in range(n):
        force = [b[2 * n + i] * energy / (lengths[k] + b[-1] * c) for k, b in enumerate(blocks)]
        rows.append(ca.pw_const(at, inner, ca.vertcat(*force)))
    stretch = [1 + b[-1] * c / lengths[k] for k, b in enumerate(blocks)]
    rows.append(ca.pw_const(at, inner, ca.vertcat(*stretch)))
    return ca.Function("team_track", [s, p], [ca.vertcat(kappa_beta, *rows)], ["s", "p"], ["track"])


@cache
def team_quantities(layout: TeamLayout) -> ca.Function:
    """Each rider's force, power, limit and W' rate at a state of the team.

    ``(v [m/s], w [kJ] per rider, a [m/s^2], track, p) -> (force [N], power [W],
    power_limit [W], force_limit [N], w_rate [W], v_wheel [m/s])``, one row per rider (the
    wheel speed: the reference rider's); the track is :func:`_track_function`'s output. The
    force is what the rider's motion asks plus their change's swing force.
    """
    model, n = build_model(), layout.riders
    v, w, a = ca.SX.sym("v"), ca.SX.sym("w", n), ca.SX.sym("a")
    trk, p = ca.SX.sym("track", track_rows(n)), ca.SX.sym("p", len(layout.names))
    geometry = trk[:2]
    force, power, p_limit, f_limit, rate = [], [], [], [], []
    for i in range(n):
        pi = _rider_vector(layout, p, i, trk[2 + i])
        q = dict(zip(PARAMETER_NAMES, ca.vertsplit(pi), strict=True))
        # the model's acceleration is linear in the force: a = a0 + eta F / m
        free_run, _, aux = model.dynamics(ca.vertcat(v, w[i] * W_SCALE), 0, geometry, pi)
        eta = physics.efficiency(q["eta_stiffness"], q["eta_bearings"], q["eta_drivetrain"])
        f_i = (q["rider_mass_kg"] + q["bike_mass_kg"]) * (a - free_run[0]) / eta + trk[
            2 + 2 * n + i
        ]
        force.append(f_i)
        power.append(f_i * v)
        p_limit.append(aux[AUX_NAMES.index("power_limit_w")])
        f_limit.append(aux[AUX_NAMES.index("force_limit_n")])
        rate.append(w_prime_rate(f_i * v, w[i] * W_SCALE, q["cp_w"], q["w_prime_j"], W_SMOOTHING))
    _, v_wheel, _ = model.dynamics(ca.vertcat(v, 0), 0, geometry, p[: len(PARAMETER_NAMES)])
    outs = [ca.vertcat(*x) for x in (force, power, p_limit, f_limit, rate)] + [v_wheel]
    names = ["force_n", "power_w", "power_limit_w", "force_limit_n", "w_rate_w", "v_wheel"]
    return ca.Function(
        "team_quantities", [v, w, a, trk, p], outs, ["v", "w", "a", "track", "p"], names
    )


@dataclass(frozen=True)
class _Pedalling:
    """Each rider's pedalling at a point: one CasADi expression a rider in every field."""

    force_n: list
    """Pedal force [N]."""
    power_w: list
    """Crank power [W]."""
    power_limit_w: list
    """The pedalling power limit at the rider's cadence [W]."""
    force_limit_n: list
    """The pedal force limit [N]."""


def _path(layout: TeamLayout, pedalling: _Pedalling, w, present, p):
    """Path rows ``<= 0``: each present rider's force in [0, limit] (and the fatigue blend)."""
    force, f_limit = pedalling.force_n, pedalling.force_limit_n
    rows = []
    for i in range(layout.riders):
        on = present[i]
        off = 1 - on  # an absent rider's rows sit at -1: never active
        rows += [on * (force[i] - f_limit[i]) - off, -on * force[i] - off]
        if layout.fatigue[i]:
            cp, w_prime = (p[layout.rider_index(i, k)] for k in ("cp_w", "w_prime_j"))
            blend = fatigue_limit(pedalling.power_limit_w[i], w[i] * W_SCALE, cp, w_prime)
            rows.append(on * (pedalling.power_w[i] - blend) - off)
    return ca.vertcat(*rows)


@cache
def team_rates(layout: TeamLayout) -> tuple[ca.Function, ca.Function]:
    """The team's dynamics in time and in distance, for :attr:`pacing.optimal.ocp.Phase.rate`.

    In time ``x = [distance m, speed m/s, W'_i kJ...]``, in distance
    ``x = [time s, speed m/s, W'_i kJ...]``; ``u`` the team's acceleration [m/s^2].
    """
    n = layout.riders
    xs, us = ca.SX.sym("x", 2 + n), ca.SX.sym("u")
    trk, ps = ca.SX.sym("track", track_rows(n)), ca.SX.sym("p", len(layout.names))
    v, w = xs[1], xs[2:]
    force, power, p_lim, f_lim, rate, v_wheel = team_quantities(layout)(v, w, us, trk, ps)
    present, stretch = trk[2 + n : 2 + 2 * n], trk[-1]
    pedalling = _Pedalling(*(ca.vertsplit(x) for x in (force, power, p_lim, f_lim)))
    path = _path(layout, pedalling, w, ca.vertsplit(present), ps)
    w_dot = present * rate / W_SCALE
    in_time = ca.vertcat(v_wheel, us, w_dot)
    in_distance = stretch * ca.vertcat(1, us, w_dot) / v_wheel
    return (
        ca.Function("team_time", [xs, us, trk, ps], [in_time, path]),
        ca.Function("team_dist", [xs, us, trk, ps], [in_distance, path]),
    )


def _phases(problem: Problem, layout: TeamLayout, start_m: float, eps: float) -> tuple:
    """The standing start in time and the race in distance (states as :func:`team_rates`)."""
    n, team = layout.riders, _team_of(problem)
    full = np.array([r.rider.w_prime_j for r in team.riders]) / W_SCALE
    f_time, f_dist = team_rates(layout)
    a0, finish = START_ACCELERATION_MPS2, problem.event.require_distance("a team pursuit")
    t_start = math.sqrt(2 * start_m / a0)
    paths = f_time.size1_out(1)
    common = {
        "control": "team_acceleration_mps2",
        "path_lower": (-math.inf,) * paths,
        "path_upper": (0.0,) * paths,
        "control_lower": -ACCELERATION_BOUND_MPS2,
        "control_upper": ACCELERATION_BOUND_MPS2,
    }
    w_names = tuple(f"w_prime_balance_kj_{r.name}" for r in team.riders)

    def start_guess(t):
        states = np.vstack([0.5 * a0 * t**2, a0 * t, np.repeat(full[:, None], t.size, 1)])
        return states, np.full(t.size, a0)

    def race_guess(s):
        run = s - start_m
        v_in = a0 * t_start
        v = GUESS_SPEED_MPS + (v_in - GUESS_SPEED_MPS) * np.exp(-run / 60.0)
        t = t_start + run / GUESS_SPEED_MPS + 5.0 * (1 - np.exp(-run / 60.0))
        wbal = full[:, None] * (1 - 0.9 * run / (finish - start_m))[None, :]
        return np.vstack([t, v, wbal]), np.zeros(s.size)

    start = Phase(
        name="start",
        domain="time",
        states=("distance_m", "speed_mps", *w_names),
        rate=f_time,
        state_lower=(0.0,) * (2 + n),
        state_upper=(1.5 * start_m, MAX_SPEED_MPS, *(1.01 * full)),
        start=0.0,
        end=None,
        end_bounds=(0.2, 30.0),
        end_guess=t_start,
        distance_state=0,
        grading=4.0,
        guess=start_guess,
        **common,
    )
    race = Phase(
        name="race",
        domain="distance",
        states=("time_s", "speed_mps", *w_names),
        rate=f_dist,
        state_lower=(0.0, MIN_RACE_SPEED_MPS, *(0.0,) * n),
        state_upper=(math.inf, MAX_SPEED_MPS, *(1.01 * full)),
        start=start_m,
        end=finish,
        time_state=0,
        smoothing=eps,
        guess=race_guess,
        **common,
    )
    return start, race


def _boundary(layout: TeamLayout, start_m: float) -> tuple[Constraint, ...]:
    """At rest on the line with every W' full; the phases linked."""

    def full(q):
        return ca.vertcat(*[q[f"rider{i}.w_prime_j"] / W_SCALE for i in range(layout.riders)])

    def initial(e, q):
        return e["start"].x0 - ca.vertcat(0, 0, full(q))

    def link(e, q):
        start = e["start"]
        return e["race"].x0 - ca.vertcat(start.end, start.xf[1:])

    return (
        Constraint("initial", initial),
        Constraint("start_length", lambda e, q: e["start"].xf[0] - start_m),
        Constraint("link", link),
    )


def team_pursuit(
    problem: Problem,
    method: Collocation | None = None,
    *,
    plan: TurnPlan,
    start_phase_m: float | None = None,
) -> OptimalControlProblem:
    """The soonest finish of ``problem``'s team riding ``plan``, as an optimal-control problem.

    Parameters
    ----------
    problem : Problem
        A problem with a team (:attr:`pacing.problem.Problem.team`), a standing start.
    method : Collocation, optional
        The discretisation; its ``smoothing`` [s m/N^2] is applied to the reference rider's
        equivalent force ``m a / eta`` (default :data:`pacing.optimal.collocation.SMOOTHING`).
    plan : TurnPlan
        Order, turns and pull-off; it sets the statement's parameter values only, so every
        plan of a squad shares one NLP.
    start_phase_m : float, optional
        Length of the time-domain start [m] (:func:`pacing.optimal.rider.start_phase_length`).
    """
    layout = team_layout(problem)
    start_m = start_phase_length(problem, start_phase_m)
    if start_m >= layout.edges[1]:
        raise ValueError(f"start_phase_m must end before the first bend exit, got {start_m}")
    mass = problem.total_mass_kg / problem.bike.efficiency
    smoothing = (SMOOTHING if method is None else method.smoothing) * mass**2
    start, race = _phases(problem, layout, start_m, smoothing)
    return OptimalControlProblem(
        problem=problem,
        phases=(start, race),
        boundary=_boundary(layout, start_m),
        objective=lambda ends, q: ends["race"].xf[0],
        track=_track_function(layout),
        splits_phase="race",
        start_phase_m=start_m,
        parameter_names=layout.names,
        parameter_values=tuple(layout.vector(problem, plan)),
    )
