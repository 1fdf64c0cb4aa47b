"""The optimal team pursuit as a ride: :class:`TeamPacing`, with each rider and each turn.

:class:`TeamPacing` is an :class:`pacing.optimal.optimum.OptimalPacing` (times, speeds, half-lap
splits, laps) whose ``series`` follow the *leader*: ``power_w``, ``power_limit_w`` and
``w_prime_balance_j`` are those of whoever is on the front at each point; speeds, lean and
the track are the team's (the reference rider's wheel path). Each rider's own power and W'
balance are in :attr:`TeamPacing.riders`, each turn in :attr:`TeamPacing.turns`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pacing.model.dynamics import PARAMETER_NAMES, build_model
from pacing.optimal.optimum import (
    DENSE_POINTS,
    OptimalPacing,
    SolverStats,
    join_phases,
    ride_fields,
    ride_quantities,
)
from pacing.problem import Team, TurnPlan
from pacing.ride import jsonable
from pacing.team.statement import SEGMENT_SHIFT_M, TeamLayout, team_quantities

__all__ = [
    "EMPTY_FRACTION",
    "TeamPacing",
    "TeamRiderResult",
    "TeamTurn",
    "team_document",
    "team_pacing",
]

EMPTY_FRACTION = 0.01
"""A rider's W' has run out where less than this share of their W' is left."""


@dataclass(frozen=True)
class TeamRiderResult:
    """One rider's ride in the team: power and W' balance along the race."""

    name: str
    power_w: np.ndarray = field(repr=False)
    """Crank power at the samples of :attr:`TeamPacing.series` [W] (0 once pulled off)."""
    w_prime_balance_j: np.ndarray = field(repr=False)
    """W' balance at the same samples [J] (frozen once pulled off)."""
    w_prime_j: float
    """The rider's W' [J]."""
    w_prime_min_j: float
    """Lowest W' balance [J]."""
    empty_at_m: float | None
    """Race distance where less than :data:`EMPTY_FRACTION` of W' was first left [m]; None
    if never."""
    finishes: bool
    """True if the rider rides to the finish (False: pulled off)."""
    pulled_off_at_m: float | None
    """Race distance of the pull-off [m]; None for a finisher."""


@dataclass(frozen=True)
class TeamTurn:
    """One turn on the front."""

    rider: str
    """The leader's name."""
    from_m: float
    """Race distance where the turn starts [m] (0, or a bend exit)."""
    to_m: float
    """Race distance where it ends [m] (a bend exit, or the finish)."""
    lead_power_w: float
    """The leader's time-mean power over the turn [W]."""
    follower_power_w: Mapping[str, float]
    """Each follower's time-mean power over the turn [W], by name, in line order."""
    from_s: float = 0.0
    """Time at the turn's start [s]."""
    to_s: float = 0.0
    """Time at its end [s]."""


@dataclass(frozen=True, eq=False, kw_only=True)
class TeamPacing(OptimalPacing):
    """The optimal ride of a team riding a plan: an :class:`OptimalPacing` and the team.

    ``series`` follow the leader (power, limit and W' of whoever is on the front); the team's
    time is taken on the last finisher's front wheel (:attr:`finish_rider`).
    """

    plan: TurnPlan
    """The turn plan ridden (order, turns, pull-off)."""
    riders: tuple[TeamRiderResult, ...]
    """Each rider, in the order of the team's riders."""
    turns: tuple[TeamTurn, ...]
    """Each turn, in ride order."""
    finish_rider: str
    """The rider on whose front wheel the time is taken (the last finisher in the line)."""
    leader: np.ndarray = field(default_factory=lambda: np.zeros(0, int), repr=False)
    """Index of the team rider on the front at each sample of ``series``."""

    @property
    def w_prime_min_j(self) -> dict[str, float]:
        """Each rider's lowest W' balance [J], by name."""
        return {r.name: r.w_prime_min_j for r in self.riders}

    def team_dict(self) -> dict[str, Any]:
        """The team's part of :meth:`to_dict` (:func:`team_document`)."""
        return team_document(self)

    def to_dict(self) -> dict[str, Any]:
        """:meth:`OptimalPacing.to_dict` with a ``team`` block (:meth:`team_dict`)."""
        return {**super().to_dict(), "team": self.team_dict()}


