"""Optimal pacing: an event's optimal-control statement, transcribed and solved with IPOPT.

The event is stated in :mod:`pacing.optimal.ocp` or :mod:`pacing.optimal.events` by a statement
builder (default :func:`pacing.optimal.events.statement_for` the event: for a pursuit a
time-domain start from rest, then the race in distance), transcribed by direct collocation
(:class:`pacing.optimal.transcription.Transcription` on the mesh a :class:`Collocation`
describes) and solved by IPOPT (:class:`IpoptSettings`). Nothing here
knows which event it solves. The result is an :class:`OptimalPacing`, a
:class:`pacing.ride.Ride` like a simulated ride.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import casadi as ca
import numpy as np

from pacing._arguments import check_type
from pacing.optimal import background, warm
from pacing.optimal.collocation import Collocation
from pacing.optimal.events import statement_for
from pacing.optimal.interruptible import run_solver
from pacing.optimal.nlp_cache import library_for, solver_options
from pacing.optimal.ocp import W_SCALE, OptimalControlProblem, StatementBuilder
from pacing.optimal.optimum import (
    DENSE_POINTS,
    SERIES_KEYS,
    OptimalPacing,
    SolverStats,
    knot_pacing,
    optimal_pacing,
)
from pacing.optimal.settings import WARM_START_OPTIONS, IpoptSettings
from pacing.optimal.transcription import Transcription
from pacing.problem import Problem, check_problem, check_single_rider

__all__ = [
    "DENSE_POINTS",
    "SERIES_KEYS",
    "W_SCALE",
    "Collocation",
    "IpoptSettings",
    "OptimalPacing",
    "PacingOptimizer",
    "SolverStats",
    "optimize",
]

INTERRUPTED = ("NonIpopt_Exception_Thrown", "User_Requested_Stop")
"""IPOPT's statuses after CasADi caught a KeyboardInterrupt."""


# --------------------------------------------------------------------------------------------
# Arguments and interrupts


def _check_problem(problem: object, where: str) -> Problem:
    """``problem`` if it is a :class:`Problem`, else a TypeError saying how to get one."""
    return check_problem(where, problem)


def _check_type(value: object, kind: type, name: str, where: str) -> None:
    expected = f"a pacing.{kind.__name__} or None"  # by its public name, as the team's
    check_type(where, name, value, kind, expected, optional=True)


# --------------------------------------------------------------------------------------------
# The optimiser


