"""The optimal ride: :class:`OptimalPacing`, a :class:`pacing.ride.Ride`, from a solved NLP.

The series are the model (:func:`pacing.model.dynamics.build_model`) evaluated at the states of the
collocation polynomials, :data:`DENSE_POINTS` per interval; ``nodes`` holds the same at the
knots and collocation points, where the NLP imposes its constraints.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from pacing.integrate import hermite_crossing
from pacing.model.dynamics import AUX_NAMES, PARAMETER_NAMES, build_model
from pacing.optimal.envelope import block_laps, block_splits, lap_changes, unrolled
from pacing.optimal.ocp import OptimalControlProblem
from pacing.optimal.transcription import PhaseTrajectory, Transcription
from pacing.ride import SERIES_NAMES, Ride, Split, jsonable, laps_from_splits
from pacing.slip import slip_check

__all__ = [
    "DENSE_POINTS",
    "SERIES_KEYS",
    "OptimalPacing",
    "SolverStats",
    "crossed_splits",
    "join_phases",
    "knot_pacing",
    "optimal_pacing",
    "ride_quantities",
]

DENSE_POINTS = 8
"""Points per interval of :attr:`OptimalPacing.series`."""

SERIES_KEYS = (*SERIES_NAMES, "pedal_force_n", "banking_deg")
"""The series of an :class:`OptimalPacing`, in order (:func:`ride_quantities`): those of every
ride (:data:`pacing.ride.SERIES_NAMES`), the pedal force and the banking. Its frame
(:meth:`~pacing.ride.Ride.to_dataframe`), ``pacing optimize --csv`` and the JSON ``series``
(:meth:`OptimalPacing.to_dict`) carry all of them, :meth:`OptimalPacing.series_table`."""

REST_SPEED_MPS = 1e-6
"""Below this speed [m/s] a sample of the optimum is at rest: the boundary conditions hold
the speed at the gun to about 1e-12 m/s, and the first sample after it moves at > 1e-2 m/s."""


@dataclass(frozen=True)
class SolverStats:
    """What IPOPT reported and how long it took."""

    status: str
    success: bool
    iterations: int
    build_s: float
    solve_s: float
    objective: float
    compiled: bool = False
    """Whether IPOPT evaluated the NLP through compiled code (:mod:`pacing.optimal.nlp_cache`)."""

    @property
    def wall_s(self) -> float:
        """Build plus solve wall time [s]."""
        return self.build_s + self.solve_s


@dataclass(frozen=True, eq=False, kw_only=True)
class OptimalPacing(Ride):
    """The optimal ride: a :class:`pacing.ride.Ride` with the solver's statistics.

    ``series`` holds every quantity from the gun to the line (:data:`pacing.ride.SERIES_NAMES`
    and ``pedal_force_n``, ``banking_deg``): the states' collocation polynomials evaluated at
    :data:`DENSE_POINTS` points per interval, the pedal force interpolated through its
    collocation values, then the model at those states. ``nodes`` holds the same at the
    knots and collocation points, where the NLP imposes its constraints.
    """

    solver: SolverStats
    finish_time_s: float
    """Time at which the wheels cross the finish [s]: an optimum always finishes (the end
    of its last phase)."""
    finish_distance_m: float
    """Race distance at the finish [m]: the event's distance for a race over a distance, the
    distance covered for a time-limited event (the end of the statement's last phase)."""
    start_phase_m: float = 0.0
    """Length of the time-domain start phase [m] (0 for a flying start)."""
    timed_from_m: float = 0.0
    """Race distance where the timing starts [m]: 0, or the end of a flying start's run-up."""
    timed_from_s: float = 0.0
    """Time at which the ride crosses :attr:`timed_from_m` [s]."""
    nodes: Mapping[str, np.ndarray] = field(default_factory=dict, repr=False)
    """The same quantities as ``series`` at the mesh knots and collocation points only:
    the values the NLP itself holds, where its constraints are imposed."""
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False)
    """IPOPT's solution (``x``, ``f``, ``g``, ``lam_x``, ``lam_g``, ``lam_p``) and the
    ``parameters`` vector it was solved for."""
    kind = "optimum"
    """What :class:`~pacing.ride.Ride` calls this kind of ride (plot titles, the report)."""

    @property
    def success(self) -> bool:
        """True if IPOPT converged."""
        return self.solver.success

    @property
    def timed_s(self) -> float:
        """The event's result [s]: from the gun, or from the line after a run-up, to the end."""
        return self.finish_time_s - self.timed_from_s

    def summary(self) -> dict[str, Any]:
        """Headline figures: :meth:`Ride.summary`'s and those a coach asks for first.

        ``mean_speed_kmh``, the start's ``peak_power_w`` with its ``peak_time_s`` and
        ``peak_cadence_rpm``, ``limit_binding_s`` (how long from the gun power stays on the
        pedalling limit, to 0.1 %), ``w_prime_final_j`` and ``w_prime_empty_from_m`` (where
        less than 1 % of W' is left; None if never), and the event's result: ``timed_s``
        from ``timed_from_m`` (0, or a run-up's end) with its ``timed_mean_power_w`` and
        ``timed_mean_speed_kmh``.
        """
        s = self.series
        t, p = s["time_s"], s["power_w"]
        peak = int(np.argmax(p))
        # On the limit: judged where the NLP imposes it, at the collocation points.
        n = self.nodes
        at_limit = n["power_w"] >= 0.999 * n["power_limit_w"]
        at_limit[0] = True
        off = np.flatnonzero(~at_limit)
        w = s["w_prime_balance_j"]
        empty = np.flatnonzero(w < 0.01 * self.problem.rider.w_prime_j)
        return {
            **super().summary(),
            "mean_power_w": float(np.trapezoid(p, t) / self.finish_time_s),
            "finish_distance_m": self.finish_distance_m,
            "timed_s": self.timed_s,
            "timed_from_m": self.timed_from_m,
            "timed_mean_power_w": _mean_after(t, p, self.timed_from_s),
            "timed_mean_speed_kmh": (self.finish_distance_m - self.timed_from_m)
            / self.timed_s
            * 3.6,
            "mean_speed_kmh": self.finish_distance_m / self.finish_time_s * 3.6,
            "peak_power_w": float(p[peak]),
            "peak_time_s": float(t[peak]),
            "peak_cadence_rpm": float(s["cadence_rpm"][peak]),
            "limit_binding_s": float(n["time_s"][off[0]] if off.size else t[-1]),
            "w_prime_final_j": float(w[-1]),
            "w_prime_empty_from_m": float(s["distance_m"][empty[0]]) if empty.size else None,
        }

    def power_against_time(self) -> tuple[np.ndarray, np.ndarray]:
        """Optimal power [W] against time [s], densely sampled, for replay in a simulator.

        Within each interval the states are the collocation polynomials, sampled at
        :data:`DENSE_POINTS` points per interval, and the pedal force is the polynomial
        through its collocation values and the previous interval's last one.

        At rest (a standing start's gun, speed below :data:`REST_SPEED_MPS`) the power
        ``P = F v`` is 0 whatever the pedal force: it says nothing of the force the optimum
        applies there. A simulator reads a power command at rest as a force: any ``P > 0``
        is more than the pedalling limit (0 W at 0 rpm), so the limit's force, and ``P = 0``
        no force (:attr:`pacing.model.dynamics.Model.pedal_force`). Which of the two a replay got
        would hang on the sign of a round-off speed of 1e-37 m/s. So the samples at rest
        take the power of the first sample that moves, held back to their time: the replay
        then starts on the pedalling limit, as the optimum does (its pedal force at the gun
        is the limit's, which no power at rest can state otherwise). Where the optimum
        moves, its power is unchanged.
        """
        t, p = self.series["time_s"], np.array(self.series["power_w"], dtype=float)
        moving = np.flatnonzero(np.abs(self.series["speed_com_mps"]) >= REST_SPEED_MPS)
        if moving.size and moving[0] > 0:
            p[: moving[0]] = p[moving[0]]
        return t, p

    def series_table(self) -> dict[str, np.ndarray]:
        """Every series, in order (:data:`SERIES_KEYS`): what the frame, the CSV and the JSON hold.

        ``power_w`` is the plan to ride, :meth:`power_against_time`'s (at the gun, the first
        moving sample's power), so that the written plan replays as the optimum does.
        """
        table = dict(self.series)
        table["power_w"] = self.power_against_time()[1]
        return table

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready data: :meth:`Ride.to_dict`'s, its ``summary`` and the ``solver``.

        The keys of :meth:`summary` (so ``finish_time_s``), ``splits``, ``half_lap_splits``,
        ``schedule`` and ``series`` (:meth:`series_table`) as for every ride, plus
        ``summary`` (the same headline figures as one entry) and ``solver`` (IPOPT's status,
        iterations and wall times).
        """
        s = self.solver
        document = self.document(self.series_table())
        document["summary"] = jsonable(self.summary())
        document["solver"] = jsonable(
            {
                "status": s.status,
                "success": s.success,
                "iterations": s.iterations,
                "wall_s": s.wall_s,
                "build_s": s.build_s,
                "solve_s": s.solve_s,
            }
        )
        return document

    def file_comments(self) -> tuple[str, ...]:
        """:meth:`Ride.file_comments` and the solver's status."""
        s = self.solver
        return (
            *super().file_comments(),
            f"IPOPT {s.status} after {s.iterations} iterations "
            f"(build {s.build_s:.2f} s, solve {s.solve_s:.2f} s)",
        )