def team_document(ride) -> dict[str, Any]:
    """A team ride's ``team`` block of its JSON: each rider and each turn, JSON-ready.

    ``riders``: ``name``, ``w_prime_j``, ``w_prime_min_j``, ``w_prime_final_j``,
    ``empty_at_m``, ``finishes``, ``pulled_off_at_m``; ``turns``: ``rider``, ``from_m``,
    ``to_m``, ``from_s``, ``to_s``, ``lead_power_w``, ``follower_power_w`` (by name);
    and the plan (``order`` by name, ``turns`` in segments, ``pull_off``) and
    ``finish_rider``.
    """
    names = ride.problem.team.names
    riders = [
        {
            "name": r.name,
            "w_prime_j": r.w_prime_j,
            "w_prime_min_j": r.w_prime_min_j,
            "w_prime_final_j": float(r.w_prime_balance_j[-1]),
            "empty_at_m": r.empty_at_m,
            "finishes": r.finishes,
            "pulled_off_at_m": r.pulled_off_at_m,
        }
        for r in ride.riders
    ]
    turns = [
        {
            "rider": t.rider,
            "from_m": t.from_m,
            "to_m": t.to_m,
            "from_s": t.from_s,
            "to_s": t.to_s,
            "lead_power_w": t.lead_power_w,
            "follower_power_w": dict(t.follower_power_w),
        }
        for t in ride.turns
    ]
    plan = {
        "order": [names[i] for i in ride.plan.order],
        "turns": list(ride.plan.turns),
        "pull_off": ride.plan.pull_off,
    }
    return jsonable(
        {"riders": riders, "turns": turns, "plan": plan, "finish_rider": ride.finish_rider}
    )


def _segment_of(layout: TeamLayout, distance: np.ndarray) -> np.ndarray:
    inner = np.array(layout.edges[1:-1])
    return np.searchsorted(inner, np.asarray(distance) - SEGMENT_SHIFT_M, side="right")


def _rider_series(layout: TeamLayout, track, values: dict, pvec: np.ndarray) -> dict:
    """Every rider's force, power and limit at the samples of ``values``."""
    dist = values["distance_m"]
    # a Function called with n columns evaluates column by column: the same numbers as
    # .map(n), without building a mapped Function at each call (0.1-0.5 s for a team's)
    tracks = np.asarray(track(dist[None, :], pvec))
    out = team_quantities(layout)(
        values["speed_com_mps"][None, :], values["w_kj"], values["a"][None, :], tracks, pvec
    )
    force, power, p_limit, _, _, _ = (np.asarray(o) for o in out)
    present = tracks[2 + layout.riders : 2 + 2 * layout.riders]
    return {"force": force, "power": np.maximum(power, 0.0) * present, "limit": p_limit}


def _values(trajectories, *, linked: bool) -> dict[str, np.ndarray]:
    """:func:`pacing.optimal.optimum.join_phases`, every rider's W' [kJ] and the acceleration."""
    joined = join_phases(trajectories, linked=linked)
    parts = []
    for i, traj in enumerate(trajectories):
        start = 1 if linked and i else 0
        parts.append(traj.states[2:, start:])
    joined["w_kj"] = np.hstack(parts)
    joined["a"] = joined.pop("pedal_force_n")
    return joined


def _leader_ride(layout, plan, values, team_track, pvec, *, clip: bool) -> tuple:
    """The ride's series (the leader's power and W'), the riders' series, the leader index."""
    riders = _rider_series(layout, team_track, values, pvec)
    seg = _segment_of(layout, values["distance_m"])
    lines = plan.segment_lines()
    lead = np.array([lines[k][0] for k in seg])
    cols = np.arange(lead.size)
    ref = {**values, "pedal_force_n": riders["force"][lead, cols]}
    ref["w_prime_balance_j"] = values["w_kj"][lead, cols] * 1000.0
    series = ride_quantities(ref, build_model().track, pvec[: len(PARAMETER_NAMES)])
    series["power_limit_w"] = riders["limit"][lead, cols]
    if clip:  # the limits hold at the collocation points; between them a few W may pass
        series["power_w"] = np.minimum(series["power_w"], series["power_limit_w"])
        riders["power"] = np.minimum(riders["power"], riders["limit"])
    return series, riders, lead


def _mean(t: np.ndarray, p: np.ndarray, keep: np.ndarray) -> float:
    """Time-mean of ``p`` over the samples ``keep`` (a contiguous stretch)."""
    tt, pp = t[keep], p[keep]
    if tt.size < 2 or tt[-1] <= tt[0]:
        return float(pp.mean()) if pp.size else 0.0
    return float(np.trapezoid(pp, tt) / (tt[-1] - tt[0]))