class PacingOptimizer:
    """A built NLP for one event's structure, solvable for any parameter values.

    Building (statement, transcription, IPOPT set-up) is done once; :meth:`solve` can then be
    called for problems that differ in any model parameter (mass, CdA, air, CP, W', gear,
    geometry), warm-started from the previous solution. A problem whose statement has another
    structure (another event distance or lap length, say) needs a new optimiser. The NLP is
    evaluated by CasADi's virtual machine or, with :class:`IpoptSettings` ``compile``, by a
    compiled library from the on-disk cache (:mod:`pacing.optimal.nlp_cache`) that serves every
    parameter value alike.
    """

    rides = True
    """Whether :meth:`solve` builds the whole ride; False: the knots (:func:`knot_pacing`)."""
    AUTO_COMPILES = False
    """Whether ``IpoptSettings(compile="auto")`` compiles every cache miss: not for one rider,
    whose NLP is compiled by its size (:func:`pacing.optimal.nlp_cache.compiles_at_once`)."""
    COARSE_START = True  # whether a long race's cold solve may start coarse (:mod:`.warm`)
    WARM_START_OPTIONS: dict[str, str | float] = WARM_START_OPTIONS
    """IPOPT's options for a warm start (:data:`WARM_START_OPTIONS` unless a subclass
    tunes them for its NLP)."""

    def __init__(
        self,
        problem: Problem,
        method: Collocation | None = None,
        *,
        statement: StatementBuilder | None = None,
        solver: IpoptSettings | None = None,
        verbose: bool = False,
        track: ca.Function | None = None,
    ):
        """Build the NLP.

        Parameters
        ----------
        problem : Problem
            The race to optimise; with the statement it fixes the mesh.
        method : Collocation, optional
            Discretisation (default ``Collocation()``).
        statement : callable
            ``(problem, method) -> OptimalControlProblem``: the event
            (:data:`pacing.optimal.ocp.StatementBuilder`, whose options pass with
            :func:`functools.partial`); default :func:`pacing.optimal.events.statement_for` the
            event: a race over a distance, a flying start after a run-up, a time-limited
            event.
        solver : IpoptSettings, optional
            IPOPT's settings (default ``IpoptSettings()``).
        verbose : bool
            Print IPOPT's iterations (the same as ``IpoptSettings(verbose=True)``).
        track : casadi.Function, optional
            ``(s, p) -> [kappa, beta]`` replacing the statement's curvature and banking, for
            studies on another course (a straight, say); a distance phase's mesh still
            follows the velodrome's regions.
        """
        _check_problem(problem, "PacingOptimizer")
        if statement is None:  # the event's own statement is one rider's
            check_single_rider("PacingOptimizer", problem, "pacing.optimize_team")
        _check_type(method, Collocation, "method", "PacingOptimizer")
        _check_type(solver, IpoptSettings, "solver", "PacingOptimizer")
        statement = statement_for(problem) if statement is None else statement
        if not callable(statement):
            raise TypeError(
                "PacingOptimizer: statement must be a callable (problem, method) -> "
                f"pacing.optimal.ocp.OptimalControlProblem, got {type(statement).__name__} "
                f"{statement!r:.60}"
            )
        t0 = time.perf_counter()
        self.method = method or Collocation()
        settings = solver or IpoptSettings()
        self.settings = (
            IpoptSettings(**{**settings.__dict__, "verbose": True}) if verbose else settings
        )
        self.track = track
        self.builder = statement
        self.template = problem
        self.statement = self.state(problem)
        self.transcription = Transcription(self.statement, self.method)
        nlp = self.transcription.nlp
        self.library = library_for(
            nlp,
            self.settings.compile,
            auto_compiles=self.AUTO_COMPILES,
            derivatives=self.transcription.derivative_nlp,
        )
        """The compiled library the NLP is evaluated with, or None (CasADi's VM)."""
        self.pending: background.PendingLibrary | None = None  # a compile beside the VM's
        # Not beside a coarse start's NLP (solved once), nor beside a statement of blocks of
        # laps: its many phases took gcc 20 s for the hour, which the VM solves in 3.
        quick = self.method.coarse or bool(self.statement.repeated)
        auto = self.settings.compile == "auto" and not (self.AUTO_COMPILES or quick)
        if self.library is None and auto:
            self.pending = background.start(nlp, self.transcription.derivative_nlp)
        self._use(self.library)
        self.lbg, self.ubg = self.transcription.lbg, self.transcription.ubg
        self._previous: dict[str, np.ndarray] | None = None
        self.build_s = time.perf_counter() - t0

    def _use(self, library: str | None) -> None:
        """Build IPOPT on ``library`` (None: the VM's NLP); the warm solver on first use."""
        self.library = library
        options = solver_options(warm.cold_options(self.settings, self.statement), library)
        self.solver = ca.nlpsol("pacing", "ipopt", library or self.transcription.nlp, options)
        self._warm: ca.Function | None = None  # built on the first warm start

    def _pick_up(self) -> None:
        """Solve from the background compile's library from now on, once it is stored."""
        if self.pending is None or not self.pending.ready():
            return
        library, self.pending = self.pending.library(), None
        if library is not None:
            self._use(library)

    @property
    def solution(self) -> dict[str, np.ndarray] | None:
        """The last converged solve's x, lam_x, lam_g (or what :meth:`warm_from` was given)."""
        return self._previous

    def warm_from(self, solution: Mapping[str, Any]) -> None:
        """Start the next warm :meth:`solve` from ``solution``'s x, lam_x, lam_g (this NLP's)."""
        self._previous = {k: np.ravel(solution[k]).astype(float) for k in ("x", "lam_x", "lam_g")}

    @property
    def structure(self) -> tuple:
        """What fixes the NLP's shape: each phase's name, domain, states and mesh.

        Two optimisers of one structure have one NLP, whose solutions start each other.
        """
        return _structure(self.statement)

    @property
    def intervals(self) -> dict[str, int]:
        """Collocation intervals of each phase of the statement, by phase name."""
        return self.transcription.intervals

    @property
    def _warm_solver(self) -> ca.Function:
        """IPOPT with the class's :attr:`WARM_START_OPTIONS`, built on first use.

        Its barrier starts at :attr:`IpoptSettings.warm_mu_init` (a sweep's smaller one, say).
        It costs as much to build as the cold solver (about 2 s for the hour's NLP).
        """
        if self._warm is None:
            settings = self.settings.options(warm=True)
            tuned = {k: v for k, v in self.WARM_START_OPTIONS.items() if k != "mu_init"}
            settings["ipopt"].update(tuned)
            options = solver_options(settings, self.library)
            nlp = self.library or self.transcription.nlp
            self._warm = ca.nlpsol("pacing_warm", "ipopt", nlp, options)
        return self._warm

    @property
    def warm_start_ready(self) -> bool:
        """Whether a warm start builds nothing slow.

        Its solver is built, or building it is quick: a compiled library, or an NLP not
        expanded (expanding the team's for the VM took 10-30 s).
        """
        return self._warm is not None or self.library is not None or not self.settings.expand

    def prepare_warm_start(self) -> None:
        """Build the warm-start solver now (before forking workers that warm-start, say)."""
        self._warm_solver  # noqa: B018 (built on first use)

    def state(self, problem: Problem) -> OptimalControlProblem:
        """The optimal-control statement this optimiser solves, for ``problem``."""
        statement = self.builder(problem, self.method)
        if not isinstance(statement, OptimalControlProblem):
            raise TypeError(
                "PacingOptimizer: the statement builder must return a "
                f"pacing.optimal.ocp.OptimalControlProblem, got {type(statement).__name__}"
            )
        return statement if self.track is None else replace(statement, track=self.track)

    def check_compatible(self, problem: Problem) -> None:
        """Raise ValueError if ``problem`` needs a different NLP than this optimiser's.

        The NLP is fixed by the event, the lap length (the distance mesh) and the power-limit
        model (the path constraints); the statement for ``problem`` must also be buildable
        (its own checks raise, naming the option) and have the same phases.
        """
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
        try:
            statement = self.state(p)
        except ValueError as exc:
            raise ValueError(f"{exc}; build a new PacingOptimizer") from None
        if _structure(statement) != _structure(self.statement):
            raise ValueError(
                "the statement for this problem has other phases than this optimiser's; "
                "build a new PacingOptimizer"
            )

    def solve(
        self,
        problem: Problem | None = None,
        *,
        warm_start: bool = True,
        start: OptimalPacing | None = None,
    ) -> OptimalPacing:
        """Solve for ``problem`` (default: the one built for), warm-started if possible.

        ``start``: an optimum of a statement with the same phases (another objective, or
        constraints added after its own, say), whose trajectory is the initial point of this
        solve; with ``warm_start`` its multipliers too (the added constraints' and free
        parameters' start at 0), else IPOPT's usual start from that point. The free
        parameters start at their guesses.

        Raises
        ------
        KeyboardInterrupt
            If Ctrl-C stopped IPOPT (CasADi alone would report a failed solve).
        """
        problem = self.template if problem is None else _check_problem(problem, "solve")
        self.check_compatible(problem)
        self._pick_up()
        statement = self.state(problem)
        pvec = statement.parameters
        lbx, ubx = self.transcription.bounds(statement)
        args = {"p": pvec, "lbx": lbx, "ubx": ubx, "lbg": self.lbg, "ubg": self.ubg}
        t0 = time.perf_counter()
        solver, coarse_iterations = self._start(problem, statement, args, start, warm_start)
        sol = run_solver(solver, args)
        solve_s = time.perf_counter() - t0
        stats = solver.stats()
        raw = {k: np.asarray(v).ravel() for k, v in sol.items()}
        solver_stats = SolverStats(
            status=str(stats.get("return_status", "unknown")),
            success=bool(stats.get("success", False)),
            iterations=int(stats.get("iter_count", -1)) + coarse_iterations,
            build_s=self.build_s,
            solve_s=solve_s,
            objective=float(raw["f"][0]),
            compiled=self.library is not None,
        )
        if solver_stats.success:
            self._previous = raw
        solved = self.transcription.solved_parameters(raw["x"], pvec)  # any free ones solved
        raw = {**raw, "parameters": solved}
        if not self.rides:
            return knot_pacing(self.transcription, statement, raw, solver_stats)
        return self._result(statement, raw, solver_stats)

    def _start(
        self, problem: Problem, statement: OptimalControlProblem, args: dict[str, Any],
        start: OptimalPacing | None, warm_start: bool,
    ) -> tuple[ca.Function, int]:  # fmt: skip
        """The solve's start in ``args``; the solver to run and the coarse iterations.

        ``start``, the previous solution, a long race's coarse optimum or the guess.
        """
        lbx, ubx = args["lbx"], args["ubx"]
        if start is not None:
            args["x0"] = np.clip(
                self.transcription.initial_guess(statement, start.raw["x"]), lbx, ubx
            )
            if not warm_start:
                return self.solver, 0
            args["lam_x0"] = _fitted(start.raw["lam_x"], lbx.size)
            args["lam_g0"] = _fitted(start.raw["lam_g"], self.lbg.size)
            return self._warm_solver, 0
        if warm_start and self._previous is not None:
            args["x0"] = np.clip(self._previous["x"], lbx, ubx)
            args["lam_x0"] = self._previous["lam_x"]
            args["lam_g0"] = self._previous["lam_g"]
            return self._warm_solver, 0
        coarse = self.COARSE_START and self.settings.warm_mu_init == WARM_START_OPTIONS["mu_init"]
        coarse = coarse and warm.starts_coarse(statement, self.method)
        carried = warm.coarse_start(self, problem) if coarse else None
        if carried is None:
            args["x0"] = np.clip(self.transcription.initial_guess(statement), lbx, ubx)
            return self.solver, 0
        args["x0"] = np.clip(carried["x0"], lbx, ubx)
        args["lam_x0"], args["lam_g0"] = carried["lam_x0"], carried["lam_g0"]
        return self._warm_solver, int(carried["iterations"])

    def _result(
        self, statement: OptimalControlProblem, raw: dict[str, Any], stats: SolverStats
    ) -> OptimalPacing:
        """The ride of a solve: its trajectory, splits and laps (:func:`optimal_pacing`)."""
        return optimal_pacing(self.transcription, statement, raw, stats)


