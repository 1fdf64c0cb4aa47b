"""The team pursuit's plan search, forward simulation and sensitivities."""

import dataclasses
import io
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

import pacing
from pacing.cli._progress import SearchMeter
from pacing.optimal.collocation import Collocation
from pacing.optimal.optimizer import IpoptSettings
from pacing.problem import Team, TurnPlan
from pacing.team.moves import end_moves, pull_off_moves, split_merge_moves
from pacing.team.optimizer import TeamOptimizer, default_plan, start_order, with_drafting
from pacing.team.permuted import as_listed, permuted_start, renamed
from pacing.team.schedule import plan_from_laps
from pacing.team.search import (
    SearchProgress,
    _can_fork,
    _orders,
    canonical_squad,
    change_moves,
    first_order_gain,
    optimize_team,
    periodic_plan,
    plan_shape,
    solve_plans,
    transfer_moves,
)
from pacing.team.sensitivity import team_sensitivities
from pacing.team.simulation import replay_optimum, simulate_team
from pacing.team.statement import team_layout

FAST = IpoptSettings(pivot_order="amd", compile="no", expand=True)  # the VM, expanded: no compile
MESH = Collocation(intervals=16)


@pytest.fixture(scope="module")
def short():
    problem = pacing.load_problem("team-pursuit", ["event.distance_m=2000"])
    optimizer = TeamOptimizer(problem, MESH, solver=FAST)
    return problem, optimizer, optimizer.solve(plan=default_plan(problem))


def test_replay_of_the_optimum_finishes_within_five_hundredths(short):
    _, _, ride = short
    replay = replay_optimum(ride)
    assert replay.finished
    assert replay.finish_time_s == pytest.approx(ride.finish_time_s, abs=0.05)
    for ridden, planned in zip(replay.riders, ride.riders, strict=True):
        assert ridden.w_prime_min_j == pytest.approx(planned.w_prime_min_j, abs=300)


def test_a_coach_schedule_is_checked_against_each_rider_w_prime(short):
    problem, _, ride = short
    laps = [1.5, 1, 1, 1, 1, 1, 1, 0.5]  # ends at bend exits 1.42, 2.42, ... laps; 8 laps
    plan = plan_from_laps(
        problem, [(n, k, i == 3) for i, (n, k) in enumerate(zip("ABCDABCA", laps, strict=True))]
    )
    assert plan == TurnPlan((0, 1, 2, 3), (3, 2, 2, 2, 2, 2, 2, 2), pull_off=3)
    easy = simulate_team(problem, plan, speed_kmh=50.0)
    assert easy.finished and all(r.w_prime_min_j > 0 for r in easy.riders)
    # faster than the optimum's half laps all the way: someone runs out of W'
    splits = np.diff([0.0, *(s.time_s for s in ride.splits)])
    hard = simulate_team(problem, plan, half_lap_times_s=0.97 * splits)
    assert min(r.w_prime_min_j for r in hard.riders) < 0
    assert any(r.empty_at_m is not None for r in hard.riders)


def test_a_simulated_team_ride_has_its_finish_split_on_the_line(short):
    # the series ends on the line interpolated across it, not clamped to the last sample
    # before it (which left the finish's split out of the schedule)
    problem, _, _ = short
    ride = simulate_team(problem, default_plan(problem), speed_kmh=55.0)
    finish = problem.event.distance_m
    assert ride.series["distance_m"][-1] == finish
    assert ride.splits[-1].distance_m == pytest.approx(finish)
    assert ride.splits[-1].time_s == pytest.approx(ride.finish_time_s, abs=1e-9)
    assert len(ride.splits) == round(2 * finish / problem.velodrome.lap_length_m)


def test_schedule_that_breaks_the_rotation_is_refused(short):
    problem, _, _ = short
    with pytest.raises(ValueError, match="turn 3: A cannot lead; in rotation the line is C"):
        plan_from_laps(problem, [("A", 1.5, False), ("B", 1, False), ("A", 5.5, False)])
    with pytest.raises(ValueError, match="exactly one of"):
        simulate_team(problem, default_plan(problem))