def join_phases(trajectories: list[PhaseTrajectory], *, linked: bool) -> dict[str, np.ndarray]:
    """The phases' ride values and pedal force end to end, as one set of series.

    Parameters
    ----------
    trajectories : list of PhaseTrajectory
        Each phase's states and control at its points, in ride order
        (:meth:`pacing.optimal.transcription.Transcription.nodes` or ``dense``).
    linked : bool
        Drop each later phase's first point (it repeats the previous phase's last).

    Returns
    -------
    dict of str to numpy.ndarray
        Each phase's :meth:`pacing.optimal.ocp.Phase.ride_values` (``time_s``,
        ``distance_m``, ``speed_com_mps``, ``w_prime_balance_j``) and ``pedal_force_n`` [N],
        concatenated.
    """
    parts = []
    for i, traj in enumerate(trajectories):
        values = traj.phase.ride_values(traj.sigma, traj.states)
        values["pedal_force_n"] = np.asarray(traj.control, dtype=float)
        start = 1 if linked and i else 0
        parts.append({k: np.asarray(v)[start:] for k, v in values.items()})
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def ride_quantities(
    values: dict[str, np.ndarray], track: ca.Function, pvec: np.ndarray, *, clip: bool = False
) -> dict[str, np.ndarray]:
    """Every reported quantity along the ride, from the model at the given states.

    Parameters
    ----------
    values : dict of str to numpy.ndarray
        ``time_s``, ``distance_m``, ``speed_com_mps``, ``w_prime_balance_j`` and
        ``pedal_force_n`` at the samples (:func:`join_phases`).
    track : casadi.Function
        The track at a distance (:attr:`pacing.model.dynamics.Model.track`).
    pvec : numpy.ndarray
        The model's parameter values (:data:`pacing.model.dynamics.PARAMETER_NAMES`), which
        a statement's own may follow (the track takes them all, the model its own).
    clip : bool
        Hold the force to the pedalling limit, which the NLP imposes at the collocation
        points only (between them an interpolated force can pass it by a few W).

    Returns
    -------
    dict of str to numpy.ndarray
        The series of :data:`pacing.ride.SERIES_NAMES`, ``pedal_force_n`` and
        ``banking_deg``.
    """
    force = values["pedal_force_n"]
    # On the line, at rest, the NLP's distance and speed are 0 to round-off (-6e-37 m and
    # -7e-38 m/s seen, the hour's -7e-13 m); a ride's distances and speeds, and the cadence
    # from them, are never negative (a file of them must read back).
    dist = np.maximum(values["distance_m"], 0.0)
    speed = np.maximum(values["speed_com_mps"], 0.0)
    # called with a column a sample: the numbers of .map(n), 2-4x quicker than building it
    tracks = np.asarray(track(dist[None, :], pvec))
    xs = np.vstack([speed, values["w_prime_balance_j"]])
    model = np.asarray(pvec).ravel()[: len(PARAMETER_NAMES)]  # a statement's own follow
    _, vw, aux = build_model().dynamics(xs, force[None, :], tracks, model)
    aux = np.asarray(aux)

    def named(name):
        return aux[AUX_NAMES.index(name)]

    if clip:
        force = np.minimum(force, named("force_limit_n"))
    return {
        "time_s": values["time_s"],
        "distance_m": dist,
        "power_w": np.maximum(force * speed, 0.0),
        "power_limit_w": named("power_limit_w"),
        "speed_com_mps": speed,
        "speed_wheel_mps": np.asarray(vw).ravel(),
        "cadence_rpm": named("cadence_rpm"),
        "lean_deg": 90 - np.degrees(named("alpha_rad")),
        "camber_deg": named("camber_deg"),
        "drag_force_n": named("drag_n"),
        "rolling_force_n": named("rolling_n"),
        "slip_ratio": named("slip_ratio"),
        "w_prime_balance_j": values["w_prime_balance_j"],
        "pedal_force_n": force,
        "banking_deg": np.degrees(tracks[1]),
    }


