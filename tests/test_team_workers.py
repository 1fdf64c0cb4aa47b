"""The team search's workers: plans solved at once, and ahead on an idle worker (issue 29, item 4).

A stand-in optimiser answers each plan after a delay the plan names, so that which worker
is idle when is set by the test, not by IPOPT; the search itself, ahead and not, is tested on
the 2 km squad in test_team_warm.py.
"""

import gc
import os
import signal
import sys
import time
from dataclasses import dataclass

import pytest

from pacing.problem import TurnPlan
from pacing.team import workers
from pacing.team.workers import Workers

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="the workers are forked on Linux only"
)


@dataclass(frozen=True)
class Ride:
    plan: TurnPlan
    pid: int
    tag: str = ""
    warm: bool = False
    success: bool = True


class StandIn:
    """Solves a plan of turns ``(k,)`` in ``k`` hundredths of a second (``(999,)``: never
    ends; ``(13,)``: raises; ``(66,)``: the worker dies); its rides carry ``tag``."""

    def __init__(self, tag=""):
        self.tag = tag

    def solve(self, problem, *, plan, start, warm_start):
        (k,) = plan.turns
        if k == 13:
            raise ValueError("plan 13 cannot be ridden")
        if k == 66:
            os._exit(3)
        time.sleep(k / 100)
        return Ride(plan, os.getpid(), self.tag, warm_start)


def plan(k):
    return TurnPlan((0, 1, 2, 3), (k,))


def always(*plans):
    """An ``ahead`` that asks for the first of ``plans`` neither solved nor being solved."""

    def ahead(solved, running, count, problem):
        return next((p for p in plans if p not in solved and p not in running), None)

    return ahead


def test_an_idle_worker_solves_ahead_and_the_next_batch_takes_its_ride():
    with Workers(StandIn(), 2, ahead=always(plan(5))) as pool:
        first = pool.solve([plan(1), plan(30)])  # one worker idles while plan 30 is solved
        assert [r.plan for r in first] == [plan(1), plan(30)]
        assert pool.counts["ahead"] == 1
        (ride,) = pool.solve([plan(5)])
        assert ride.plan == plan(5) and ride is pool.solved[plan(5)]
        assert pool.counts == {"ahead": 1, "used": 1, "ended": 0}
        assert len({r.pid for r in first}) == 2  # the batch's plans in two processes


def test_a_batch_waits_for_a_plan_still_being_solved_ahead():
    with Workers(StandIn(), 2, ahead=always(plan(40))) as pool:
        pool.solve([plan(1), plan(2)])  # plan 40 begun when plan 1 is done
        (ride,) = pool.solve([plan(40)])  # asked while it is solved: not sent again
        assert ride.plan == plan(40)
        assert pool.counts == {"ahead": 1, "used": 1, "ended": 0}


def test_a_worker_solving_ahead_what_no_batch_wants_is_ended_for_one_that_does():
    with Workers(StandIn(), 2, ahead=always(plan(999))) as pool:
        pool.solve([plan(1), plan(2)])
        started = time.perf_counter()
        rides = pool.solve([plan(3), plan(4)])  # both workers wanted: plan 999's is ended
        assert time.perf_counter() - started < 5
        assert [r.plan for r in rides] == [plan(3), plan(4)]
        assert pool.counts["ended"] >= 1 and pool.counts["used"] == 0


def test_an_error_in_a_plan_a_batch_wants_is_raised_and_one_solved_ahead_is_not():
    with Workers(StandIn(), 2, ahead=always(plan(13))) as pool:
        rides = pool.solve([plan(1), plan(20)])  # plan 13 raises ahead: nothing said
        assert [r.plan for r in rides] == [plan(1), plan(20)]
        with pytest.raises(ValueError, match="plan 13 cannot be ridden"):
            pool.solve([plan(2), plan(13)])