def test_sensitivities_match_re_solved_differences(short):
    problem, optimizer, ride = short
    rows = {(r.who, r.parameter): r for r in team_sensitivities(ride)}
    a = problem.team.riders[0]
    faster = dataclasses.replace(a, rider=dataclasses.replace(a.rider, cda_m2=0.198))
    changed = dataclasses.replace(
        problem, team=dataclasses.replace(problem.team, riders=(faster, *problem.team.riders[1:]))
    )
    moved = optimizer.solve(changed, plan=ride.plan).finish_time_s - ride.finish_time_s
    assert moved == pytest.approx(rows[("A", "cda_m2")].dT_dp * -0.002, rel=0.05)
    factors = list(problem.team.drafting.factors)
    factors[2] += 0.01  # positions 3 and 4 together
    factors[3] += 0.01
    drafted = optimizer.solve(with_drafting(problem, tuple(factors)), plan=ride.plan)
    predicted = 0.01 * (rows[("drafting", "factor2")].dT_dp + rows[("drafting", "factor3")].dT_dp)
    assert drafted.finish_time_s - ride.finish_time_s == pytest.approx(predicted, rel=0.05)


def test_first_order_gain_of_moving_a_change_is_close(short):
    _, optimizer, ride = short
    _, _, plan = change_moves(ride.plan)[1]
    estimate = first_order_gain(optimizer, ride, plan)
    actual = optimizer.solve(plan=plan).finish_time_s - ride.finish_time_s
    assert estimate == pytest.approx(actual, rel=0.2, abs=0.02)
    optimizer.solve(plan=ride.plan)  # leave the module's optimiser as it was


def test_regular_plans_by_hand():
    # A, B, C a lap (2 segments) a turn, D one and a half, A's first turn a lap: a rotation
    # is 9 segments, so D's third turn ends at 27, where D is to pull off; 3 laps are left
    plan = periodic_plan((0, 1, 2, 3), 2, (2, 2, 2, 3), 33, pull_off=(3, 27))
    assert plan == TurnPlan((0, 1, 2, 3), (2, 2, 2, 3) * 3 + (2, 2, 2), pull_off=11)
    assert plan.leaders()[11] == 3
    # D's turns end at 8, 16, 24: 16 and 24 are as near 20, the earlier is taken
    assert periodic_plan((0, 1, 2, 3), 2, (2,) * 4, 33, pull_off=(3, 20)).pull_off == 7
    # two riders, B starting: 3, then A 1, B 2, A 1 (cut at the finish's 7)
    assert periodic_plan((1, 0), 3, (1, 2), 7).turns == (3, 1, 2, 1)
    # the default plan is the regular plan of a first turn of 3 and one-lap turns
    problem = pacing.load_problem("team-pursuit")
    start = default_plan(problem)
    first, lengths = plan_shape(start)
    assert (first, lengths) == (3, (2, 2, 2, 2))
    at = (start.leaders()[start.pull_off], sum(start.turns[: start.pull_off + 1]))
    assert periodic_plan(start.order, first, lengths, 33, at) == start


def test_a_pull_off_late_in_the_race_is_kept():
    # D's turns end at 8, 16, 24; their next would end the race (30): D pulls off at 24,
    # not at a turn that ends the race, though 29 is nearer to it
    plan = periodic_plan((0, 1, 2, 3), 2, (2,) * 4, 30, pull_off=(3, 29))
    assert plan == TurnPlan((0, 1, 2, 3), (2,) * 15, pull_off=11)


@pytest.mark.parametrize(
    ("first", "lengths"), [(0, (2, 2, 2, 2)), (2, (2, 0, 2, 2)), (2, (2, 2, 2))]
)
def test_a_regular_plan_needs_turns_of_a_segment_and_one_length_a_rider(first, lengths):
    with pytest.raises(ValueError, match="a regular plan needs a first turn and one length"):
        periodic_plan((0, 1, 2, 3), first, lengths, 33)


