"""The optimal speed profile of a team riding a given turn plan, solved with IPOPT.

:class:`TeamOptimizer` builds the NLP of a squad's team pursuit once
(:func:`pacing.team.statement.team_pursuit` transcribed by
:class:`pacing.optimal.transcription.Transcription`)
and solves it for any :class:`pacing.problem.TurnPlan`: the plan is parameter values only, so
one NLP serves every order, turn length and pull-off.
:func:`optimize_team_plan` is the one-call form. The search over plans is
:mod:`pacing.team.search`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import cast

import numpy as np

from pacing._arguments import check_type
from pacing.optimal.collocation import Collocation
from pacing.optimal.ocp import OptimalControlProblem
from pacing.optimal.optimizer import PacingOptimizer
from pacing.optimal.optimum import OptimalPacing
from pacing.optimal.settings import WARM_START_OPTIONS, IpoptSettings
from pacing.problem import Problem, TurnPlan, check_problem
from pacing.team.result import TeamPacing, team_pacing
from pacing.team.segments import _team_of
from pacing.team.statement import RIDER_KEYS, rider_values, team_layout, team_pursuit

__all__ = ["TEAM_SETTINGS", "TeamOptimizer", "default_plan", "optimize_team_plan", "start_order"]

TEAM_SETTINGS = IpoptSettings(expand=True, pivot_order="amd", tolerance=1e-6)
"""IPOPT's settings for a team. The NLP is compiled on a cache miss (:attr:`TeamOptimizer.
AUTO_COMPILES`); without a compiler it is expanded to one SX graph for CasADi's VM. MUMPS
orders the KKT matrix by AMD (every solve's default, :data:`pacing.optimal.settings.
PIVOT_ORDER`), which MUMPS's own ordering solved more slowly (measured on the built-in
squad's default plan, benchmarks/README.md). The tolerance is 1e-6, not one rider's
1e-8: the built-in squad's search found the same plans and the same finish to 0.1 ms, in
four fifths of the time (20.8 s against 25.6 s)."""

TEAM_WARM_START_OPTIONS: dict[str, str | float] = {
    **WARM_START_OPTIONS,
    "warm_start_bound_push": 1e-5,
    "warm_start_slack_bound_push": 1e-5,
    "warm_start_mult_bound_push": 1e-5,
}
"""IPOPT's options for a team's warm start from a neighbouring plan's primal-dual solution: a
barrier of 1e-6 (:attr:`IpoptSettings.warm_mu_init`) with the point and multipliers pushed 1e-5
inside their bounds. Measured on the built-in squad's default plan's neighbours
(benchmarks/README.md): a split of the last turn 15 iterations where the statement's guess took
61, a change moved 30 (37), a segment given to another turn 37 (96); one rider's push of 1e-9
(:data:`pacing.optimal.settings.WARM_START_OPTIONS`) took 48-187, a barrier of 1e-3 or 1e-4
80-275."""

PULL_OFF_GUESS_M = 3000.0
"""Where :func:`default_plan` lets the fourth rider pull off [m] (squads do it at 2.5-3.3 km)."""


def start_order(problem: Problem) -> tuple[int, ...]:
    """The team's riders strongest first: by CP, then W' (highest first).

    Riders of the same CP and W' are then ordered by their other values (:data:`pacing.
    team_ocp.RIDER_KEYS` ascending, then whether their limit falls with W'): a fixed tie-break
    of no meaning, so that the order depends on the riders' values only, not on the order the
    team lists them in, and a permuted squad starts from the same line. Riders of the same
    values keep the team's order (they are the same race either way).
    """
    cp, w_prime = RIDER_KEYS.index("cp_w"), RIDER_KEYS.index("w_prime_j")
    team = _team_of(problem)

    def key(i):
        values = rider_values(problem, i)
        falls = team.riders[i].rider.power_limit_falls_with_w_prime
        return (-values[cp], -values[w_prime], values, falls)

    return tuple(sorted(range(len(team.riders)), key=key))


def default_plan(problem: Problem) -> TurnPlan:
    """A plan to start from: a first turn of three segments, then one-lap turns.

    The riders start in :func:`start_order`; a squad with a rider more than the finishers
    lets the leader of the turn that ends nearest :data:`PULL_OFF_GUESS_M` pull off.
    """
    layout, team = team_layout(problem), _team_of(problem)
    segments, edges = layout.segments, np.array(layout.edges)
    turns = [min(3, segments)]
    while sum(turns) < segments:
        turns.append(min(2, segments - sum(turns)))
    if len(turns) > 1 and turns[-1] == 1:
        turns[-2] += turns.pop()
    pull_off = None
    if len(team.riders) > team.finisher_count and len(turns) > 1:
        ends = edges[np.cumsum(turns)[:-1]]
        pull_off = int(np.argmin(np.abs(ends - PULL_OFF_GUESS_M)))
    return TurnPlan(start_order(problem), tuple(turns), pull_off)


class TeamOptimizer(PacingOptimizer):
    """A built NLP for one squad's team pursuit, solvable for any turn plan and values.

    A :class:`pacing.optimal.optimizer.PacingOptimizer` whose statement is the team's
    (:func:`pacing.team.statement.team_pursuit`) for the plan being solved: the plan is parameter
    values only, so one NLP serves every order, turn length and pull-off. A problem with the
    same number of riders, power-limit models, event and track (so the same segments) may
    change any number (masses, CdA, CP, W', gears, drafting factors, the change cost, the
    air) between solves.
    """

    AUTO_COMPILES = True
    """``IpoptSettings(compile="auto")`` compiles a team's NLP on a cache miss when there is a
    compiler: the compile (about 12 s for the built-in squad on 2 cores, once per squad
    size, power-limit models, event and track) costs about what expanding the NLP for the VM
    does (15-19 s), but once: the compiled NLP then builds in a tenth of a second at every run,
    and solves a little faster."""
    COARSE_START = False
    """A team's statement has no coarse mesh (:func:`pacing.optimal.warm.coarse_start`)."""
    WARM_START_OPTIONS = TEAM_WARM_START_OPTIONS
    """IPOPT's options for a warm start (:data:`TEAM_WARM_START_OPTIONS`)."""

    def __init__(
        self,
        problem: Problem,
        method: Collocation | None = None,
        *,
        solver: IpoptSettings | None = None,
        start_phase_m: float | None = None,
    ):
        """Build the NLP.

        Parameters
        ----------
        problem : Problem
            A problem with a team (:attr:`pacing.problem.Problem.team`).
        method : Collocation, optional
            Discretisation (default ``Collocation()``).
        solver : IpoptSettings, optional
            IPOPT's settings (default :data:`TEAM_SETTINGS`).
        start_phase_m : float, optional
            Length of the standing start's time-domain phase [m].
        """
        check_problem("TeamOptimizer", problem)
        checks = (("method", method, Collocation), ("solver", solver, IpoptSettings))
        for name, value, kind in checks:
            check_type("TeamOptimizer", name, value, kind, f"a pacing.{kind.__name__} or None",
                       optional=True)  # fmt: skip
        self.layout = team_layout(problem)
        self.start_phase_m = start_phase_m
        self.plan = default_plan(problem)
        """The plan the statement is made for (the one solved last)."""
        super().__init__(problem, method, statement=self._statement, solver=solver or TEAM_SETTINGS)

    def _statement(self, problem: Problem, method: Collocation) -> OptimalControlProblem:
        """The team's statement for :attr:`plan` (the optimiser's statement builder)."""
        return team_pursuit(problem, method, plan=self.plan, start_phase_m=self.start_phase_m)

    def check_compatible(self, problem: Problem) -> None:
        """ValueError if ``problem`` needs another NLP (squad size, limits, event, track)."""
        t, p = self.template, problem
        same = (
            p.team is not None
            and team_layout(p) == self.layout
            and t.event == p.event
            and t.velodrome.lap_length_m == p.velodrome.lap_length_m
        )
        if not same:
            raise ValueError(
                "this team optimiser was built for another squad size, power-limit model, "
                "event or track; build a new TeamOptimizer"
            )

    def solve(
        self,
        problem: Problem | None = None,
        *,
        plan: TurnPlan | None = None,
        warm_start: bool = False,
        start: OptimalPacing | None = None,
    ) -> TeamPacing:
        """The fastest ride of ``plan`` for ``problem`` (default the one built for).

        Parameters
        ----------
        problem : Problem, optional
            The squad and race (the optimiser's by default; see :meth:`check_compatible`).
        plan : TurnPlan, optional
            Order, turns (in segments) and pull-off (default :func:`default_plan` of the
            problem solved).
        warm_start : bool
            Start from the previous solution (or ``start``) with its multipliers and
            :attr:`WARM_START_OPTIONS`. By default a solve starts from the statement's guess;
            the search warm-starts a plan from a neighbouring solved plan
            (:data:`pacing.team.search.WARM_WITHIN`), which from a far one took more
            iterations than the guess (benchmarks/README.md).
        start : TeamPacing, optional
            A solution of this squad to start from (its point, and with ``warm_start`` its
            multipliers).
        """
        check_type("TeamOptimizer", "plan", plan, TurnPlan, "a pacing.problem.TurnPlan",
                   optional=True)  # fmt: skip
        if plan is None:
            solved = self.template if problem is None else check_problem("solve", problem)
            self.check_compatible(solved)
            plan = default_plan(solved)
        self.plan = plan
        ride = super().solve(problem, warm_start=warm_start, start=start)
        return cast(TeamPacing, ride)  # built by _result, which returns a TeamPacing

    def _result(self, statement: OptimalControlProblem, raw: dict, stats) -> TeamPacing:
        """The team's ride of a solve (:func:`pacing.team.result.team_pacing`)."""
        return team_pacing(self.transcription, statement, self.layout, self.plan, raw, stats)


def optimize_team_plan(
    problem: Problem,
    plan: TurnPlan | None = None,
    method: Collocation | None = None,
    *,
    solver: IpoptSettings | None = None,
) -> TeamPacing:
    """The optimal speed profile of ``problem``'s team riding ``plan``.

    Parameters
    ----------
    problem : Problem
        A problem with a team (the built-in ``team-pursuit``, say).
    plan : TurnPlan, optional
        Order, turns and pull-off (default :func:`default_plan`).
    method : Collocation, optional
        Discretisation (default ``Collocation()``).
    solver : IpoptSettings, optional
        IPOPT's settings (default :data:`TEAM_SETTINGS`; ``IpoptSettings(compile="no")``
        keeps the NLP unexpanded in the VM: built in about a second, solved about three
        times as slowly).

    Returns
    -------
    TeamPacing
        The ride, each rider and each turn; check ``result.success``.
    """
    check_problem("optimize_team_plan", problem)
    optimizer = TeamOptimizer(problem, method, solver=solver)
    return optimizer.solve(plan=plan)


def with_drafting(problem: Problem, factors) -> Problem:
    """``problem`` with the team's drafting factors replaced (positions from the leader)."""
    team = _team_of(problem)
    return replace(problem, team=replace(team, drafting=replace(team.drafting, factors=factors)))
