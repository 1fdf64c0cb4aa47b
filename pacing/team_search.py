"""The turn plan that wins: a sensitivity-guided search over turns, pull-off and order.

Every plan of a squad is the same NLP with other parameter values
(:mod:`pacing.team_ocp`), so one solve gives the derivative of the finish time with respect
to every segment's drafting factors, presences and change flags (IPOPT's ``lam_p``, the
envelope theorem). The first-order gain of a plan ``q`` from the solved plan ``p`` is then
``dT/dp . (p(q) - p(p))``: for moving a change by one segment it is within a few per cent
of the re-solved gain (measured: 0.916 s estimated against 0.927 s, -0.857 s against
-0.840 s), for a pull-off or a change of order it is only a guess.

:func:`optimize_team` therefore

1. moves changes: from the plan, every change one segment earlier or later is ranked by its
   first-order gain; the best gain of every change with a gain at all is applied at once and
   the plan re-solved; if it is not faster, the single best move alone; it stops when
   neither is faster;
2. moves the pull-off one turn earlier and later (re-solved, as the first order misleads
   there) and goes back to 1 while that helps;
3. ranks the other orders of the riders by first order and re-solves the best few, keeping
   the fastest, and searches its turns as in 1.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np

from pacing.collocation import Collocation
from pacing.optimization import IpoptSettings
from pacing.problem import Problem, check_problem
from pacing.team import TurnPlan
from pacing.team_optimization import TeamOptimizer, default_plan
from pacing.team_result import TeamPacing

__all__ = ["TeamSearch", "change_moves", "first_order_gain", "optimize_team"]

ORDERS_TRIED = 3
"""Orders besides the first that :func:`optimize_team` re-solves (the best by first order)."""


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

    @property
    def solves(self) -> int:
        """Number of NLP solves."""
        return len(self.tried)


def first_order_gain(optimizer: TeamOptimizer, ride: TeamPacing, plan: TurnPlan) -> float:
    """First-order change of the finish time [s] from ``ride``'s plan to ``plan``."""
    gradient = -np.asarray(ride.raw["lam_p"], dtype=float)
    delta = optimizer.layout.vector(ride.problem, plan) - ride.raw["parameters"]
    return float(gradient @ delta)


def change_moves(plan: TurnPlan) -> list[tuple[int, int, TurnPlan]]:
    """Every plan with one change moved by one segment: ``(change, step, plan)``."""
    out = []
    for j in range(len(plan.turns) - 1):
        for step in (-1, 1):
            turns = list(plan.turns)
            turns[j] += step
            turns[j + 1] -= step
            if min(turns) >= 1:
                out.append((j, step, TurnPlan(plan.order, tuple(turns), plan.pull_off)))
    return out


class _Search:
    """The search's state: the optimiser, the best ride, every plan solved."""

    def __init__(self, optimizer: TeamOptimizer, budget: int):
        self.optimizer, self.budget = optimizer, budget
        self.tried: list[tuple[TurnPlan, float]] = []
        self.best: TeamPacing | None = None
        self.last: TeamPacing | None = None
        """The ride of the last solve, converged or not."""

    def solve(self, plan: TurnPlan) -> TeamPacing | None:
        """Solve ``plan``; return its ride if it is the fastest so far (then kept), else None.

        Every solve starts from the statement's guess, which took fewer iterations than a
        warm start from the last plan (:meth:`TeamOptimizer.solve`).
        """
        if len(self.tried) >= self.budget or any(plan == p for p, _ in self.tried):
            return None
        ride = self.optimizer.solve(plan)
        self.last = ride
        self.tried.append((plan, ride.finish_time_s if ride.success else math.nan))
        if ride.success and (self.best is None or ride.finish_time_s < self.best.finish_time_s):
            self.best = ride
            return ride
        return None

    def turns(self) -> None:
        """Step 1: move changes while the first order finds a gain that re-solving confirms."""
        while True:
            best = self.best
            ranked = sorted(
                (first_order_gain(self.optimizer, best, plan), j, step, plan)
                for j, step, plan in change_moves(best.plan)
            )
            gains = [r for r in ranked if r[0] < -1e-3]
            if not gains:
                return
            chosen: dict[int, int] = {}
            for _, j, step, _ in gains:
                chosen.setdefault(j, step)
            combined = _combined(best.plan, chosen)
            if combined is not None and self.solve(combined) is not None:
                continue
            if self.solve(gains[0][3]) is None:
                return

    def pull_off(self) -> bool:
        """Step 2: the pull-off one turn earlier or later; True if one was faster."""
        plan = self.best.plan
        if plan.pull_off is None:
            return False
        found = False
        for k in (plan.pull_off - 1, plan.pull_off + 1):
            if 0 <= k < len(plan.turns) - 1:
                moved = TurnPlan(plan.order, plan.turns, k)
                found |= self.solve(moved) is not None
        return found


def _combined(plan: TurnPlan, chosen: dict[int, int]) -> TurnPlan | None:
    """``plan`` with every change ``j`` moved by ``chosen[j]``; None if a turn vanishes."""
    turns = list(plan.turns)
    for j, step in chosen.items():
        turns[j] += step
        turns[j + 1] -= step
    if min(turns) < 1:
        return None
    return TurnPlan(plan.order, tuple(turns), plan.pull_off)


def _orders(optimizer: TeamOptimizer, ride: TeamPacing, count: int) -> list[TurnPlan]:
    """The ``count`` other orders of ``ride``'s plan with the best first-order gains."""
    plan = ride.plan
    others = [
        TurnPlan(order, plan.turns, plan.pull_off)
        for order in itertools.permutations(range(len(plan.order)))
        if order != plan.order
    ]
    others.sort(key=lambda q: first_order_gain(optimizer, ride, q))
    return others[:count]


def optimize_team(
    problem: Problem,
    method: Collocation | None = None,
    *,
    solver: IpoptSettings | None = None,
    plan: TurnPlan | None = None,
    orders: int = ORDERS_TRIED,
    max_solves: int = 60,
    optimizer: TeamOptimizer | None = None,
) -> TeamSearch:
    """The fastest turn plan of ``problem``'s team and its ride (see the module's steps).

    Parameters
    ----------
    problem : Problem
        A problem with a team.
    method, solver : Collocation, IpoptSettings, optional
        For a new :class:`TeamOptimizer` (ignored with ``optimizer``).
    plan : TurnPlan, optional
        Where the search starts (default :func:`pacing.team_optimization.default_plan`).
    orders : int
        Other orders re-solved in step 3 (0: keep the plan's order).
    max_solves : int
        Most NLP solves of the whole search.
    optimizer : TeamOptimizer, optional
        A built optimiser for this squad (its build time is then not counted again).
    """
    check_problem("optimize_team", problem)
    t0 = time.perf_counter()
    optimizer = optimizer or TeamOptimizer(problem, method, solver=solver)
    search = _Search(optimizer, max_solves)
    search.solve(plan or default_plan(problem))
    if search.best is None:  # no search from a failed solve: its ride says why (success False)
        return TeamSearch(
            best=search.last,
            tried=tuple(search.tried),
            build_s=optimizer.build_s,
            wall_s=time.perf_counter() - t0,
        )
    search.turns()
    while search.pull_off():
        search.turns()
    start = search.best
    for other in _orders(optimizer, start, orders):
        search.solve(other)
    if search.best is not start:
        search.turns()
    return TeamSearch(
        best=search.best,
        tried=tuple(search.tried),
        build_s=optimizer.build_s,
        wall_s=time.perf_counter() - t0,
    )