def test_plan_shape_takes_each_riders_commonest_turn():
    # leaders A B C D A B C D ...: A's inner turns 1, 1, 2; D's 3, 3, 2 (its last excluded)
    plan = TurnPlan((0, 1, 2, 3), (3, 2, 2, 3, 1, 2, 2, 3, 1, 2, 2, 2, 2, 2, 2, 2))
    assert plan_shape(plan) == (3, (1, 2, 2, 3))


def test_transfer_moves_give_one_segment_from_a_turn_to_another():
    plan = TurnPlan((0, 1, 2), (2, 1, 3), pull_off=None)
    moves = transfer_moves(plan)
    # turns 0 and 2 may give a segment to either other turn; turn 1 has none to give
    assert sorted(q.turns for q in moves) == [(1, 1, 4), (1, 2, 3), (2, 2, 2), (3, 1, 2)]
    assert all(q.order == plan.order and q.pull_off == plan.pull_off for q in moves)
    # between neighbours, a transfer is one change moved
    assert {q.turns for _, _, q in change_moves(plan)} <= {q.turns for q in moves}


def test_rotations_group_the_turns_in_which_each_rider_leads_once():
    # four in the line for two rotations (the third rider pulls off in the second), then
    # three, cut short by the finish
    plan = TurnPlan((0, 1, 2, 3), (3, 2, 2, 2, 1, 1, 2, 2, 2), pull_off=6)
    assert plan.rotations() == ((3, 2, 2, 2), (1, 1, 2, 2), (2,))
    assert TurnPlan((1, 0), (3, 1, 2)).rotations() == ((3, 1), (2,))
    # a pull-off at a rotation's last turn: the next rotation has three riders
    plan = TurnPlan((0, 1, 2, 3), (2, 2, 2, 2, 2, 2, 2, 1), pull_off=3)
    assert plan.rotations() == ((2, 2, 2, 2), (2, 2, 2), (1,))


def test_the_start_is_strongest_first_whatever_the_file_order():
    problem = pacing.load_problem("team-pursuit")
    names = problem.team.names
    # CP 411 W; 407 W with 30 kJ; 407 W with 27.2 kJ; 403 W
    assert [names[i] for i in start_order(problem)] == ["A", "C", "B", "D"]
    team = problem.team
    # the same CP and W': the tie is broken by the other values (the lighter rider first)
    heavy = dataclasses.replace(
        team.riders[1], name="H", rider=dataclasses.replace(team.riders[1].rider, mass_kg=90.0)
    )
    tied = dataclasses.replace(
        problem, team=dataclasses.replace(team, riders=(heavy, team.riders[1]), finishers=2)
    )
    assert start_order(tied) == (1, 0)
    backwards = dataclasses.replace(
        problem, team=dataclasses.replace(team, riders=team.riders[::-1])
    )
    leaders = [backwards.team.names[i] for i in default_plan(backwards).leaders()]
    assert leaders == [names[i] for i in default_plan(problem).leaders()]


def test_a_permuted_squad_is_searched_to_the_same_plan():
    problem = pacing.load_problem("team-pursuit", ["event.distance_m=2000"])
    team = problem.team
    shuffled = dataclasses.replace(
        problem, team=dataclasses.replace(team, riders=tuple(team.riders[k] for k in (2, 0, 3, 1)))
    )
    found = [
        optimize_team(p, MESH, solver=FAST, orders=0, max_solves=8) for p in (problem, shuffled)
    ]
    assert [t for _, t in found[1].tried] == pytest.approx([t for _, t in found[0].tried], abs=1e-6)
    ride, same = (f.best for f in found)
    assert [(t.rider, t.from_m, t.to_m) for t in same.turns] == [
        (t.rider, t.from_m, t.to_m) for t in ride.turns
    ]