def _splits(tr: Transcription, statement: OptimalControlProblem, x, pvec, series) -> tuple:
    """The half-lap and lap splits from the statement's splits phase on.

    A distance-domain phase has a knot on every half-lap mark: its splits are those knots'
    times (mesh values). A time-domain phase's are where the dense ``series`` crosses the
    marks within the distances it covers.
    """
    names = [pm.phase.name for pm in tr.phases]
    parts, nodes = tr.unpack(x), tr.nodes(x, pvec)
    lap = statement.problem.velodrome.lap_length_m
    laps = block_laps(statement, nodes, lap_changes(statement, tr, x))
    out: list[Split] = []
    for pm, traj in list(zip(tr.phases, nodes, strict=True))[names.index(statement.splits_phase) :]:
        if pm.mesh is None:
            values = pm.phase.ride_values(traj.sigma, traj.states)["distance_m"]
            low, high = float(values[0]), float(values[-1])
            out += [sp for sp in crossed_splits(series, lap) if low < sp.distance_m <= high]
            continue
        knots = tr.knots(pm, pvec)
        marks = list(zip(pm.mesh.lap_marks, pm.mesh.lap_flags, strict=True))
        if pm.phase.name not in laps:
            times = pm.phase.ride_values(knots, parts[f"{pm.phase.name}.X"])["time_s"]
            out += [Split(float(knots[i]), float(times[i]), flag) for i, flag in marks]
            continue
        out += block_splits(laps[pm.phase.name], traj, knots, marks, lap)
    return tuple(out)


