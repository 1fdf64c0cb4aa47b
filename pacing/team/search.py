"""The turn plan that wins: a multi-start search over turns, pull-off and order.

Every plan of a squad is the same NLP with other parameter values
(:mod:`pacing.team.statement`), so one solve gives the derivative of the finish time with respect
to every segment's drafting factors, presences and change flags (IPOPT's ``lam_p``, the
envelope theorem). The first-order time of a plan ``q`` from a solved plan ``p`` is then
``T(p) + dT/dp . (p(q) - p(p))``: for moving a change by one segment it is within a few per
cent of the re-solved gain (measured: 0.916 s estimated against 0.927 s, -0.857 s against
-0.840 s); for a pull-off, a split or merge of turns or a change of order it is only a
guess, good enough to rank by. Every candidate is ranked from the solved plan nearest it
(in those parameter values), and only the best few are re-solved.

:func:`optimize_team` (docs/TEAM.md, "The search"):

1. **starts**: solves the given plan (default :func:`pacing.team.optimizer.default_plan`:
   1-lap turns and a pull-off) with the regular plans of 1, 2 and 3-lap turns in its order,
   nobody pulling off (:data:`SEEDS`), then changes the best one's first turn or one rider's
   regular length by a segment (:func:`pacing.team.moves.shape_moves`), the best-ranked
   moves a batch at a time, while that is faster;
2. **turns**: from the best plan, moves of a segment (a change moved, a segment given from
   a turn to another, the changes that gain moved together) a batch at a time until
   :data:`PATIENCE` batches in a row find nothing faster; then the other moves (a split or
   merge at the end, a rider's regular length, the pull-off moved or dropped, a split with
   a merge within a rotation), the best of each kind in turn, up to :data:`PATIENCE`
   batches; back to the moves of a segment if one was faster;
3. **orders**: ranks the other orders of the best plan's turns and re-solves the best
   ``orders``; if one is faster, goes back to 2.

A batch holds at least :data:`BATCH` plans (one per worker if more), so both cores of a
two-core machine are busy. A move is re-solved only if its first-order time is within
:data:`WITHIN_S` of the best; the search stops when the steps above find nothing faster by
:data:`MIN_GAIN_S`, or at ``max_solves``. Ranking far-away plans (every regular plan of
every order) by first order from a few solved ones was tried and misleads: a linear
extrapolation picks the extremes (turns of 2 and 6 segments alternating ranked best, solved
0.5-6 s slower than the seed it was ranked from; benchmarks/README.md).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from pacing.optimal.collocation import Collocation
from pacing.optimal.optimizer import IpoptSettings
from pacing.problem import Problem, TurnPlan, check_problem
from pacing.team.ahead import next_plan
from pacing.team.moves import (
    _distinct_orders,
    change_moves,
    combined,
    end_moves,
    periodic_plan,
    plan_shape,
    pull_off_moves,
    shape_moves,
    split_merge_moves,
    transfer_moves,
)
from pacing.team.optimizer import TeamOptimizer, default_plan, start_order
from pacing.team.permuted import as_listed, inverse, renamed
from pacing.team.result import TeamPacing
from pacing.team.segments import _team_of
from pacing.team.workers import Workers, _can_fork, solve_plans

__all__ = [
    "SearchProgress",
    "TeamSearch",
    "canonical_squad",
    "change_moves",
    "first_order_gain",
    "optimize_team",
    "periodic_plan",
    "plan_shape",
    "solve_plans",
    "transfer_moves",
]
__all__ += ["_can_fork"]  # the tests check the workers are forked

ORDERS_TRIED = 2
"""Orders besides the best plan's that step 3 re-solves (the best by first order)."""
SEEDS = (2, 4, 6)
"""The regular turn lengths [segments] of step 1's seeds besides the first plan: 1, 2 and 3
laps, nobody pulling off (the default first plan has 1-lap turns and a pull-off)."""
BATCH = 2
"""Fewest plans a batch of step 2 solves (more with more workers): both cores of a
two-core machine busy."""
MIN_GAIN_S = 1e-3
"""A re-solved plan counts as faster only by more than this [s]."""
PATIENCE = 2
"""Batches of step 2 in a row that may find nothing faster before it stops (the ranking
learns from every solve: each candidate is ranked from the solved plan nearest it)."""
WITHIN_S = 0.1
"""A move is re-solved only if its first-order time is within this of the best [s]."""
WARM_WITHIN: float | None = None
"""A plan whose parameter values differ from a solved plan's by at most this in sum is
warm-started from the nearest one's primal-dual solution
(:attr:`pacing.team.optimizer.TeamOptimizer.WARM_START_OPTIONS`); None: every plan starts
from the statement's guess. Off: measured on the built-in squad (benchmarks/README.md),
near the default plan a warm start took 15-37 iterations where the guess took 37-96, but
in the search, with 20 (a change moved differs by about 5, a segment given to another
turn or a split with a merge by 12-15, a regular plan of another length by 75), the
warm-started moves near the best plans took 160-241 iterations where the guess took 35-60:
the same plans and the same 233.728 s in 1.7 times the CPU."""
SOLVE_AHEAD = True
"""While a batch waits for its longest solve, an idle worker solves the plan the search will
ask for next (:mod:`pacing.team.ahead`); False: it waits. Only without warm starts
(:data:`WARM_WITHIN` None), where a plan's ride does not depend on when it is solved."""
LATER_SOLVES = {"starts": 24, "turns": 10, "orders": 2}
"""Solves a search has typically left after each step begins (the built-in squad's, measured:
benchmarks/README.md): the time left in :class:`SearchProgress` is estimated from them."""


