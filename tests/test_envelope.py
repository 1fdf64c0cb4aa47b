"""A long race's middle in blocks of laps, each stated by one lap (pacing.optimal.envelope)."""

import dataclasses

import numpy as np
import pytest

from pacing.io.problems import load_problem
from pacing.optimal.collocation import BLOCK_LAPS, Collocation
from pacing.optimal.envelope import CLOSE_LAPS, OPEN_LAPS, blocks, enveloped
from pacing.optimal.events import race, time_limited
from pacing.optimal.optimizer import PacingOptimizer
from pacing.optimal.settings import IpoptSettings
from pacing.optimal.transcription import PhaseTrajectory, Transcription
from pacing.profile import PowerProfile
from pacing.simulation import simulate

LAP = 250.0
VM = IpoptSettings(compile="no")


def _race(distance_m: float):
    problem = load_problem("default")
    return dataclasses.replace(
        problem, event=dataclasses.replace(problem.event, distance_m=distance_m)
    )


@pytest.mark.parametrize(
    ("laps", "most", "expected"),
    [(186, 16, [16] * 6 + [15] * 6), (5, 16, [5]), (32, 16, [16, 16]), (33, 16, [11, 11, 11])],
)
def test_blocks_share_the_laps_out_evenly_into_the_fewest(laps, most, expected):
    assert blocks(laps, most) == expected


def test_a_long_race_is_stated_by_its_first_and_last_laps_and_one_lap_a_block():
    statement = race(_race(50000.0))  # 200 laps: 6 at the start, 186 in blocks, 8 at the end
    names = [ph.name for ph in statement.phases]
    assert names[:2] == ["start", "race"] and names[-1] == "race_end"
    middle = [ph for ph in statement.phases if ph.name.startswith("race_block")]
    laps = [r.laps for r in statement.repeated]
    assert laps == blocks(186, BLOCK_LAPS) and sum(laps) == 186 and max(laps) <= BLOCK_LAPS
    assert all(ph.end - ph.start == LAP for ph in middle)
    assert statement.phase("race").end == OPEN_LAPS * LAP
    assert statement.phase("race_end").start == 50000.0 - CLOSE_LAPS * LAP
    firsts = [r.first_m for r in statement.repeated]  # each block starts where the last ended
    assert firsts == [OPEN_LAPS * LAP + LAP * sum(laps[:j]) for j in range(len(laps))]
    # every part as fine as the whole: one interval a track piece (ten a lap) through it
    tr = Transcription(statement, Collocation())
    assert [tr.intervals[ph.name] for ph in middle] == [10] * len(laps)
    assert tr.intervals["race_end"] == 10 * CLOSE_LAPS


def test_a_race_of_too_few_laps_or_no_blocks_keeps_its_race_phase():
    four = race(_race(4000.0))
    assert enveloped(four, "race", 16).phases[-1].name == "race_end"  # 16 laps: 2 in a block
    short = dataclasses.replace(four, phases=(four.phases[0], dataclasses.replace(
        four.phases[1], end=3500.0)))  # fmt: skip
    assert enveloped(short, "race", 16) is short  # 14 laps: none left for a block
    whole = race(_race(50000.0), Collocation(block_laps=0))
    assert [ph.name for ph in whole.phases] == ["start", "race"] and whole.repeated == ()


def test_the_command_line_sets_the_blocks():
    from argparse import Namespace

    from pacing.cli.optimize import mesh_method

    args = Namespace(intervals=None, degree=None, scheme=None, block_laps=None)
    assert mesh_method(args) == Collocation()
    assert mesh_method(Namespace(**{**vars(args), "block_laps": 0})).block_laps == 0


def test_block_laps_is_checked():
    with pytest.raises(ValueError, match=r"collocation.block_laps must be in \[0, 10000\]"):
        Collocation(block_laps=-1)
    with pytest.raises(TypeError, match=r"collocation\.block_laps"):
        Collocation(block_laps=2.5)


@pytest.fixture(scope="module")
def twelve_km():
    """The 12 km (48 laps; 34 in blocks of 12, 11, 11) solved in blocks and on the full mesh."""
    problem = _race(12000.0)
    rides = {
        laps: PacingOptimizer(problem, Collocation(block_laps=laps), solver=VM).solve()
        for laps in (12, 0)
    }
    return rides[12], rides[0]


def test_the_race_in_blocks_finishes_within_a_millisecond_of_the_full_mesh(twelve_km):
    blocked, full = twelve_km
    assert blocked.success and full.success
    assert abs(blocked.finish_time_s - full.finish_time_s) < 1e-3
    assert len(blocked.splits) == len(full.splits) == 96 and len(blocked.laps) == 48
    assert [s.distance_m for s in blocked.splits] == [s.distance_m for s in full.splits]