def crossed_splits(series: dict[str, np.ndarray], lap_length_m: float) -> tuple[Split, ...]:
    """Every half-lap mark the ride crosses, at the crossing of its dense series.

    Between two samples the distance is the cubic Hermite interpolant in time with the
    wheel speed as its slope (``ds/dt = v_wheel``), as in the simulator's crossings.

    Parameters
    ----------
    series : dict of str to numpy.ndarray
        ``time_s`` [s], ``distance_m`` [m] (increasing) and ``speed_wheel_mps`` [m/s].
    lap_length_m : float
        The lap's length [m]; the marks are its multiples of a half.

    Returns
    -------
    tuple of Split
        One per mark after the first sample and up to the last, lap marks flagged.
    """
    t, s, vw = series["time_s"], series["distance_m"], series["speed_wheel_mps"]
    half = lap_length_m / 2
    count = int(np.floor(s[-1] / half + 1e-9))
    marks = half * np.arange(1, count + 1)
    marks = marks[marks > s[0]]
    if marks.size == 0:
        return ()
    k = np.clip(np.searchsorted(s, marks, side="left") - 1, 0, s.size - 2)
    h = t[k + 1] - t[k]
    tau = hermite_crossing(marks, h, s[k], s[k + 1], vw[k], vw[k + 1])
    times = t[k] + tau * h
    return tuple(
        Split(float(m), float(ts), round(m / half) % 2 == 0)
        for m, ts in zip(marks, times, strict=True)
    )


def _mean_after(t: np.ndarray, p: np.ndarray, start_s: float) -> float:
    """Time-mean of ``p`` [W] from ``start_s`` [s] to the end of ``t``."""
    keep = t >= start_s
    tt, pp = (
        np.concatenate([[start_s], t[keep]]),
        np.concatenate([[np.interp(start_s, t, p)], p[keep]]),
    )
    return float(np.trapezoid(pp, tt) / (tt[-1] - tt[0]))


def _time_at(nodes: Mapping[str, np.ndarray], distance_m: float) -> float:
    """Time [s] at which the ride reaches ``distance_m`` (a phase's knot: exact); 0 at 0."""
    if distance_m <= 0:
        return 0.0
    return float(np.interp(distance_m, nodes["distance_m"], nodes["time_s"]))


