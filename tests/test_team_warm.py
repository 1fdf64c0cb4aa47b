"""The team search's warm starts, its batches and its solves ahead (issue 29, item 4; issue 23,
item 7)."""

import pytest
import test_team_search

from pacing.team.moves import change_moves, end_moves
from pacing.team.search import BATCH, optimize_team
from pacing.team.workers import Workers

short = test_team_search.short  # the fixture: the 2 km squad and its default plan, solved


def test_a_warm_start_from_a_neighbour_finds_the_cold_start_s_finish(short):
    _, optimizer, ride = short
    for plan in (change_moves(ride.plan)[1][2], end_moves(ride.plan)[0]):
        cold = optimizer.solve(plan=plan)
        warm = optimizer.solve(plan=plan, start=ride, warm_start=True)
        assert cold.success and warm.success
        # 1e-6 s: both converged to IPOPT's tolerance (1e-6) on the same NLP
        assert warm.finish_time_s == pytest.approx(cold.finish_time_s, abs=1e-6)


def test_warm_started_plans_solved_at_once_are_those_solved_one_after_another(short):
    _, optimizer, ride = short
    plans = [change_moves(ride.plan)[0][2], end_moves(ride.plan)[0]]
    rides = {}
    for workers in (2, 1):
        with Workers(optimizer, workers) as pool:
            pool.prepares_warm_start = True
            rides[workers] = pool.solve(plans, [ride, None])
    assert [r.plan for r in rides[2]] == plans
    assert [r.finish_time_s for r in rides[2]] == [r.finish_time_s for r in rides[1]]


@pytest.fixture(scope="module")
def two(short):
    """The 2 km squad's search on two workers, with its progress reports."""
    problem, optimizer, _ = short
    reports = []
    search = optimize_team(problem, optimizer=optimizer, workers=2, progress=reports.append)
    return search, reports


def test_solving_ahead_leaves_the_plans_tried_and_the_ride_found_as_they_are(short, two):
    problem, optimizer, _ = short
    search, _ = two
    alone = optimize_team(problem, optimizer=optimizer, workers=1)
    assert search.tried == alone.tried  # the same plans in the same order, to the last bit
    assert search.best.finish_time_s == alone.best.finish_time_s
    begun, taken = search.ahead
    assert 1 <= taken <= begun  # the idle worker solved ahead, and some of it was asked for
    assert alone.ahead == (0, 0)


def test_every_batch_of_the_search_fills_both_workers(two):
    search, reports = two
    solved = [r.solved for r in reports]
    sizes = [b - a for a, b in zip([0, *solved[:-2]], solved[:-1], strict=True)]
    assert len(sizes) == search.batches and sum(sizes) == search.solves
    # the first batch: the first plan and the three regular seeds; then two a batch (a short
    # batch is filled with the plans the search would solve next), but the search's last
    # batch may hold what is left of its budget or of the plans to try
    assert sizes[0] == 4
    assert all(size == BATCH for size in sizes[1:-1]), sizes


def test_a_long_team_race_starts_from_the_guess_not_a_coarse_mesh(short, monkeypatch):
    # A team's statement has no coarse mesh: a cold solve of a team race longer than a long
    # single rider's race (pacing.optimal.warm.COARSE_START_FROM_M) starts from its guess.
    from pacing.optimal import warm

    _, optimizer, ride = short
    monkeypatch.setattr(warm, "COARSE_START_FROM_M", 500.0)  # as if the 2 km were long
    again = optimizer.solve(plan=ride.plan, warm_start=False)
    assert again.success
    assert again.finish_time_s == pytest.approx(ride.finish_time_s, abs=1e-6)