def test_a_worker_that_dies_on_a_wanted_plan_is_an_error_that_says_so():
    ended = pytest.raises(RuntimeError, match=r"worker process ended \(exit code 3\)")
    with Workers(StandIn(), 2) as pool, ended:
        pool.solve([plan(1), plan(66)])


def test_the_same_plan_twice_in_a_batch_is_solved_once():
    with Workers(StandIn(), 2) as pool:
        rides = pool.solve([plan(10), plan(10), plan(2)])
        assert [r.plan for r in rides] == [plan(10), plan(10), plan(2)]
        assert rides[0] is rides[1]


def _gone(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_workers_end_with_the_context_and_leave_nothing_running():
    with Workers(StandIn(), 2, ahead=always(plan(999))) as pool:
        pool.solve([plan(1), plan(2)])
        pids = [p.process.pid for p in pool._processes]
    assert all(_gone(pid) for pid in pids)


def test_workers_end_when_the_pool_is_dropped_without_closing():
    pool = Workers(StandIn(), 2)
    pool.solve([plan(1), plan(2)])
    pids = [p.process.pid for p in pool._processes]
    del pool
    gc.collect()
    assert all(_gone(pid) for pid in pids)


def test_a_worker_ends_when_its_pipe_ends_though_its_siblings_hold_theirs():
    # each worker closes the ends of the pipes it inherited, its siblings' and its own
    with Workers(StandIn(), 2) as pool:
        pool.solve([plan(1), plan(2)])
        first = pool._processes[0]
        first.conn.close()
        first.process.join(timeout=10)
        assert first.process.exitcode == 0


def test_workers_end_though_the_parent_handles_sigterm(monkeypatch):
    previous = signal.signal(signal.SIGTERM, lambda *_: None)
    try:
        with Workers(StandIn(), 2, ahead=always(plan(999))) as pool:
            pool.solve([plan(1), plan(2)])
            started = time.perf_counter()
        assert time.perf_counter() - started < workers.END_WAIT_S
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_a_plan_warm_started_and_from_the_guess_in_one_batch_gets_both_rides():
    start = Ride(plan(5), 0)
    with Workers(StandIn(), 2) as pool:
        warm, cold = pool.solve([plan(5), plan(5)], [start, None])
    assert (warm.plan, warm.warm) == (plan(5), True)
    assert (cold.plan, cold.warm) == (plan(5), False)


def test_workers_serve_the_next_batch_after_one_that_failed():
    with Workers(StandIn(), 2) as pool:
        with pytest.raises(ValueError, match="plan 13"):
            pool.solve([plan(30), plan(13)])
        rides = pool.solve([plan(4), plan(5)])
    assert [r.plan for r in rides] == [plan(4), plan(5)]


def test_a_worker_forked_again_solves_with_its_own_pool_s_optimiser():
    with Workers(StandIn("one"), 2, ahead=always(plan(999))) as one:
        one.solve([plan(1), plan(2)])  # plan 999 begun ahead
        with Workers(StandIn("other"), 2) as other:
            other.solve([plan(1), plan(2)])
        rides = one.solve([plan(3), plan(4)])  # the worker solving 999 is forked again
        assert one.counts["ended"] >= 1
    assert {r.tag for r in rides} == {"one"}


def test_a_worker_that_died_idle_is_forked_again_for_the_next_batch():
    with Workers(StandIn(), 2) as pool:
        pool.solve([plan(1), plan(2)])
        dead = pool._processes[0].process
        os.kill(dead.pid, signal.SIGKILL)
        dead.join()
        rides = pool.solve([plan(3), plan(4)])
    assert [r.plan for r in rides] == [plan(3), plan(4)]


def test_one_worker_solves_in_this_process_and_never_ahead():
    with Workers(StandIn(), 1, ahead=always(plan(5))) as pool:
        rides = pool.solve([plan(1), plan(2)])
    assert {r.pid for r in rides} == {os.getpid()}
    assert pool.counts["ahead"] == 0
