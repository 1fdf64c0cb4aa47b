"""Optimal pacing: an event's optimal-control statement, transcribed and solved with IPOPT.

The event is stated in :mod:`pacing.ocp` (:func:`pacing.ocp.pursuit`: a time-domain start
from rest, then the race in distance), transcribed by direct collocation
(:class:`pacing.collocation.Transcription` on the mesh a :class:`Collocation` describes) and
solved by IPOPT (:class:`IpoptSettings`). The result is an :class:`OptimalPacing`, a
:class:`pacing.ride.Ride` like a simulated ride.
"""

from __future__ import annotations

import signal
import threading
import time
import warnings
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Literal

import casadi as ca
import numpy as np

from pacing.collocation import Collocation, PhaseTrajectory, Transcription, check_number
from pacing.model import AUX_NAMES, build_model
from pacing.ocp import (
    W_SCALE,
    OptimalControlProblem,
    default_start_phase_m,
    pursuit,
    start_phase_length,
)
from pacing.problem import Problem
from pacing.ride import Ride, Split, jsonable, laps_from_splits, slip_intervals, slip_message

__all__ = [
    "DENSE_POINTS",
    "SERIES_KEYS",
    "W_SCALE",
    "Collocation",
    "IpoptSettings",
    "OptimalPacing",
    "PacingOptimizer",
    "SolverStats",
    "default_start_phase_m",
    "optimize",
]

EXPAND = False
"""Keep the NLP as an MX graph of mapped SX interval functions: 10x faster to build than
expanding it to one SX graph, for a solve about 3x slower per iteration (benchmarks/)."""
MU_STRATEGY = "monotone"
"""IPOPT's barrier-parameter update: "monotone" converged in 30-40 iterations on every mesh
tried, where "adaptive" sometimes wandered for hundreds."""
WARM_START_OPTIONS = {
    "warm_start_init_point": "yes",
    "mu_init": 1e-6,
    "warm_start_bound_push": 1e-9,
    "warm_start_bound_frac": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_slack_bound_frac": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
}
"""IPOPT options for a re-solve from the previous primal-dual solution."""

DENSE_POINTS = 8
"""Points per interval of :attr:`OptimalPacing.series`."""

SERIES_KEYS = (
    "distance_m",
    "time_s",
    "power_w",
    "speed_com_mps",
    "speed_wheel_mps",
    "lean_deg",
    "w_prime_balance_j",
    "cadence_rpm",
    "power_limit_w",
)
"""Series written by :meth:`OptimalPacing.to_dict` and ``pacing optimize --csv``."""

INTERRUPTED = ("NonIpopt_Exception_Thrown", "User_Requested_Stop")
"""IPOPT's statuses after CasADi caught a KeyboardInterrupt."""


@dataclass(frozen=True)
class IpoptSettings:
    """How IPOPT solves the NLP (the discretisation is :class:`Collocation`'s).

    Parameters
    ----------
    tolerance : float
        Convergence tolerance (``tol``).
    max_iterations : int
        Iteration limit (``max_iter``).
    mu_strategy : {"monotone", "adaptive"}
        Barrier-parameter update (:data:`MU_STRATEGY`).
    expand : bool
        Expand the NLP to one SX graph before solving (:data:`EXPAND`).
    verbose : bool
        Print IPOPT's iterations.
    """

    tolerance: float = 1e-8
    max_iterations: int = 1000
    mu_strategy: Literal["monotone", "adaptive"] = MU_STRATEGY
    expand: bool = EXPAND
    verbose: bool = False

    def __post_init__(self):
        check_number("ipopt.tolerance", self.tolerance, 1e-14, 1e-2)
        iterations = self.max_iterations
        if not isinstance(iterations, int) or isinstance(iterations, bool):
            iterations = None
        if iterations is None or not 1 <= iterations <= 100000:
            raise ValueError(
                f"ipopt.max_iterations must be in [1, 100000], got {self.max_iterations!r}"
            )
        if self.mu_strategy not in ("monotone", "adaptive"):
            raise ValueError(
                f"ipopt.mu_strategy must be 'monotone' or 'adaptive', got {self.mu_strategy!r}"
            )

    def options(self, *, warm: bool = False) -> dict[str, Any]:
        """Options for :func:`casadi.nlpsol`; ``warm`` adds :data:`WARM_START_OPTIONS`."""
        ipopt = {
            "tol": self.tolerance,
            "max_iter": self.max_iterations,
            "print_level": 5 if self.verbose else 0,
            "sb": "yes",
            "mu_strategy": self.mu_strategy,
        }
        if warm:
            ipopt.update(WARM_START_OPTIONS)
        return {"expand": self.expand, "print_time": False, "ipopt": ipopt}


