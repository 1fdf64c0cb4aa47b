"""Team plans solved at once in forked copies of this process, and ahead of the search.

A forked worker holds the built (or compiled) NLP already, so nothing is built again.
:class:`Workers` keeps its processes for a whole search (forking two, one task each and
ending them took 0.10-0.20 s at a load of 11 on two cores, benchmarks/README.md);
:func:`solve_plans` solves one batch. Each worker is a process of its own with a pipe to
this one, so that one can be ended alone: a batch waits for its longest solve, and a worker
that has finished meanwhile solves the plan the search will ask for next (``ahead``,
:func:`pacing.team.ahead.next_plan`); if a batch needs that worker for another plan while
it still solves one ahead, it is ended and forked again. A worker reads its tasks until its
pipe ends: when this process closes it, ends, or dies.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import signal
import warnings
import weakref
from collections.abc import Callable, Collection, Mapping
from typing import Any

from pacing._pool import can_fork as _can_fork
from pacing._pool import quiet_worker
from pacing.problem import Problem, TurnPlan
from pacing.team.optimizer import TeamOptimizer
from pacing.team.result import TeamPacing

__all__ = ["Ahead", "Workers", "solve_plans"]

Ahead = Callable[
    [Mapping[TurnPlan, TeamPacing], Collection[TurnPlan], int, Problem | None], TurnPlan | None
]
"""``(solved, running, workers, problem) -> plan``: the plan to solve on an idle worker, given
the rides had (by plan) and the plans being solved (None: nothing)."""

Task = tuple[TurnPlan, TeamPacing | None]
"""A plan and the ride to warm-start it from (None: the statement's guess)."""

END_WAIT_S = 5.0
"""How long an ended worker is given to stop after SIGTERM before it is killed [s]."""


def _solve(
    optimizer: TeamOptimizer, problem: Problem | None, plan: TurnPlan, start: TeamPacing | None
) -> TeamPacing:
    """``plan``'s ride, warm-started from ``start``'s primal-dual solution if there is one."""
    return optimizer.solve(problem, plan=plan, start=start, warm_start=start is not None)


def _serve(conn: Any, inherited: list[Any], optimizer: TeamOptimizer, problem) -> None:
    """A worker's life: each task received is solved and its ride (or error) sent back.

    ``inherited``: the parent's ends of the pipes, its own and the other workers', which the
    fork copied; closed here, so that the pipe ends when the parent's end does.
    """
    quiet_worker()
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # ended by the parent, whatever it handles
    for end in inherited:
        end.close()
    while True:
        try:
            task = conn.recv()
        except EOFError:  # the parent closed its end, or ended
            return
        try:
            reply: tuple[bool, Any] = (True, _solve(optimizer, problem, *task))
        except Exception as exc:  # raised again in the parent, where a batch wanted it
            reply = (False, exc)
        try:
            conn.send(reply)
        except OSError:  # the parent is gone
            return


class _Process:
    """One forked worker, the parent's end of its pipe, and the task it is solving."""

    def __init__(self, context: Any, pool: Workers):
        self.conn, child = context.Pipe()
        inherited = [self.conn, *(p.conn for p in pool._processes)]
        args = (child, inherited, pool.optimizer, pool.problem)  # copied by the fork, not pickled
        try:
            with warnings.catch_warnings():  # Python 3.12+ warns of threads: daemons only here
                warnings.filterwarnings("ignore", "This process .* is multi-threaded")
                self.process = context.Process(target=_serve, args=args, daemon=True)
                self.process.start()
        except BaseException:
            self.conn.close()
            raise
        finally:
            child.close()
        self.task: Task | None = None
        self.index: int | None = None
        """The batch's index of a warm-started task (a cold one is matched by its plan)."""
        self.ahead = False
        """Whether the task was begun ahead of the search (no batch asked for it)."""

    def send(self, task: Task, index: int | None = None, ahead: bool = False) -> bool:
        """Give the worker ``task``; False if the worker is gone.

        ``index``: a warm start's place in the batch; ``ahead``: no batch asked for it.
        """
        try:
            self.conn.send(task)
        except OSError:
            return False
        self.task, self.index, self.ahead = task, index, ahead
        return True

    def receive(self) -> tuple[bool, Any]:
        """The task's outcome, ``(True, ride)`` or ``(False, error)``; the worker is then idle."""
        try:
            reply = self.conn.recv()
        except EOFError:  # the worker ended (killed, out of memory)
            self.process.join(timeout=END_WAIT_S)
            code = self.process.exitcode
            reply = (False, RuntimeError(f"a team solve's worker process ended (exit code {code})"))
        self.task = None
        return reply

    def end(self) -> None:
        """End the process (SIGTERM, then SIGKILL after :data:`END_WAIT_S`) and close the pipe."""
        self.conn.close()
        self.process.terminate()
        self.process.join(timeout=END_WAIT_S)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.process.close()


def _end_all(processes: list[_Process]) -> None:
    """End every worker of ``processes`` and empty the list (each, even if one is interrupted)."""
    if processes:
        process = processes.pop()
        try:
            process.end()
        finally:
            _end_all(processes)


class Workers:
    """Up to ``workers`` forked processes solving with ``optimizer``, for as long as it is open.

    Use as a context manager; the processes are forked at the first batch of more than one
    plan and ended on leaving (or when the object is collected). With ``workers=1``, or where
    forking is not safe (see :func:`_can_fork`), or when no process can be had, the plans are
    solved one after another in this process; the rides are the same either way. ``problem``:
    the squad solved (default the optimiser's own, :attr:`TeamOptimizer.template`).
    ``ahead`` (:data:`Ahead`): what a worker solves while a batch waits for its other solves;
    a ride solved ahead from the guess is the ride of that plan, kept and given when a batch
    asks for it. A batch that fails (an error, Ctrl-C) ends the workers; the next forks anew.
    """

    def __init__(
        self,
        optimizer: TeamOptimizer,
        workers: int | None = None,
        problem: Problem | None = None,
        ahead: Ahead | None = None,
    ):
        self.optimizer, self.problem, self.ahead = optimizer, problem, ahead
        self.workers = max(1, workers or os.cpu_count() or 1)
        self._processes: list[_Process] = []
        self._failed = False
        self._context: Any = None
        self._ended = weakref.finalize(self, _end_all, self._processes)
        self.solved: dict[TurnPlan, TeamPacing] = {}
        """Every ride solved from the guess, by plan."""
        self.counts = {"ahead": 0, "used": 0, "ended": 0}
        """Plans begun ahead, rides solved ahead that a batch then took, and workers ended
        while solving ahead."""
        self.solved_ahead: set[TurnPlan] = set()
        """Plans whose ride in :attr:`solved` was solved ahead and not yet taken by a batch."""
        self.failed_ahead: set[TurnPlan] = set()
        """Plans whose solve ahead raised: not begun ahead again (a batch asking raises)."""
        self.prepares_warm_start = False
        """Build the warm-start solver before forking (set by a search that warm-starts)."""

    def __enter__(self) -> Workers:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """End the worker processes (if any were forked)."""
        _end_all(self._processes)

    def solve(
        self, plans: list[TurnPlan], starts: list[TeamPacing | None] | None = None
    ) -> list[TeamPacing]:
        """The rides of ``plans``, in their order.

        ``starts``: for each plan a solved ride of this squad to warm-start from (its point
        and multipliers, :attr:`TeamOptimizer.WARM_START_OPTIONS`), or None for the
        statement's guess (default: every plan from the guess).
        """
        tasks = list(zip(plans, starts or [None] * len(plans), strict=True))
        if self._open(len(tasks)):
            try:
                return _Batch(self, tasks).run()
            except BaseException:  # the workers' tasks are no longer this batch's: end them
                self.close()
                raise
        rides = [_solve(self.optimizer, self.problem, *task) for task in tasks]
        for (plan, start), ride in zip(tasks, rides, strict=True):
            if start is None:
                self.solved[plan] = ride
        return rides

    def _open(self, count: int) -> bool:
        """Whether the plans go to forked workers (forked now if ``count`` > 1 and it can)."""
        if self._processes:
            return True
        if count < 2 or self._failed or self.workers < 2 or not _can_fork():
            return False
        if self.prepares_warm_start:  # so that every worker has it
            self.optimizer.prepare_warm_start()
        self._context = multiprocessing.get_context("fork")
        try:
            for _ in range(self.workers):
                self._processes.append(_Process(self._context, self))
        except OSError:  # no process to be had (out of memory, a process limit)
            self.close()
            self._failed = True
            return False
        return True

    def _renew(self, process: _Process, *, ended: bool = False) -> _Process:
        """Fork a worker in the place of ``process`` (``ended``: one solving ahead, ended)."""
        k = self._processes.index(process)
        self._processes.pop(k).end()
        self.counts["ended"] += ended
        self._processes.insert(k, _Process(self._context, self))
        return self._processes[k]


class _Batch:
    """One batch of :meth:`Workers.solve` on the forked workers, with solves ahead."""

    def __init__(self, pool: Workers, tasks: list[Task]):
        self.pool, self.tasks = pool, tasks
        self.rides: list[TeamPacing | None] = [None] * len(tasks)
        self.waiting = list(range(len(tasks)))
        self._take_solved()

    def run(self) -> list[TeamPacing]:
        """The batch's rides: the tasks without one sent, solves ahead while the last run."""
        asked = False  # whether ``ahead`` was asked since the last ride came back
        while any(ride is None for ride in self.rides):
            idle = [p for p in self.pool._processes if p.task is None]
            while self.waiting and idle:
                if self._send(idle[-1], self.waiting.pop(0)):
                    idle.pop()
            if self.waiting:  # every worker busy: end one solving ahead, if one is
                spare = [p for p in self.pool._processes if not self._wanted(p)]
                if spare:
                    self.pool._renew(spare[0], ended=True)
                    continue
            elif idle and not asked:
                asked = self._ahead(idle[0])
            busy = [p for p in self.pool._processes if p.task is not None]
            if not busy:
                raise RuntimeError("a batch of team solves waits for rides no worker solves")
            for conn in multiprocessing.connection.wait([p.conn for p in busy]):
                self._receive(next(p for p in busy if p.conn is conn))
                asked = False
        return [ride for ride in self.rides if ride is not None]

    def _asks_for(self, plan: TurnPlan) -> bool:
        """Whether a task of this batch still waits for ``plan``'s ride from the guess."""
        return any(
            ride is None and p == plan and start is None
            for ride, (p, start) in zip(self.rides, self.tasks, strict=True)
        )

    def _wanted(self, process: _Process) -> bool:
        """Whether this batch waits for ``process``'s task."""
        if process.task is None:
            return False
        plan, start = process.task
        return start is not None or self._asks_for(plan)

    def _give(self, process: _Process, task: Task, index: int | None, ahead: bool) -> None:
        """Send ``task``; a worker found gone (it died idle) is forked again first."""
        args = (task, index, ahead)
        if not (process.send(*args) or self.pool._renew(process).send(*args)):
            raise RuntimeError("a team solve's worker process ended as it was given a plan")

    def _send(self, process: _Process, k: int) -> bool:
        """Give task ``k`` to ``process``; False if its plan is being solved from the guess."""
        plan, start = self.tasks[k]
        cold = {p.task[0] for p in self.pool._processes if p.task and p.task[1] is None}
        if start is None and plan in cold:
            return False  # the same plan twice in a batch, or solved ahead: its ride will do
        self._give(process, self.tasks[k], None if start is None else k, False)
        return True

    def _ahead(self, process: _Process) -> bool:
        """Give ``process`` the plan the search asks for next (True: ``ahead`` was asked)."""
        pool = self.pool
        if pool.ahead is None:
            return True
        running = {p.task[0] for p in pool._processes if p.task is not None}
        running |= pool.failed_ahead  # a failed solve: as one not faster
        plan = pool.ahead(pool.solved, running, pool.workers, pool.problem)
        if plan is not None:
            self._give(process, (plan, None), None, True)
            pool.counts["ahead"] += 1
        return True

    def _receive(self, process: _Process) -> None:
        task, index, ahead = process.task, process.index, process.ahead
        assert task is not None
        ok, value = process.receive()
        wanted = index is not None or self._asks_for(task[0])
        if not ok:
            if wanted:
                raise value
            if not process.process.is_alive():
                self.pool._renew(process)
            self.pool.failed_ahead.add(task[0])  # not begun ahead again; solved if a batch asks
            return
        if index is not None:
            self.rides[index] = value
            return
        self.pool.solved[task[0]] = value
        if ahead:
            self.pool.solved_ahead.add(task[0])
        self._take_solved()

    def _take_solved(self) -> None:
        """Every cold task whose plan has a ride already takes it (solved ahead, or twice)."""
        pool = self.pool
        for k, (plan, start) in enumerate(self.tasks):
            if self.rides[k] is None and start is None and plan in pool.solved:
                self.rides[k] = pool.solved[plan]
                if k in self.waiting:
                    self.waiting.remove(k)
                if plan in pool.solved_ahead:
                    pool.solved_ahead.discard(plan)
                    pool.counts["used"] += 1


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