@dataclass(frozen=True)
class SearchProgress:
    """Where a search is, reported after every batch of solves (``optimize_team(progress=)``)."""

    solved: int
    """Plans solved so far."""
    best_s: float
    """The best finish time so far [s] (inf before one converged)."""
    elapsed_s: float
    """Time since the search began [s]."""
    remaining_s: float | None
    """Time left, estimated from the solves' pace and the step [s] (None before a solve)."""
    stage: str
    """The step: ``"starts"``, ``"turns"``, ``"orders"``, or ``"done"`` at the end."""


@dataclass(frozen=True)
class TeamSearch:
    """The outcome of :func:`optimize_team`: the best ride and every plan solved."""

    best: TeamPacing
    """The fastest ride found (its plan is ``best.plan``); if the first plan did not solve,
    that failed ride (``best.success`` False) and no search."""
    tried: tuple[tuple[TurnPlan, float], ...]
    """Every plan solved with its finish time [s] (nan if IPOPT failed), in order."""
    build_s: float
    """Time to build the NLP [s]."""
    wall_s: float
    """Time of the whole search, build included [s]."""
    batches: int = 0
    """Batches of solves."""
    ahead: tuple[int, int] = (0, 0)
    """Plans an idle worker solved ahead of the search (:mod:`pacing.team.ahead`), and how
    many of them the search then asked for (timing decides both; the plans tried and the
    ride found are the same without)."""

    @property
    def solves(self) -> int:
        """Number of NLP solves."""
        return len(self.tried)


def first_order_gain(optimizer: TeamOptimizer, ride: TeamPacing, plan: TurnPlan) -> float:
    """First-order change of the finish time [s] from ``ride``'s plan to ``plan``.

    Only the plan's entries of the parameter vector differ (the segments'), so only they
    are built (:meth:`pacing.team.statement.TeamLayout.plan_values`).
    """
    first = optimizer.layout.segment_slice(0).start
    gradient = -np.asarray(ride.raw["lam_p"], dtype=float)[first:]
    team = _team_of(ride.problem)
    delta = optimizer.layout.plan_values(team, plan) - ride.raw["parameters"][first:]
    return float(gradient @ delta)