@dataclass(frozen=True)
class SolverStats:
    """What IPOPT reported and how long it took."""

    status: str
    success: bool
    iterations: int
    build_s: float
    solve_s: float
    objective: float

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
    start_phase_m: float = 0.0
    """Length of the time-domain start phase [m] (0 for a flying start)."""
    nodes: Mapping[str, np.ndarray] = field(default_factory=dict, repr=False)
    """The same quantities as ``series`` at the mesh knots and collocation points only:
    the values the NLP itself holds, where its constraints are imposed."""
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False)
    """IPOPT's solution (``x``, ``f``, ``g``, ``lam_x``, ``lam_g``, ``lam_p``) and the
    ``parameters`` vector it was solved for."""

    @property
    def success(self) -> bool:
        """True if IPOPT converged."""
        return self.solver.success

    def summary(self) -> dict[str, Any]:
        """Headline figures: :meth:`Ride.summary`'s and those a coach asks for first.

        ``mean_speed_kmh``, the start's ``peak_power_w`` with its ``peak_time_s`` and
        ``peak_cadence_rpm``, ``limit_binding_s`` (how long from the gun power stays on the
        pedalling limit, to 0.1 %), ``w_prime_final_j`` and ``w_prime_empty_from_m`` (where
        less than 1 % of W' is left; None if never).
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
            "mean_speed_kmh": self.problem.event.distance_m / self.finish_time_s * 3.6,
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
        """
        return self.series["time_s"], self.series["power_w"]

    def series_table(self) -> dict[str, np.ndarray]:
        """The series :meth:`to_dict` and ``pacing optimize --csv`` write (:data:`SERIES_KEYS`)."""
        return {k: self.series[k] for k in SERIES_KEYS}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: finish time, lap splits, series and solver status."""
        s = self.solver
        return jsonable(
            {
                "problem": self.problem.name,
                "finish_time_s": self.finish_time_s,
                "summary": self.summary(),
                "splits": [
                    {"distance_m": x.distance_m, "time_s": x.time_s} for x in self.lap_splits
                ],
                "half_lap_splits": [
                    {"distance_m": x.distance_m, "time_s": x.time_s} for x in self.splits
                ],
                "schedule": self.lap_table(),
                "series": self.series_table(),
                "solver": {
                    "status": s.status,
                    "success": s.success,
                    "iterations": s.iterations,
                    "wall_s": s.wall_s,
                    "build_s": s.build_s,
                    "solve_s": s.solve_s,
                },
                "warnings": list(self.warnings),
            }
        )


# --------------------------------------------------------------------------------------------
# Arguments and interrupts


def _check_problem(problem: object, where: str) -> Problem:
    """``problem`` if it is a :class:`Problem`, else a TypeError saying how to get one."""
    if not isinstance(problem, Problem):
        raise TypeError(
            f"{where}: problem must be a pacing.problem.Problem (load one with "
            f"pacing.io.problems.load_problem('default')), got {type(problem).__name__} "
            f"{problem!r:.60}"
        )
    return problem


def _check_type(value: object, kind: type, name: str, where: str) -> None:
    if value is not None and not isinstance(value, kind):
        raise TypeError(
            f"{where}: {name} must be a {kind.__module__}.{kind.__name__} or None, got "
            f"{type(value).__name__} {value!r:.60}"
        )


@contextmanager
def _interrupts() -> Iterator[list[int]]:
    """Record a Ctrl-C (SIGINT) during a solve, and still let CasADi stop for it.

    CasADi turns the KeyboardInterrupt it sees into an IPOPT status
    (:data:`INTERRUPTED`), so the caller could not tell it from a failed solve. In the main
    thread, while the block runs, SIGINT is recorded in the yielded list and then raised as
    KeyboardInterrupt (which makes CasADi stop iterating); the previous handler is restored
    afterwards. Elsewhere (signals reach the main thread only) nothing changes.
    """
    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return
    previous = signal.getsignal(signal.SIGINT)
    if previous in (signal.SIG_IGN, None):
        yield received
        return

    def record(signum, frame):
        received.append(signum)
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, record)
    try:
        yield received
    finally:
        signal.signal(signal.SIGINT, previous)


def _run(solver: ca.Function, args: dict[str, Any]) -> dict[str, Any]:
    """Call ``solver``; raise KeyboardInterrupt if Ctrl-C stopped it."""
    with _interrupts() as received:
        sol = solver(**args)
    if received:
        status = str(solver.stats().get("return_status", "unknown"))
        raise KeyboardInterrupt(f"optimisation interrupted ({status})")
    return sol


# --------------------------------------------------------------------------------------------
# The optimiser


class PacingOptimizer:
    """A built NLP for one race structure, solvable for any parameter values.

    Building (statement, transcription, IPOPT set-up) is done once; :meth:`solve` can then be
    called for problems that differ in any model parameter (mass, CdA, air, CP, W', gear,
    geometry), warm-started from the previous solution. A different event distance or lap
    length needs a new optimiser.
    """

    def __init__(
        self,
        problem: Problem,
        method: Collocation | None = None,
        *,
        solver: IpoptSettings | None = None,
        verbose: bool = False,
        track: ca.Function | None = None,
    ):
        """Build the NLP.

        Parameters
        ----------
        problem : Problem
            The race to optimise; its event and lap length fix the mesh.
        method : Collocation, optional
            Discretisation (default ``Collocation()``).
        solver : IpoptSettings, optional
            IPOPT's settings (default ``IpoptSettings()``).
        verbose : bool
            Print IPOPT's iterations (the same as ``IpoptSettings(verbose=True)``).
        track : casadi.Function, optional
            ``(s, p) -> [kappa, beta]`` replacing the velodrome's curvature and banking, for
            studies on another course (a straight, say); the mesh still follows the
            velodrome's regions.
        """
        _check_problem(problem, "PacingOptimizer")
        _check_type(method, Collocation, "method", "PacingOptimizer")
        _check_type(solver, IpoptSettings, "solver", "PacingOptimizer")
        t0 = time.perf_counter()
        self.method = method or Collocation()
        settings = solver or IpoptSettings()
        self.settings = (
            IpoptSettings(**{**settings.__dict__, "verbose": True}) if verbose else settings
        )
        self.track = track
        self.template = problem
        self.standing = problem.event.standing_start
        self.start_m = start_phase_length(problem, self.method.start_phase_m)
        self.fatigue = problem.rider.power_limit_falls_with_w_prime
        self.statement = self.state(problem)
        self.transcription = Transcription(self.statement, self.method)
        nlp = self.transcription.nlp
        self.solver = ca.nlpsol("pacing", "ipopt", nlp, self.settings.options())
        self._warm_solver = ca.nlpsol("pacing_warm", "ipopt", nlp, self.settings.options(warm=True))
        self.lbg, self.ubg = self.transcription.lbg, self.transcription.ubg
        self._previous: dict[str, np.ndarray] | None = None
        self.build_s = time.perf_counter() - t0

    @property
    def n1(self) -> int:
        """Intervals of the start phase (0 for a flying start)."""
        return self.transcription.intervals.get("start", 0)

    @property
    def n2(self) -> int:
        """Intervals of the race phase."""
        return self.transcription.intervals["race"]

    def state(self, problem: Problem) -> OptimalControlProblem:
        """The optimal-control statement this optimiser solves, for ``problem``."""
        return pursuit(problem, self.start_m, smoothing=self.method.smoothing, track=self.track)

    def check_compatible(self, problem: Problem) -> None:
        """Raise ValueError if ``problem`` needs a different mesh than this optimiser's."""
        t, p = self.template, problem
        same = (
            t.event == p.event
            and t.velodrome.lap_length_m == p.velodrome.lap_length_m
            and t.rider.power_limit_falls_with_w_prime == p.rider.power_limit_falls_with_w_prime
        )
        if not same:
            raise ValueError(
                "this optimiser was built for another event, lap length or power-limit model; "
                "build a new PacingOptimizer"
            )
        if p.event.standing_start and self.start_m >= p.velodrome.straight_length_m / 2:
            raise ValueError(
                f"the start phase ({self.start_m:g} m) no longer lies on the home straight "
                f"({p.velodrome.straight_length_m / 2:.2f} m); build a new PacingOptimizer"
            )

    def solve(self, problem: Problem | None = None, *, warm_start: bool = True) -> OptimalPacing:
        """Solve for ``problem`` (default: the one built for), warm-started if possible.

        Raises
        ------
        KeyboardInterrupt
            If Ctrl-C stopped IPOPT (CasADi alone would report a failed solve).
        """
        problem = self.template if problem is None else _check_problem(problem, "solve")
        self.check_compatible(problem)
        statement = self.state(problem)
        pvec = statement.parameters
        lbx, ubx = self.transcription.bounds(statement)
        args = {"p": pvec, "lbx": lbx, "ubx": ubx, "lbg": self.lbg, "ubg": self.ubg}
        solver = self.solver
        if warm_start and self._previous is not None:
            solver = self._warm_solver
            args["x0"] = np.clip(self._previous["x"], lbx, ubx)
            args["lam_x0"] = self._previous["lam_x"]
            args["lam_g0"] = self._previous["lam_g"]
        else:
            args["x0"] = np.clip(self.transcription.initial_guess(statement), lbx, ubx)
        t0 = time.perf_counter()
        sol = _run(solver, args)
        solve_s = time.perf_counter() - t0
        stats = solver.stats()
        raw = {k: np.asarray(v).ravel() for k, v in sol.items()}
        solver_stats = SolverStats(
            status=str(stats.get("return_status", "unknown")),
            success=bool(stats.get("success", False)),
            iterations=int(stats.get("iter_count", -1)),
            build_s=self.build_s,
            solve_s=solve_s,
            objective=float(raw["f"][0]),
        )
        if solver_stats.success:
            self._previous = raw
        return _result(self, statement, {**raw, "parameters": pvec}, solver_stats)