@pytest.mark.parametrize("finishers", [3, 4])
def test_identical_riders_get_equal_turns_in_every_rotation(finishers):
    base = pacing.load_problem("team-pursuit", ["event.distance_m=2000"])
    copies = tuple(dataclasses.replace(base.team.riders[1], name=n) for n in "WXYZ")
    team = dataclasses.replace(base.team, riders=copies, finishers=finishers)
    # a lopsided start (turns of half a lap to two and a half laps), so the search must move
    lopsided = TurnPlan((0, 1, 2, 3), (5, 1, 1, 2, 2, 3, 1, 2), 5 if finishers == 3 else None)
    problem = dataclasses.replace(base, team=team)
    search = optimize_team(problem, MESH, solver=FAST, plan=lopsided, max_solves=20)
    assert search.solves < 20  # the search ended by itself
    assert search.best.finish_time_s < search.tried[0][1] - 1.0
    # Identical riders need not get equal turns: the first turn holds the start and the
    # last rotation runs into the finish (with the measured drafting and the change's work,
    # 2 km ends on turns (4, 3, 3, 5) then 2). So the check is that unequal turns win on
    # time: the best plan's rotations evened out (every turn within one segment of the
    # others', the odd segments first or last) solve no faster.
    best = search.best.plan
    riders = len(best.order)
    evened = []
    for first in (True, False):
        turns = []
        for r in best.rotations():
            if len(r) < riders:
                turns += r
                continue
            base, odd = divmod(sum(r), riders)
            extra = [1] * odd + [0] * (riders - odd)
            turns += [base + e for e in (extra if first else extra[::-1])]
        evened.append(TurnPlan(best.order, tuple(turns), best.pull_off))
    optimizer = TeamOptimizer(problem, MESH, solver=FAST)
    for plan in dict.fromkeys(evened):
        if plan != best:
            ride = optimizer.solve(plan=plan)
            assert ride.success
            assert ride.finish_time_s >= search.best.finish_time_s - 1e-6, plan


def test_plans_solved_at_once_are_the_plans_solved_one_after_another(short):
    _, optimizer, ride = short
    plans = [ride.plan, change_moves(ride.plan)[0][2]]
    assert _can_fork() or not sys.platform.startswith("linux")  # so the workers are forked
    together = solve_plans(optimizer, plans, workers=2)
    alone = solve_plans(optimizer, plans, workers=1)
    assert [r.plan for r in together] == plans
    assert [r.finish_time_s for r in together] == [r.finish_time_s for r in alone]
    assert together[0].finish_time_s == ride.finish_time_s


def test_orders_that_swap_identical_riders_are_not_tried_again(short):
    problem, optimizer, ride = short
    team = problem.team
    copies = tuple(dataclasses.replace(team.riders[0], name=n) for n in "ABCD")
    twins = (*copies[:2], *team.riders[2:])
    for members, distinct in ((team.riders, 24), (twins, 12), (copies, 1)):
        squad = dataclasses.replace(problem, team=dataclasses.replace(team, riders=members))
        relabelled = dataclasses.replace(ride, problem=squad)
        # every other order that is another race: 4!, 4!/2! or 1 in all
        assert len(_orders(optimizer, relabelled, 100)) == distinct - 1


def test_a_stronger_rider_leads_longer():
    base = pacing.load_problem("team-pursuit", ["event.distance_m=2000"])
    member = base.team.riders[1]
    strong = dataclasses.replace(
        member, name="S", rider=dataclasses.replace(member.rider, cp_w=460.0, w_prime_j=32000.0)
    )
    others = tuple(dataclasses.replace(member, name=n) for n in "XYZ")
    problem = dataclasses.replace(base, team=Team((strong, *others)))
    # a budget the multi-start search ends within (34 solves), not one that cuts it short
    search = optimize_team(problem, MESH, solver=FAST, orders=0, max_solves=60)
    assert search.solves < 60
    best = search.best
    led = {n: 0.0 for n in problem.team.names}
    for turn in best.turns:
        led[turn.rider] += turn.to_m - turn.from_m
    assert led["S"] > max(led[n] for n in "XYZ")
    assert best.finish_time_s <= search.tried[0][1]
    # the strong rider's W' is spent (Pugh et al. 2022: 104 % used in races); a follower
    # may reach the line with W' left: the line rides at the leader's speed, and a change to
    # let them lead costs the line 2.1 m and the leaver 800 J (docs/TEAM.md, "The end of
    # the race")
    (s,) = [r for r in best.riders if r.name == "S"]
    assert s.w_prime_min_j < 0.03 * s.w_prime_j