def optimal_pacing(
    tr: Transcription, statement: OptimalControlProblem, raw: dict, stats: SolverStats
) -> OptimalPacing:
    """The ride a solved transcription describes (warns if the solve failed or tyres slip).

    The finish is the end of the statement's last phase: its time and the distance covered
    (the event's distance for a race over a distance).

    Parameters
    ----------
    tr : Transcription
        The NLP solved.
    statement : OptimalControlProblem
        The statement for the problem solved (its parameters, track and phases).
    raw : dict
        IPOPT's solution (``x``, ``f``, multipliers) and the ``parameters`` vector.
    stats : SolverStats
        What IPOPT reported.
    """
    pvec = raw["parameters"]
    nodes = ride_quantities(ride_nodes(tr, statement, raw), statement.track, pvec)
    changes = lap_changes(statement, tr, raw["x"])
    dense = join_phases(
        unrolled(statement, tr.dense(raw["x"], pvec, DENSE_POINTS), changes), linked=False
    )
    series = ride_quantities(dense, statement.track, pvec, clip=True)
    return OptimalPacing(**ride_fields(tr, statement, raw, stats, nodes, series))


def ride_nodes(tr: Transcription, statement: OptimalControlProblem, raw: dict) -> dict:
    """:func:`join_phases` of a solve's nodes, a block of laps as its laps (``unrolled``)."""
    nodes = tr.nodes(raw["x"], raw["parameters"])
    changes = lap_changes(statement, tr, raw["x"])
    return join_phases(unrolled(statement, nodes, changes), linked=True)


def knot_pacing(
    tr: Transcription, statement: OptimalControlProblem, raw: dict, stats: SolverStats
) -> OptimalPacing:
    """The ride of a solve at its knots alone: the finish and ``nodes``, no splits or laps.

    Its ``series`` are the ``nodes``, not the collocation polynomials; nothing warns. What a
    sweep needs of each of many solves: 57 of 146 ms of CPU a warm-started scenario go to
    :func:`optimal_pacing`'s dense series, splits and laps (benchmarks/README.md).
    """
    pvec = raw["parameters"]
    nodes = ride_quantities(ride_nodes(tr, statement, raw), statement.track, pvec)
    return OptimalPacing(
        problem=statement.problem,
        finish_time_s=float(nodes["time_s"][-1]),
        splits=(),
        laps=(),
        series=nodes,
        warnings=() if stats.success else (f"solver did not converge: {stats.status}",),
        solver=stats,
        finish_distance_m=float(nodes["distance_m"][-1]),
        start_phase_m=statement.start_phase_m,
        timed_from_m=statement.timed_from_m,
        timed_from_s=_time_at(nodes, statement.timed_from_m),
        nodes=nodes,
        raw=raw,
    )


def ride_fields(
    tr: Transcription,
    statement: OptimalControlProblem,
    raw: dict,
    stats: SolverStats,
    nodes: dict,
    series: dict,
) -> dict:
    """The fields of an :class:`OptimalPacing` from a solve's node values and dense series.

    Splits, laps (with the work done), the finish, the timed start and the warnings (a solve
    that did not converge, tyres that slip), each warned once. Shared by every optimal ride
    (a team's, :func:`pacing.team.result.team_pacing`, adds its own fields to them).
    """
    problem, pvec = statement.problem, raw["parameters"]
    splits = _splits(tr, statement, raw["x"], pvec, series)
    finish, finish_m = float(nodes["time_s"][-1]), float(nodes["distance_m"][-1])
    found = [] if stats.success else [f"solver did not converge: {stats.status}"]
    friction = problem.bike.lateral_friction
    _, slip_warning = slip_check(nodes["distance_m"], nodes["slip_ratio"], friction)
    found.extend(slip_warning)
    if not stats.success:
        warnings.warn(
            f"optimisation failed ({stats.status}); the result is the last iterate",
            RuntimeWarning,
            stacklevel=4,
        )
    for message in slip_warning:
        warnings.warn(message, RuntimeWarning, stacklevel=4)
    t, p = series["time_s"], series["power_w"]
    work = np.concatenate([[0.0], np.cumsum(np.diff(t) * (p[1:] + p[:-1]) / 2)])
    return {
        "problem": problem,
        "finish_time_s": finish,
        "splits": splits,
        "laps": laps_from_splits(splits, t, work, finish=(finish_m, finish)),
        "series": series,
        "warnings": tuple(found),
        "solver": stats,
        "finish_distance_m": finish_m,
        "start_phase_m": statement.start_phase_m,
        "timed_from_m": statement.timed_from_m,
        "timed_from_s": _time_at(nodes, statement.timed_from_m),
        "nodes": nodes,
        "raw": raw,
    }