# --------------------------------------------------------------------------------------------
# The result


def _join(trajectories: list[PhaseTrajectory], *, linked: bool) -> dict[str, np.ndarray]:
    """The phases' ride values and pedal force end to end.

    With ``linked`` each later phase's first point (the previous phase's last) is dropped.
    """
    parts = []
    for i, traj in enumerate(trajectories):
        values = traj.phase.ride_values(traj.sigma, traj.states)
        values["pedal_force_n"] = np.asarray(traj.control, dtype=float)
        start = 1 if linked and i else 0
        parts.append({k: np.asarray(v)[start:] for k, v in values.items()})
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def _quantities(
    values: dict[str, np.ndarray], track: ca.Function, pvec: np.ndarray, *, clip: bool = False
) -> dict[str, np.ndarray]:
    """Every reported quantity along the ride, from the model at the given states.

    With ``clip`` the force is held to the pedalling limit, which the NLP imposes at the
    collocation points only (between them an interpolated force can pass it by a few W).
    """
    dist, speed, force = values["distance_m"], values["speed_com_mps"], values["pedal_force_n"]
    tracks = np.asarray(track.map(dist.size)(dist[None, :], pvec))
    xs = np.vstack([speed, values["w_prime_balance_j"]])
    _, vw, aux = build_model().dynamics.map(dist.size)(xs, force[None, :], tracks, pvec)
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


