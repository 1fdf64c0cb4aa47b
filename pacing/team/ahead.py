"""What an idle worker solves: the plan the team search will ask for next.

The search (:mod:`pacing.team.search`) solves its plans a batch at a time, and a batch waits
for its longest solve while the other worker has finished. Every solve starts from the
statement's guess, so a plan's ride is the same whenever and wherever it is solved, and the
search's steps are a function of the rides it gets back. :func:`next_plan` therefore replays
the whole search against the rides had so far, each plan still being solved taken as not
faster, and stops at the first plan it asks for that is neither: the plan the idle worker
solves ahead (:class:`pacing.team.workers.Workers`). The replay runs the search's own steps,
so it cannot drift from them; the real search then takes that ride when it asks for the
plan, and the plans tried and the ride found are those of a search without it.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Collection, Mapping
from typing import Any

from pacing.problem import TurnPlan
from pacing.team.result import TeamPacing

__all__ = ["next_plan"]


class _Wanted(BaseException):
    """A replay asked for a plan that is neither solved nor being solved.

    A BaseException: no ``except Exception`` of the search's steps takes it for theirs.
    """

    def __init__(self, plan: TurnPlan):
        super().__init__(plan)
        self.plan = plan


class _Replay:
    """A pool that answers a search's batches from rides already had (see :func:`next_plan`).

    ``workers`` and ``problem`` are the real pool's, so that the replayed search forms the
    same batches.
    """

    def __init__(
        self,
        solved: Mapping[TurnPlan, TeamPacing],
        running: Collection[TurnPlan],
        workers: int,
        problem: Any,
    ):
        self.solved, self.running = solved, running
        self.workers, self.problem = workers, problem
        self.prepares_warm_start = False

    def solve(self, plans: list[TurnPlan], starts=None) -> list[TeamPacing | None]:
        """Each plan's ride, None for one being solved; :class:`_Wanted` at the first other.

        Every plan starts from the statement's guess (``starts`` all None: the search
        replayed does not warm-start, :data:`pacing.team.search.WARM_WITHIN`).
        """
        out: list[TeamPacing | None] = []
        for plan in plans:
            if plan in self.solved:
                out.append(self.solved[plan])
            elif plan in self.running:
                out.append(None)
            else:
                raise _Wanted(plan)
        return out


def next_plan(
    steps: Callable[[Any], Any],
    solved: Mapping[TurnPlan, TeamPacing],
    running: Collection[TurnPlan],
    workers: int,
    problem: Any,
) -> TurnPlan | None:
    """The first plan ``steps`` asks for that is neither in ``solved`` nor in ``running``.

    ``steps(pool)`` runs the whole search with ``pool`` (its ``solve(plans, starts)``);
    here with a replay that answers from ``solved`` and takes each plan of ``running`` as
    not faster (a plan being solved). None if the search would end first, or if the replay
    fails (the search itself then meets the same error, where it counts); its warnings are
    the search's to give, not the replay's.
    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            steps(_Replay(solved, running, workers, problem))
    except _Wanted as wanted:
        return wanted.plan
    except Exception:  # a guess of what to solve ahead: never an error of the search's
        return None
    return None