def _fitted(values: np.ndarray, size: int) -> np.ndarray:
    """``values`` cut or padded with zeros to ``size``.

    For the multipliers of another NLP whose variables and constraints lead this one's.
    """
    values = np.asarray(values, dtype=float).ravel()[:size]
    return np.concatenate([values, np.zeros(size - values.size)])


def _structure(statement: OptimalControlProblem) -> tuple:
    """What of a statement fixes its NLP's shape: each phase's domain, states and mesh."""
    phases = tuple(
        (ph.name, ph.domain, ph.states, ph.end is None, ph.intervals, ph.start, ph.end)
        for ph in statement.phases
    )
    return (*phases, tuple(statement.free_parameters))


def optimize(
    problem: Problem,
    method: Collocation | None = None,
    *,
    statement: StatementBuilder | None = None,
    solver: IpoptSettings | None = None,
    verbose: bool = False,
) -> OptimalPacing:
    """Find the optimal pacing of ``problem``'s event (by default the soonest finish).

    Parameters
    ----------
    problem : Problem
        Rider, bike, venue and event.
    method : Collocation, optional
        Discretisation (default :class:`Collocation()`).
    statement : callable
        ``(problem, method) -> OptimalControlProblem`` (default
        :func:`pacing.optimal.events.statement_for` the event).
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
    return PacingOptimizer(
        problem, method, statement=statement, solver=solver, verbose=verbose
    ).solve()