def _splits(opt: PacingOptimizer, statement: OptimalControlProblem, x, pvec) -> tuple:
    """The half-lap and lap splits: knots of the splits phase, so mesh values."""
    tr = opt.transcription
    pm = next(pm for pm in tr.phases if pm.phase.name == statement.splits_phase)
    traj = next(t for t in tr.nodes(x, pvec) if t.phase.name == pm.phase.name)
    knots = tr.knots(pm, pvec)
    times = traj.phase.ride_values(knots, tr.unpack(x)[f"{pm.phase.name}.X"])["time_s"]
    return tuple(
        Split(float(knots[i]), float(times[i]), flag)
        for i, flag in zip(pm.mesh.lap_marks, pm.mesh.lap_flags, strict=True)
    )


def _result(opt: PacingOptimizer, statement, raw: dict, stats: SolverStats) -> OptimalPacing:
    problem, pvec, tr = statement.problem, raw["parameters"], opt.transcription
    nodes = _quantities(_join(tr.nodes(raw["x"], pvec), linked=True), statement.track, pvec)
    dense = _join(tr.dense(raw["x"], pvec, DENSE_POINTS), linked=False)
    series = _quantities(dense, statement.track, pvec, clip=True)
    splits = _splits(opt, statement, raw["x"], pvec)
    finish = float(nodes["time_s"][-1])
    found = []
    if not stats.success:
        found.append(f"solver did not converge: {stats.status}")
        warnings.warn(
            f"optimisation failed ({stats.status}); the result is the last iterate",
            RuntimeWarning,
            stacklevel=3,
        )
    friction = problem.bike.lateral_friction
    slip = slip_intervals(nodes["distance_m"], nodes["slip_ratio"], friction)
    if slip:
        found.append(slip_message(slip, friction))
        warnings.warn(found[-1], RuntimeWarning, stacklevel=3)
    t, p = series["time_s"], series["power_w"]
    work = np.concatenate([[0.0], np.cumsum(np.diff(t) * (p[1:] + p[:-1]) / 2)])
    return OptimalPacing(
        problem=problem,
        finish_time_s=finish,
        splits=splits,
        laps=laps_from_splits(splits, t, work, finish=(problem.event.distance_m, finish)),
        series=series,
        warnings=tuple(found),
        solver=stats,
        start_phase_m=opt.start_m if opt.standing else 0.0,
        nodes=nodes,
        raw=raw,
    )


def optimize(
    problem: Problem,
    method: Collocation | None = None,
    *,
    solver: IpoptSettings | None = None,
    verbose: bool = False,
) -> OptimalPacing:
    """Find the pacing that finishes ``problem``'s event soonest.

    Parameters
    ----------
    problem : Problem
        Rider, bike, venue and event.
    method : Collocation, optional
        Discretisation (default :class:`Collocation()`).
    solver : IpoptSettings, optional
        IPOPT's settings (default :class:`IpoptSettings()`).
    verbose : bool
        Print IPOPT's iterations.

    Returns
    -------
    OptimalPacing
        The result; check ``result.success`` (a failed solve warns and returns the last
        iterate).

    Raises
    ------
    TypeError
        If ``problem`` is not a :class:`pacing.problem.Problem` (or ``method``, ``solver``
        are of the wrong type).
    KeyboardInterrupt
        If Ctrl-C stopped the solve.
    """
    _check_problem(problem, "optimize")
    return PacingOptimizer(problem, method, solver=solver, verbose=verbose).solve()
