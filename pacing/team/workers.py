"""Team plans solved at once in forked copies of this process.

A forked worker holds the built (or compiled) NLP already, so nothing is built again.
:class:`Workers` keeps one pool for a whole search (forking a pool of two, one task each and
ending it took 0.10-0.20 s at a load of 11 on two cores, benchmarks/README.md);
:func:`solve_plans` solves one batch.
"""

from __future__ import annotations

import multiprocessing
import os
import warnings
from typing import Any

from pacing._pool import can_fork as _can_fork
from pacing._pool import quiet_worker
from pacing.problem import Problem, TurnPlan
from pacing.team.optimizer import TeamOptimizer
from pacing.team.result import TeamPacing

__all__ = ["Workers", "solve_plans"]

_FORKED: list[tuple[TeamOptimizer, Problem | None]] = []
"""The optimiser a forked worker solves with (the parent's, copied), and the problem."""


def _solve_forked(task: tuple[TurnPlan, TeamPacing | None]) -> TeamPacing:
    optimizer, problem = _FORKED[0]
    return _solve(optimizer, problem, *task)


def _solve(
    optimizer: TeamOptimizer, problem: Problem | None, plan: TurnPlan, start: TeamPacing | None
) -> TeamPacing:
    """``plan``'s ride, warm-started from ``start``'s primal-dual solution if there is one."""
    return optimizer.solve(problem, plan=plan, start=start, warm_start=start is not None)


class Workers:
    """Up to ``workers`` forked processes solving with ``optimizer``, for as long as it is open.

    Use as a context manager; the pool is forked at the first batch of more than one plan
    and ended on leaving. With ``workers=1``, or where forking is not safe (see
    :func:`_can_fork`), or when no process can be had, the plans are solved one after
    another in this process; the rides are the same either way. ``problem``: the squad
    solved (default the optimiser's own, :attr:`TeamOptimizer.template`).
    """

    def __init__(
        self, optimizer: TeamOptimizer, workers: int | None = None, problem: Problem | None = None
    ):
        self.optimizer, self.problem = optimizer, problem
        self.workers = max(1, workers or os.cpu_count() or 1)
        self._pool: Any = None
        self._failed = False
        self.prepares_warm_start = False
        """Build the warm-start solver before forking (set by a search that warm-starts)."""

    def __enter__(self) -> Workers:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """End the pool (if one was forked)."""
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None
            _FORKED.clear()

    def solve(
        self, plans: list[TurnPlan], starts: list[TeamPacing | None] | None = None
    ) -> list[TeamPacing]:
        """The rides of ``plans``, in their order.

        ``starts``: for each plan a solved ride of this squad to warm-start from (its point
        and multipliers, :attr:`TeamOptimizer.WARM_START_OPTIONS`), or None for the
        statement's guess (default: every plan from the guess).
        """
        tasks = list(zip(plans, starts or [None] * len(plans), strict=True))
        pool = self._open() if len(plans) > 1 else None
        if pool is None:
            return [_solve(self.optimizer, self.problem, *task) for task in tasks]
        return pool.map(_solve_forked, tasks, chunksize=1)

    def _open(self):
        """The pool, forked on first use; None where it cannot be."""
        if self._pool is not None or self._failed or self.workers < 2 or not _can_fork():
            return self._pool
        if self.prepares_warm_start:  # so that every worker has it
            self.optimizer.prepare_warm_start()
        _FORKED[:] = [(self.optimizer, self.problem)]
        context = multiprocessing.get_context("fork")
        try:
            with warnings.catch_warnings():  # Python 3.12+ warns of threads: daemons only here
                warnings.filterwarnings("ignore", "This process .* is multi-threaded")
                self._pool = context.Pool(self.workers, quiet_worker)
        except OSError:  # no process to be had (out of memory, a process limit)
            _FORKED.clear()
            self._failed = True
        return self._pool


def solve_plans(
    optimizer: TeamOptimizer, plans: list[TurnPlan], workers: int | None = None
) -> list[TeamPacing]:
    """The rides of ``plans``, solved at once in forked copies of this process if it can.

    With one plan, ``workers=1``, or where forking is not safe (not Linux, a pool's worker,
    called from another thread than the main one, or with other threads that are not
    daemons), the plans are solved one after another; the rides are the same either way. A
    forked solve leaves the optimiser's :attr:`TeamOptimizer.plan` and its warm start as
    they were.

    Parameters
    ----------
    optimizer : TeamOptimizer
        The squad's optimiser.
    plans : list of TurnPlan
        The plans to solve.
    workers : int, optional
        Processes at once (default: one per core).
    """
    count = min(len(plans), workers or os.cpu_count() or 1)
    with Workers(optimizer, count) as pool:
        return pool.solve(plans)