class _Search:
    """The search's state: the workers, every plan solved, the best ride, the ranking."""

    def __init__(self, optimizer, budget, pool, progress, started):
        self.optimizer, self.budget, self.pool = optimizer, budget, pool
        self.progress, self.started, self.stage = progress, started, "starts"
        self.tried: list[tuple[TurnPlan, float]] = []
        self.best: TeamPacing | None = None
        self.best_s = math.inf
        """The finish time of :attr:`best` [s] (inf before one converged)."""
        self.last: TeamPacing | None = None
        """The ride of the last solve, converged or not."""
        self.batches = 0
        self._first = optimizer.layout.segment_slice(0).start
        self._team = _team_of(pool.problem or optimizer.template)
        self._points: list[np.ndarray] = []  # each converged ride's plan values
        self._slopes: list[np.ndarray] = []  # and dT/dp of them
        self._times: list[float] = []
        self._rides: list[TeamPacing] = []  # and the rides, to warm-start from
        pool.prepares_warm_start = WARM_WITHIN is not None

    @property
    def leader(self) -> TeamPacing:
        """:attr:`best`, which the steps after the first solve start from."""
        if self.best is None:
            raise RuntimeError("the team search's steps need a converged first solve")
        return self.best

    def outcome(self, best: TeamPacing) -> TeamSearch:
        """The search's :class:`TeamSearch` with ``best``."""
        self.stage = "done"
        self.report()
        wall = time.perf_counter() - self.started
        ahead = (self.pool.counts["ahead"], self.pool.counts["used"])
        tried, build = tuple(self.tried), self.optimizer.build_s
        return TeamSearch(best, tried, build, wall, self.batches, ahead)

    def report(self) -> None:
        """Call the progress callback with where the search is."""
        if self.progress is None:
            return
        elapsed = time.perf_counter() - self.started
        left = None
        if self.tried:
            later = 0 if self.stage == "done" else LATER_SOLVES.get(self.stage, 0)
            pace = elapsed / self.batches / max(BATCH, self.pool.workers)
            left = pace * min(later, self.budget - len(self.tried))
        self.progress(SearchProgress(len(self.tried), self.best_s, elapsed, left, self.stage))

    def untried(self, plans) -> list[TurnPlan]:
        """``plans`` not solved yet, each once, in their order."""
        done = {p for p, _ in self.tried}
        return [p for p in dict.fromkeys(q for q in plans if q is not None) if p not in done]

    def solve(
        self, plans: list[TurnPlan], spare: Callable[[], list[TurnPlan]] | None = None
    ) -> bool:
        """Solve the ``plans`` not tried yet, at once; True if one is faster than the best.

        A batch of fewer than :attr:`batch` plans is filled from ``spare()`` (the plans the
        search would solve next if these find nothing faster, best first), so that every
        worker solves. Each plan starts as :meth:`start_for` says; the fastest is then kept
        as :attr:`best`.
        """
        room = max(0, self.budget - len(self.tried))
        new = self.untried(plans)[:room]
        if not new:
            return False
        if spare is not None and len(new) < min(self.batch, room):
            extra = [q for q in self.untried(spare()) if q not in new]
            new += extra[: min(self.batch, room) - len(new)]
        found, before = False, self.best_s
        starts = [self.start_for(plan) for plan in new]
        for plan, ride in zip(new, self.pool.solve(new, starts), strict=True):
            if ride is None:  # a replay's plan still being solved (pacing.team.ahead): not faster
                self.tried.append((plan, math.nan))
                continue
            self.last = ride
            finish = ride.finish_time_s if ride.success else None
            self.tried.append((plan, math.nan if finish is None else finish))
            if finish is None:
                continue
            self._points.append(self._values(plan))
            self._slopes.append(-np.asarray(ride.raw["lam_p"], dtype=float)[self._first :])
            self._times.append(finish)
            self._rides.append(ride)
            if finish < self.best_s:
                self.best, self.best_s = ride, finish
                found = finish < before - MIN_GAIN_S
        self.batches += 1
        self.report()
        return found

    def start_for(self, plan: TurnPlan) -> TeamPacing | None:
        """The solved ride nearest ``plan`` within :data:`WARM_WITHIN`, else None (a cold start)."""
        if WARM_WITHIN is None or not self._points:
            return None
        distance = np.abs(self._values(plan) - np.array(self._points)).sum(axis=1)
        near = int(np.argmin(distance))
        return self._rides[near] if distance[near] <= WARM_WITHIN else None

    def _values(self, plan: TurnPlan) -> np.ndarray:
        return self.optimizer.layout.plan_values(self._team, plan)

    def ranked(self, plans, within: float = math.inf) -> list[TurnPlan]:
        """The untried ``plans`` by first-order time from the solved plan nearest each.

        Only those within ``within`` of the best [s]; ties keep their order.
        """
        plans = self.untried(plans)
        if not plans or not self._points:
            return plans
        points, slopes = np.array(self._points), np.array(self._slopes)
        times = np.array(self._times)
        predicted = []
        for plan in plans:
            delta = self._values(plan) - points
            near = int(np.argmin(np.abs(delta).sum(axis=1)))
            predicted.append(times[near] + slopes[near] @ delta[near])
        # rounded to a microsecond: a permuted squad's solves differ in round-off only, and
        # its near ties are then broken by the candidates' order, as the squad's are
        order = sorted(range(len(plans)), key=lambda k: round(predicted[k], 6))
        return [plans[k] for k in order if predicted[k] < self.best_s + within]

    @property
    def batch(self) -> int:
        """Plans a batch of step 2 solves."""
        return max(BATCH, self.pool.workers)

    def moves(self) -> tuple[list[TurnPlan], list[list[TurnPlan]]]:
        """Step 2's moves from the best plan: those of a segment, and the others.

        Moving a change or giving a segment from one turn to another is ranked well by first
        order; a split, a merge, a pull-off moved or a rider's regular length changed only
        roughly, so the two kinds are ranked apart.
        """
        best, layout = self.leader, self.optimizer.layout
        chosen: dict[int, int] = {}
        gains = [(first_order_gain(self.optimizer, best, q), j, s) for j, s, q in
                 change_moves(best.plan)]  # fmt: skip
        for g, j, step in sorted(gains):
            if g < -MIN_GAIN_S:
                chosen.setdefault(j, step)
        spare = len(self._team.riders) > self._team.finisher_count
        small = [
            *(q for _, _, q in change_moves(best.plan)),
            *transfer_moves(best.plan),
            combined(best.plan, chosen) if len(chosen) > 1 else None,
        ]
        large = [
            end_moves(best.plan),
            shape_moves(best.plan, layout.segments),
            pull_off_moves(best.plan, spare),
            split_merge_moves(best.plan),
        ]
        return [q for q in small if q is not None], large

    def turns(self) -> None:
        """Step 2: re-solve the best-ranked moves a batch at a time while that is faster.

        Moves of a segment until :data:`PATIENCE` batches in a row find nothing faster, then
        up to :data:`PATIENCE` batches of the others, the best of each kind in turn (a split or
        merge at the end, a rider's regular length, the pull-off, a split with a merge); back
        to the moves of a segment if that found a faster plan.
        """
        self.stage = "turns"
        while len(self.tried) < self.budget:
            small, large = self.moves()
            failed = 0
            while failed < PATIENCE and len(self.tried) < self.budget:
                plans = self.ranked(small, WITHIN_S)[: self.batch]
                if not plans:
                    break
                # filled with the moves tried next if these find nothing faster
                found = self.solve(plans, spare=partial(self._kicks, large))
                failed = 0 if found else failed + 1
                small, large = self.moves()
            if not self._kick(large):
                return

    def _kicks(self, large: list[list[TurnPlan]]) -> list[TurnPlan]:
        """The best-ranked of each kind of ``large`` in turn, then the second best, ..."""
        kinds = [self.ranked(kind, WITHIN_S) for kind in large]
        return [q for row in itertools.zip_longest(*kinds) for q in row if q is not None]

    def _kick(self, large: list[list[TurnPlan]]) -> bool:
        """Up to :data:`PATIENCE` batches of the best of each kind of ``large`` in turn."""
        plans = self._kicks(large)
        for k in range(0, PATIENCE * self.batch, self.batch):
            later: partial[list[TurnPlan]] = partial(list, plans[k + self.batch :])
            if plans[k : k + self.batch] and self.solve(plans[k : k + self.batch], spare=later):
                return True
        return False