# --- the multi-start search (issue 23, items 3 and 5) -------------------------------------


@pytest.fixture(scope="module")
def searched(short):
    """The 2 km squad's whole search, with every progress report it made."""
    problem, optimizer, _ = short
    reports = []
    search = optimize_team(problem, optimizer=optimizer, progress=reports.append)
    return problem, optimizer, search, reports


def _varied_plans(problem, best):
    """At least 20 plans unlike the search's best, chosen to cover what a coach might ride.

    Regular plans of 1 to 3-lap turns (2 to 6 segments) with and without a pull-off; the
    best plan's turns in other orders (the reverse and each rotation of the line); the best
    plan with the pull-off after other turns; irregular plans (lengths of 1 to 6 segments
    drawn with a fixed seed, so the set is the same at every run).
    """
    segments = sum(best.plan.turns)
    line = best.plan.order
    plans = [periodic_plan(line, n, (n,) * 4, segments) for n in range(2, 7)]
    plans += [periodic_plan(line, n, (n,) * 4, segments, (line[-1], segments * 3 // 4))
              for n in (2, 3, 4)]  # fmt: skip
    plans += [periodic_plan(line, 3, (2, 3, 4, 5), segments)]
    orders = [line[::-1], *(line[k:] + line[:k] for k in (1, 2, 3))]
    plans += [TurnPlan(o, best.plan.turns, best.plan.pull_off) for o in orders]
    n = len(best.plan.turns)
    plans += [TurnPlan(line, best.plan.turns, k) for k in (0, n // 2, n - 2)]
    rng = np.random.default_rng(23)
    while len(plans) < 24:
        turns = []
        while sum(turns) < segments:
            turns.append(int(min(rng.integers(1, 7), segments - sum(turns))))
        plans.append(TurnPlan(tuple(int(i) for i in rng.permutation(4)), tuple(turns)))
    return [p for p in dict.fromkeys(plans) if p != best.plan]


def test_no_plan_of_a_varied_set_beats_the_search(searched):
    problem, optimizer, search, _ = searched
    best = search.best
    plans = _varied_plans(problem, best)
    assert len(plans) >= 20
    rides = solve_plans(optimizer, plans, workers=2)
    times = [r.finish_time_s for r in rides if r.success]
    assert len(times) >= 20
    # 1 ms: the search counts a plan faster only by more (MIN_GAIN_S)
    assert min(times) > best.finish_time_s - 1e-3


def test_the_search_reports_its_progress_after_every_batch(searched):
    _, _, search, reports = searched
    assert len(reports) == search.batches + 1  # and once at the end
    solved = [r.solved for r in reports]
    assert solved == sorted(solved) and solved[-1] == search.solves
    best = [r.best_s for r in reports]
    assert best == sorted(best, reverse=True)
    # the search's best; the ride returned is that plan solved again for the squad in its
    # file's order (the same NLP with the riders' entries permuted)
    assert best[-1] == pytest.approx(search.best.finish_time_s, abs=1e-6)
    assert reports[-1].stage == "done" and reports[-1].remaining_s == 0
    assert {r.stage for r in reports[:-1]} <= {"starts", "turns", "orders"}
    elapsed = [r.elapsed_s for r in reports]
    assert elapsed == sorted(elapsed) and elapsed[-1] <= search.wall_s


def test_a_permuted_squad_finds_the_same_plan_by_name(searched):
    problem, optimizer, search, _ = searched
    team = problem.team
    shuffled = dataclasses.replace(
        problem, team=dataclasses.replace(team, riders=tuple(team.riders[k] for k in (3, 1, 0, 2)))
    )
    other = optimize_team(shuffled, optimizer=optimizer).best

    def named(ride):
        names = ride.problem.team.names
        return [names[i] for i in ride.plan.leaders()], ride.plan.turns, ride.plan.pull_off

    assert named(other) == named(search.best)
    assert other.finish_time_s == pytest.approx(search.best.finish_time_s, abs=1e-6)


def test_splits_and_merges_by_hand():
    plan = TurnPlan((0, 1, 2, 3), (3, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2), pull_off=11)
    ends = end_moves(plan)
    # the last turn split (1 + 1), and the last two merged into a turn of four
    assert [q.turns[-3:] for q in ends] == [(2, 1, 1), (2, 2, 4)]
    assert all(q.pull_off == 11 for q in ends)
    both = split_merge_moves(TurnPlan((0, 1, 2, 3), (4, 4, 4, 4, 4, 4, 4, 4, 1)))
    # turns 0 and 1 merged (8), turn 3 of the merged plan split 1 + 3: the leaders from the
    # split on are those of the plan before
    assert TurnPlan((0, 1, 2, 3), (8, 4, 4, 1, 3, 4, 4, 4, 1)) in both
    assert all(sum(q.turns) == 33 for q in both)
    moved = pull_off_moves(TurnPlan((0, 1, 2, 3), (2,) * 5, pull_off=1), may_pull_off=True)
    assert [q.pull_off for q in moved] == [None, 0, 2, 3]
    assert pull_off_moves(TurnPlan((0, 1, 2, 3), (2,) * 5), may_pull_off=False) == []


def test_a_meter_writes_one_line_while_on_a_terminal_and_the_last_otherwise(capsys):
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    reports = [
        SearchProgress(2, 240.29, 4.0, 30.0, "starts"),
        SearchProgress(12, 237.48, 30.0, 6.0, "turns"),
        SearchProgress(14, 237.48, 35.0, 0.0, "done"),
    ]
    terminal, log = Terminal(), io.StringIO()
    for meter in (SearchMeter(terminal), SearchMeter(log), SearchMeter()):
        for report in reports:
            meter(report)
    shown = terminal.getvalue()
    assert shown.count("\n") == 1 and shown.count("\r") == 3
    assert "2 plans solved, best 240.290 s, 4 s so far, about 30 s left (starts)" in shown
    assert log.getvalue() == "search: 14 plans solved, best 237.480 s, 35 s in all\n"
    assert capsys.readouterr().err == log.getvalue()  # stderr by default, not a terminal here


def test_a_meter_stopped_mid_search_ends_its_line():
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    screen = Terminal()
    meter = SearchMeter(screen)
    meter(SearchProgress(2, 240.29, 4.0, 30.0, "starts"))
    meter.close()  # Ctrl-C: the "interrupted" line must start on a line of its own
    assert screen.getvalue().endswith("\n") and screen.getvalue().count("\n") == 1
    meter.close()  # nothing more to end
    assert screen.getvalue().count("\n") == 1


def test_optimize_prints_the_search_s_last_line_on_stderr():
    command = [sys.executable, "-m", "pacing", "optimize", "--problem", "team-pursuit", "--set",
               "event.distance_m=2000", "--intervals", "16", "--compile", "no", "--order",
               "A,B,C,D"]  # fmt: skip
    done = subprocess.run(command, capture_output=True, text=True, check=True, timeout=600)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("search: ") and lines[0].endswith(" in all")
    solved = int(lines[0].split()[1])
    assert f"search: {solved} plans solved" in done.stdout


# --------------------------------------------------------------------------------------------
# The search's ride as the start of the squad as listed (pacing.team.permuted)


UNEXPANDED = IpoptSettings(pivot_order="amd", compile="no")  # a warm start builds quickly


@pytest.fixture(scope="module")
def squads():
    listed = pacing.load_problem("team-pursuit", ["event.distance_m=2000"])
    canonical, order = canonical_squad(listed)
    assert order != (0, 1, 2, 3)  # the built-in squad is not listed strongest first
    optimizer = TeamOptimizer(canonical, MESH, solver=UNEXPANDED)
    ride = optimizer.solve(plan=default_plan(canonical))
    assert ride.success
    return listed, order, optimizer, ride


def test_the_listed_squad_converges_from_the_permuted_ride_in_a_few_iterations(squads):
    listed, order, optimizer, ride = squads
    assert optimizer.warm_start_ready  # not expanded: its warm solver builds in no time
    warm = as_listed(optimizer, listed, ride, order)
    assert warm.success and warm.problem == listed
    assert warm.solver.iterations < ride.solver.iterations / 3  # the cold solve's
    # the same optimum: to IPOPT's tolerance of 1e-6, each rider by name in the listed order
    assert warm.finish_time_s == pytest.approx(ride.finish_time_s, abs=1e-6)
    assert [r.name for r in warm.riders] == list(listed.team.names)
    canonical = {r.name: r for r in ride.riders}
    for rider in warm.riders:
        assert rider.w_prime_min_j == pytest.approx(canonical[rider.name].w_prime_min_j, abs=1.0)


def test_the_permuted_point_is_the_listed_squads_optimum(squads):
    # Each rider's W' balance goes with the rider, and the constraints hold as they did.
    listed, order, optimizer, ride = squads
    plan = renamed(ride.plan, order)
    start = permuted_start(optimizer, ride, listed, plan, order)
    tr = optimizer.transcription
    before, after = tr.unpack(ride.raw["x"]), tr.unpack(start.raw["x"])
    for k, i in enumerate(order):
        np.testing.assert_array_equal(after["race.X"][2 + i], before["race.X"][2 + k])
    np.testing.assert_array_equal(after["race.X"][:2], before["race.X"][:2])
    constraints = ca.Function("g", [tr.nlp["x"], tr.nlp["p"]], [tr.nlp["g"]])
    listed_p = optimizer.layout.vector(listed, plan)
    here = np.sort(np.asarray(constraints(start.raw["x"], listed_p)).ravel())
    there = np.sort(np.asarray(constraints(ride.raw["x"], ride.raw["parameters"])).ravel())
    np.testing.assert_array_equal(here, there)
    # the multipliers moved with their rows: the same values, another order
    np.testing.assert_array_equal(np.sort(start.raw["lam_g"]), np.sort(ride.raw["lam_g"]))


def test_a_wrong_order_matches_no_rows(squads):
    listed, _, optimizer, ride = squads
    wrong = (0, 1, 2, 3)  # the riders' values differ, so their rows cannot be matched
    assert permuted_start(optimizer, ride, listed, ride.plan, wrong) is None


def test_the_search_returns_the_squad_as_listed(searched):
    listed, _, search, _ = searched
    assert search.best.success and search.best.problem == listed
    assert [r.name for r in search.best.riders] == list(listed.team.names)
    best_canonical = min(t for _, t in search.tried)
    assert search.best.finish_time_s == pytest.approx(best_canonical, abs=1e-6)


def test_a_squad_whose_listed_order_needs_another_nlp_keeps_the_search_s_ride():
    # B's limit falls with W' (a path constraint of its own): listed A, B, C, D and searched
    # strongest first, the two orders are different NLPs, so the search's ride stands.
    base = pacing.load_problem("team-pursuit", ["event.distance_m=2000"])
    riders = list(base.team.riders)
    tired = dataclasses.replace(riders[1].rider, power_limit_falls_with_w_prime=True)
    riders[1] = dataclasses.replace(riders[1], rider=tired)
    problem = dataclasses.replace(base, team=dataclasses.replace(base.team, riders=tuple(riders)))
    canonical, _ = canonical_squad(problem)
    assert team_layout(canonical) != team_layout(problem)
    search = optimize_team(problem, MESH, solver=UNEXPANDED, orders=0, max_solves=1)
    assert search.best.success
    assert search.best.finish_time_s == pytest.approx(search.tried[0][1], abs=1e-12)
    assert sorted(r.name for r in search.best.riders) == sorted(problem.team.names)


@pytest.mark.parametrize(("expand", "ready"), [(True, False), (False, True)])
def test_a_warm_start_is_ready_unless_it_must_expand_the_nlp(expand, ready):
    optimizer = pacing.PacingOptimizer(
        pacing.load_problem("500m"), MESH, solver=IpoptSettings(compile="no", expand=expand)
    )
    assert optimizer.warm_start_ready is ready
    optimizer.solve(warm_start=False)
    optimizer.solve()  # a warm start builds its solver
    assert optimizer.warm_start_ready