@dataclass(frozen=True)
class _TeamSamples:
    """A team's ride of a plan at its samples: what its turns and riders' results are read from.

    :func:`team_pacing` builds one from the optimum's dense series, the simulation
    (:mod:`pacing.team.simulation`) from its time steps.
    """

    team: Team
    plan: TurnPlan
    edges: np.ndarray
    """The segments' edges in race distance [m]."""
    series: dict[str, np.ndarray]
    """The ride's series (``time_s`` and ``distance_m`` are read)."""
    power_w: np.ndarray
    """Each rider's crank power at the samples [W], one row a rider."""
    w_prime_kj: np.ndarray
    """Each rider's W' balance at the samples [kJ], one row a rider."""

    def turns(self) -> tuple[TeamTurn, ...]:
        """Each turn on the front, in ride order, with its riders' time-mean powers."""
        team, plan, edges = self.team, self.plan, self.edges
        t, s = self.series["time_s"], self.series["distance_m"]
        bounds = np.concatenate([[0], np.cumsum(plan.turns)])
        out = []
        for k, line in enumerate(plan.lines()):
            start, end = edges[bounds[k]], edges[bounds[k + 1]]
            keep = (s >= start - 1e-9) & (s <= end + 1e-9)
            power = {team.names[i]: _mean(t, self.power_w[i], keep) for i in line}
            lead = team.names[line[0]]
            out.append(
                TeamTurn(
                    rider=lead,
                    from_m=float(start),
                    to_m=float(end),
                    lead_power_w=power.pop(lead),
                    follower_power_w=power,
                    from_s=float(np.interp(start, s, t)),
                    to_s=float(np.interp(end, s, t)),
                )
            )
        return tuple(out)

    def riders(self) -> tuple[TeamRiderResult, ...]:
        """Each rider's ride, in the team's order: power, W' balance, empty, pull-off."""
        plan, s = self.plan, self.series["distance_m"]
        final_line = plan.lines()[-1]
        off_at = None
        if plan.pull_off is not None:
            off_at = float(self.edges[int(np.sum(plan.turns[: plan.pull_off + 1]))])
        out = []
        for i, member in enumerate(self.team.riders):
            w = self.w_prime_kj[i] * 1000.0
            empty = np.flatnonzero(w < EMPTY_FRACTION * member.rider.w_prime_j)
            finishes = i in final_line
            out.append(
                TeamRiderResult(
                    name=member.name,
                    power_w=self.power_w[i],
                    w_prime_balance_j=w,
                    w_prime_j=member.rider.w_prime_j,
                    w_prime_min_j=float(w.min()),
                    empty_at_m=float(s[empty[0]]) if empty.size else None,
                    finishes=finishes,
                    pulled_off_at_m=None if finishes else off_at,
                )
            )
        return tuple(out)


def team_pacing(
    tr, statement, layout: TeamLayout, plan: TurnPlan, raw: dict, stats: SolverStats
) -> TeamPacing:
    """The team's ride a solved transcription describes (warns if the solve failed).

    Parameters
    ----------
    tr : pacing.optimal.transcription.Transcription
        The NLP solved.
    statement : pacing.optimal.ocp.OptimalControlProblem
        The team statement (:func:`pacing.team.statement.team_pursuit`) for the plan solved.
    layout : TeamLayout
        Its parameter layout.
    plan : TurnPlan
        The plan solved.
    raw : dict
        IPOPT's solution (``x``, ``f``, multipliers) and the ``parameters`` vector.
    stats : SolverStats
        What IPOPT reported.
    """
    team, pvec = statement.problem.team, raw["parameters"]
    track = statement.track
    node_values = _values(tr.nodes(raw["x"], pvec), linked=True)
    nodes, _, _ = _leader_ride(layout, plan, node_values, track, pvec, clip=False)
    dense = _values(tr.dense(raw["x"], pvec, DENSE_POINTS), linked=False)
    series, riders, lead = _leader_ride(layout, plan, dense, track, pvec, clip=True)
    ridden = _TeamSamples(
        team, plan, np.array(layout.edges), series, riders["power"], dense["w_kj"]
    )
    return TeamPacing(
        **ride_fields(tr, statement, raw, stats, nodes, series),
        plan=plan,
        riders=ridden.riders(),
        turns=ridden.turns(),
        finish_rider=team.names[plan.timed_rider(team)],
        leader=lead,
    )