def _steps(search: _Search, first: TurnPlan, orders: int) -> None:
    """The search's steps from ``first`` (the module's 1-3), ``orders`` other orders a round."""
    _starts(search, first)
    if search.best is None:
        return
    search.turns()
    while orders and len(search.tried) < search.budget:
        search.stage = "orders"
        if not search.solve(_orders(search.optimizer, search.leader, orders)):
            break
        search.turns()


def _orders(optimizer: TeamOptimizer, ride: TeamPacing, count: int) -> list[TurnPlan]:
    """The ``count`` other orders of ``ride``'s plan with the best first-order gains."""
    plan = ride.plan
    others = [TurnPlan(o, plan.turns, plan.pull_off)
              for o in _distinct_orders(ride.problem, plan.order)[1:]]  # fmt: skip
    others.sort(key=lambda q: first_order_gain(optimizer, ride, q))
    return others[:count]


def _starts(search: _Search, first: TurnPlan) -> None:
    """Step 1: the first plan and the regular seeds, then the regular plans near the best.

    Each batch holds the shape moves ranked best (:func:`pacing.team.moves.shape_moves`).
    """
    segments = search.optimizer.layout.segments
    riders = len(first.order)
    seeds = [periodic_plan(first.order, n, (n,) * riders, segments) for n in SEEDS]
    search.solve([first, *seeds])
    if search.best is None:
        return

    def turns() -> list[TurnPlan]:  # step 2's first batch, if this finds nothing faster
        return search.ranked(search.moves()[0], WITHIN_S)

    while len(search.tried) < search.budget:
        plans = search.ranked(shape_moves(search.leader.plan, segments), WITHIN_S)
        if not plans or not search.solve(plans[: search.batch], spare=turns):
            return