def test_the_plan_in_blocks_rides_to_its_finish_in_the_simulator(twelve_km):
    # Its power against time, ridden by the simulator (RK4, 0.01 s) and on at CP past the
    # finish: every half lap within the replay standard of 0.05 s (tests/test_events.py's).
    blocked, _ = twelve_km
    problem = _race(12000.0)
    t, p = blocked.power_against_time()
    cp = problem.rider.cp_w
    profile = PowerProfile.from_points(np.append(t, [t[-1] + 1e-3, t[-1] + 60.0]), [*p, cp, cp])
    replay = simulate(problem, profile, dt=0.01)
    pairs = zip(replay.splits, blocked.splits, strict=True)
    worst = max(abs(a.time_s - b.time_s) for a, b in pairs)
    assert worst < 0.05
    assert replay.finish_time_s == pytest.approx(blocked.finish_time_s, abs=0.05)


def test_the_ride_in_blocks_reads_lap_by_lap_without_a_gap(twelve_km):
    blocked, _ = twelve_km
    nodes = blocked.nodes
    s, t = nodes["distance_m"], nodes["time_s"]
    assert s[0] == pytest.approx(0.0, abs=1e-9) and s[-1] == pytest.approx(12000.0, abs=1e-9)
    assert np.all(np.diff(s) > 0) and np.all(np.diff(t) > 0)
    # the dense series covers the race too, and each block's laps are as long as each other
    series = blocked.series
    assert series["distance_m"][-1] == pytest.approx(12000.0, abs=1e-9)
    laps = np.array([lap.time_s for lap in blocked.laps])
    # the first block's 12 laps take times that change linearly from one to the next: the
    # third differences of the times at their ends vanish, the second do not
    ends = laps[OPEN_LAPS - 1 : OPEN_LAPS + 12]
    assert np.abs(np.diff(ends, 3)).max() < 1e-9 < np.abs(np.diff(ends, 2)).min()
    assert np.all(np.asarray(nodes["w_prime_balance_j"]) > -1e-6)


def test_a_time_limited_ride_in_blocks_reaches_within_a_metre_of_the_full_mesh():
    hour = load_problem("hour")  # a quarter of it: 55 laps of race phase, 41 in blocks
    problem = dataclasses.replace(hour, event=dataclasses.replace(hour.event, duration_s=900.0))
    blocked = time_limited(problem, Collocation())
    assert blocked.phases[-1].name == "tail" and sum(r.laps for r in blocked.repeated) == 41
    rides = [PacingOptimizer(problem, Collocation(block_laps=laps), solver=VM).solve()
             for laps in (BLOCK_LAPS, 0)]  # fmt: skip
    assert all(r.success for r in rides)
    assert abs(rides[0].finish_distance_m - rides[1].finish_distance_m) < 1.0
    assert rides[0].finish_time_s == pytest.approx(900.0, abs=1e-9)


def test_a_block_beside_a_kink_keeps_its_laps_between_its_neighbours():
    # Three blocks of 5 laps whose stated laps spend 42 J, 0.01 J and nothing of W' (W' runs
    # out between the first and the last): read lap by lap, the middle block's laps spend
    # between 0 and 42 J each, never gain (a slope from the neighbours' whole difference,
    # 42 J over 10 laps, would have its last laps gain 8.4 J and W' pass below zero), and
    # spend its 0.05 J in all.
    from types import SimpleNamespace

    from pacing.optimal.envelope import block_laps
    from pacing.optimal.ocp import RepeatedLap

    repeated = tuple(RepeatedLap(f"b{j}", 5, 1250.0 * j) for j in range(3))
    statement = SimpleNamespace(
        repeated=repeated, problem=SimpleNamespace(velodrome=SimpleNamespace(lap_length_m=LAP))
    )
    spent = {"b0": -42.0, "b1": -0.01, "b2": 0.0}
    trajectories = [
        PhaseTrajectory(SimpleNamespace(name=r.phase), np.array([r.first_m, r.first_m + LAP]),
                        np.array([[1000.0, 1000.0 + spent[r.phase]]]), np.zeros(2))
        for r in repeated
    ]  # fmt: skip
    changes = {name: np.array([value]) for name, value in spent.items()}
    laps = block_laps(statement, trajectories, changes)["b1"]
    per_lap = np.array([lap.states[0, -1] - lap.states[0, 0] for lap in laps])
    assert np.all((per_lap <= 0.0) & (per_lap >= -42.0))
    assert per_lap.sum() == pytest.approx(5 * -0.01, abs=1e-12)
    assert laps[0].states[0, 0] == pytest.approx(1000.0 - 2 * -0.01)  # where the block begins