def optimize_team(
    problem: Problem,
    method: Collocation | None = None,
    *,
    solver: IpoptSettings | None = None,
    plan: TurnPlan | None = None,
    orders: int = ORDERS_TRIED,
    max_solves: int = 60,
    optimizer: TeamOptimizer | None = None,
    workers: int | None = None,
    progress: Callable[[SearchProgress], None] | None = None,
) -> TeamSearch:
    """The fastest turn plan of ``problem``'s team and its ride (see the module's steps).

    Parameters
    ----------
    problem : Problem
        A problem with a team.
    method, solver : Collocation, IpoptSettings, optional
        For a new :class:`TeamOptimizer` (ignored with ``optimizer``).
    plan : TurnPlan, optional
        Where the search starts (default :func:`pacing.team.optimizer.default_plan`).
    orders : int
        Other orders re-solved in step 3 (0: keep the plan's order, in the starts too).
    max_solves : int
        Most NLP solves of the whole search (at least 1).
    optimizer : TeamOptimizer, optional
        A built optimiser for this squad (its build time is then not counted again).
    workers : int, optional
        Plans solved at once (:class:`pacing.team.workers.Workers`; default one per core,
        1: one after another). With up to :data:`BATCH` workers the plans and the ride found
        do not depend on it.
    progress : callable, optional
        Called with a :class:`SearchProgress` after every batch of solves, and at the end.

    The search runs on the squad in a canonical order (:func:`canonical_squad`); the best
    plan is then solved once more for ``problem`` as given, its riders in their order, from
    the search's ride (:func:`pacing.team.permuted.as_listed`).
    """
    check_problem("optimize_team", problem)
    if max_solves < 1:
        raise ValueError(f"optimize_team: max_solves must be at least 1, got {max_solves!r}")
    t0 = time.perf_counter()
    canonical, order = canonical_squad(problem)
    optimizer = optimizer or TeamOptimizer(canonical, method, solver=solver)
    optimizer.check_compatible(canonical)
    first = default_plan(canonical) if plan is None else renamed(plan, inverse(order))

    def steps(pool, report=None) -> _Search:  # the whole search with ``pool`` (or a replay's)
        search = _Search(optimizer, max_solves, pool, report, t0)
        _steps(search, first, orders)
        return search

    ahead = partial(next_plan, steps) if SOLVE_AHEAD and WARM_WITHIN is None else None
    with Workers(optimizer, workers, canonical, ahead=ahead) as pool:
        search = steps(pool, progress)
    if search.best is None:  # no search from a failed solve: its ride says why
        assert search.last is not None  # max_solves >= 1: the first plan was solved
        best = search.last
    else:
        best = search.leader
    if order != tuple(range(len(order))):  # the ride of the problem as given, its riders' order
        search.tried = [(renamed(p, order), t) for p, t in search.tried]
        best = as_listed(optimizer, problem, best, order)
    return search.outcome(best)  # its last report: the search's best, the same to ~1e-6 s (tol)


def canonical_squad(problem: Problem) -> tuple[Problem, tuple[int, ...]]:
    """``problem`` with its team's riders in :func:`pacing.team.optimizer.start_order`.

    Returns the problem and that order: rider ``k`` of the returned team is rider
    ``order[k]`` of ``problem``'s. The search runs on it, so that the order a file lists the
    riders in cannot change the plan found (the NLP is then the same to the last bit).
    """
    order = start_order(problem)
    team = _team_of(problem)
    if order == tuple(range(len(order))):
        return problem, order
    riders = tuple(team.riders[i] for i in order)
    return replace(problem, team=replace(team, riders=riders)), order
