"""Every timed track event: what an event is, the statement for it, and its optimum."""

import dataclasses
import itertools

import numpy as np
import pytest

from pacing.io.problems import builtin_problems, load_problem, problem_from_dict
from pacing.optimal.events import flying_start, race, statement_for, time_limited
from pacing.optimal.optimizer import PacingOptimizer
from pacing.problem import Event, Problem
from pacing.profile import PowerProfile
from pacing.simulation import simulate

EVENTS = ("default", "altitude", "kilo", "500m", "3km-pursuit", "flying-200", "hour")


# ---- what an event is -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"distance_m": None}, "exactly one of distance_m and duration_s"),
        ({"duration_s": 3600.0}, "exactly one of distance_m and duration_s"),
        ({"distance_m": None, "duration_s": 30.0}, r"event.duration_s must be in \[60, 7200\]"),
        (
            {"distance_m": None, "duration_s": 3600.0, "standing_start": False},
            "standing_start must be true for a time-limited event",
        ),
        ({"run_up_m": 550.0}, "run_up_m must be 0 for a standing start"),
        (
            {"standing_start": False, "run_up_m": 550.0, "start_speed_mps": 15.0},
            "start_speed_mps must be 0 with a run-up",
        ),
        ({"standing_start": False, "run_up_m": 10.0}, r"run_up_m must be in \[20, 5000\]"),
    ],
)
def test_event_refuses_what_it_cannot_be(kwargs, message):
    with pytest.raises(ValueError, match=message) as info:
        Event(**kwargs)
    assert "\n" not in str(info.value)


def _table(event: dict) -> dict:
    data = {
        "rider": {"mass_kg": 80.0, "cp_w": 460.0, "w_prime_j": 25000.0, "cda_m2": 0.19},
        "bike": {},
        "environment": {},
        "velodrome": {"preset": "generic-250"},
        "event": event,
    }
    return data


@pytest.mark.parametrize(
    ("event", "found"),
    [
        ({"distance_m": 4000.0, "duration_s": 3600.0}, "'event.distance_m' and 'event.duration_s'"),
        ({"standing_start": True}, "neither"),
    ],
)
def test_loader_wants_exactly_one_of_distance_and_duration(event, found):
    with pytest.raises(ValueError, match="must set exactly one of") as info:
        problem_from_dict(_table(event), "p.toml")
    text = str(info.value)
    assert text.startswith("p.toml: [event]") and found in text and "\n" not in text


def test_loader_reads_a_time_limited_event_and_an_override_to_one():
    problem = problem_from_dict(_table({"duration_s": 1800.0}), "p.toml")
    assert problem.event.distance_m is None and problem.event.duration_s == 1800.0
    assert problem.event.time_limited
    # The default event keeps its distance unless told otherwise, and both at once is refused.
    assert Event().distance_m == 4000.0 and not Event().time_limited
    with pytest.raises(ValueError, match="exactly one of"):
        load_problem("default", ["event.duration_s=3600"])


def test_a_race_over_a_distance_is_not_asked_of_a_time_limited_event():
    hour = load_problem("hour")
    with pytest.raises(ValueError, match=r"^race needs a race over a distance, got a "
                       r"time-limited event \(event.duration_s = 3600 s\)"):  # fmt: skip
        race(hour)
    assert Event().require_distance("here") == 4000.0


def test_built_in_events_are_shipped_with_their_sources():
    assert set(EVENTS) <= set(builtin_problems())
    assert load_problem("hour").event.duration_s == 3600.0
    flying = load_problem("flying-200").event
    assert (flying.distance_m, flying.run_up_m, flying.standing_start) == (200.0, 550.0, False)
    # The timed 200 m ends on the line: run-up and distance are whole laps together.
    assert (flying.run_up_m + flying.distance_m) % 250.0 == 0
    for name in ("kilo", "500m", "flying-200"):  # decided by the falling pedalling limit
        assert load_problem(name).rider.power_limit_falls_with_w_prime


def test_the_optimiser_states_the_event_it_is_given():
    assert statement_for(Problem()) is race
    assert statement_for(load_problem("hour")) is time_limited
    assert statement_for(load_problem("flying-200")) is flying_start
    assert Event().describe() == "4000 m standing start"
    assert load_problem("flying-200").event.describe() == (
        "200 m flying start after a 550 m run-up"
    )


# ---- the optimum of each event -----------------------------------------------------------------


@pytest.fixture(scope="module")
def optimizers():
    """The built-in events' optimisers, shared so that later solves start warm."""
    return {}


def _solved(optimizers, name):
    optimizers[name] = PacingOptimizer(load_problem(name))
    return optimizers[name].solve()


@pytest.fixture(scope="module")
def hour(optimizers):
    return _solved(optimizers, "hour")


@pytest.fixture(scope="module")
def flying(optimizers):
    return _solved(optimizers, "flying-200")


def test_the_hour_goes_farthest_in_its_hour(hour):
    assert hour.success, hour.solver.status
    assert hour.finish_time_s == pytest.approx(3600.0, abs=1e-6)  # the gun, a constraint
    summary = hour.summary()
    assert summary["finish_distance_m"] == hour.finish_distance_m
    # Timed from the gun: the event's means are the ride's.
    assert summary["timed_s"] == hour.finish_time_s
    assert summary["timed_mean_power_w"] == pytest.approx(summary["mean_power_w"], rel=1e-9)
    # A lap's schedule for every lap ridden, the last (part) lap ending at the gun.
    laps = hour.lap_rows()
    assert len(laps) == int(hour.finish_distance_m // 250) + 1
    assert hour.laps[-1].time_s == pytest.approx(3600.0)
    assert [sp.distance_m for sp in hour.splits] == pytest.approx(
        125.0 * np.arange(1, len(hour.splits) + 1)
    )
    # All W' spent: what is left at the gun could have bought distance.
    assert hour.nodes["w_prime_balance_j"][-1] < 0.01 * load_problem("hour").rider.w_prime_j


def test_the_hour_replays_to_its_distance(hour):
    # The optimum's power against time, ridden by the simulator (RK4, 0.01 s) and on at CP
    # past the gun, reaches the optimiser's distance at 3600 s.
    problem = load_problem("hour")
    t, p = hour.power_against_time()
    cp = problem.rider.cp_w
    profile = PowerProfile.from_points(np.append(t, [t[-1] + 1e-3, 3700.0]), [*p, cp, cp])
    longer = dataclasses.replace(problem, event=Event(distance_m=hour.finish_distance_m + 500))
    replay = simulate(longer, profile, dt=0.01)
    reached = np.interp(3600.0, replay.series["time_s"], replay.series["distance_m"])
    # Two discretisations of one model over an hour (measured 0.38 m): the replay
    # standard of 0.05 s is 0.8 m at the hour's 16 m/s.
    assert reached == pytest.approx(hour.finish_distance_m, abs=0.8)
    assert replay.w_prime_minimum.balance_j > -0.01 * problem.rider.w_prime_j


def test_the_flying_200_is_timed_from_the_line(flying):
    assert flying.success, flying.solver.status
    event = load_problem("flying-200").event
    assert flying.timed_from_m == event.run_up_m
    assert flying.finish_distance_m == pytest.approx(event.run_up_m + event.distance_m)
    assert flying.timed_s == pytest.approx(flying.finish_time_s - flying.timed_from_s)
    summary = flying.summary()
    assert summary["timed_s"] == flying.timed_s
    # The timed means are the 200 m's, far above the whole ride's (the run-up's are lower).
    assert summary["timed_mean_speed_kmh"] > 60.0 > summary["mean_speed_kmh"]
    assert summary["timed_mean_power_w"] > summary["mean_power_w"]
    # Flying 200 m times of elite sprinters are 9-11 s; the run-up is far longer.
    assert 9.0 < flying.timed_s < 11.0 < flying.timed_from_s
    # The rider crosses the line fast, built by the run-up: above 60 km/h.
    n = flying.nodes
    at_line = np.interp(event.run_up_m, n["distance_m"], n["speed_com_mps"])
    assert at_line * 3.6 > 60.0


def test_the_flying_200_replays_to_its_time(flying):
    problem = load_problem("flying-200")
    event = problem.event
    t, p = flying.power_against_time()
    profile = PowerProfile.from_points(np.append(t, t[-1] + 5), np.append(p, p[-1]))
    whole = dataclasses.replace(problem, event=Event(distance_m=event.run_up_m + event.distance_m))
    replay = simulate(whole, profile, dt=0.005)
    assert replay.finished
    at_line = np.interp(event.run_up_m, replay.series["distance_m"], replay.series["time_s"])
    # As the 4 km optimum's replay (test_optimize): 10 ms on the clock.
    assert abs(replay.finish_time_s - flying.finish_time_s) < 0.01
    assert abs((replay.finish_time_s - at_line) - flying.timed_s) < 0.01


def _limit_share(result):
    """Power over the pedalling limit as it falls with W' spent, at the collocation points."""
    r, n = result.problem.rider, result.nodes
    frac = n["w_prime_balance_j"] / r.w_prime_j
    limit = r.cp_w + (n["power_limit_w"] - r.cp_w) * frac
    moving = n["time_s"] > 0.5  # at rest P = F v is 0 whatever the force
    return n["power_w"][moving] / limit[moving], n


def test_de_koning_the_kilometre_is_all_out_the_4_km_is_not():
    # de Koning, Bobbert & Foster (1999): with the pedalling limit falling with fatigue the
    # best 1 km is all-out from the gun, while over 4 km the rider starts fast and then
    # rides evenly. The same rider (the kilo's) over both distances.
    kilo = load_problem("kilo")
    one = PacingOptimizer(kilo).solve()
    assert one.success
    share, _ = _limit_share(one)
    assert share.min() > 0.99  # on the falling limit everywhere, to the solver's tolerance
    four = PacingOptimizer(dataclasses.replace(kilo, event=Event(distance_m=4000.0))).solve()
    assert four.success
    share, _ = _limit_share(four)
    assert np.mean(share > 0.99) < 0.6  # off the limit for much of the ride
    power = np.array([lap["mean_power_w"] for lap in four.lap_rows()])
    middle = power[1:8]  # laps 2-8: 250-2000 m
    assert middle.std() / middle.mean() < 0.02  # an even middle, lap by lap
    assert power[0] > 1.3 * middle.mean()  # a fast start


# ---- a grid of riders over every event ---------------------------------------------------------

CORNERS = [
    {"cp_w": cp, "w_prime_j": wp, "cda_m2": cda}
    for cp, wp, cda in itertools.product((400.0, 500.0), (15000.0, 35000.0), (0.17, 0.23))
]
"""The corners of CP 400-500 W, W' 15-35 kJ, CdA 0.17-0.23 m^2."""

SLOWEST, FASTEST = CORNERS[1], CORNERS[6]  # (400 W, 15 kJ, 0.23 m^2), (500 W, 35 kJ, 0.17 m^2)
GRID = {name: [SLOWEST, FASTEST, CORNERS[3]] for name in EVENTS}
GRID["flying-200"] = [SLOWEST, FASTEST]
GRID["hour"] = [FASTEST]
"""Corners solved per event: the slowest and the fastest rider, and one between for the
quick events. Each solve starts cold (a warm start from a rider this different is no help:
it took hundreds of iterations for the flying 200 m, measured), on the optimiser built for
the event where the structure allows. An hour solve takes 10-20 s and each rider's hour has
its own mesh (its race phase ends short of the rider's distance): the built-in rider's (the
``hour`` fixture) and the fastest rider's, the longest mesh, are solved."""


@pytest.mark.parametrize("name", EVENTS)
def test_every_event_solves_over_the_grid_of_riders(name, optimizers, hour, flying):
    base = load_problem(name)
    optimizer = optimizers.get(name)
    for corner in GRID[name]:
        rider = dataclasses.replace(base.rider, **corner)
        problem = dataclasses.replace(base, rider=rider)
        try:
            optimizer.check_compatible(problem)
        except (AttributeError, ValueError):  # none yet, or another structure: build one
            optimizer = PacingOptimizer(problem)
        result = optimizer.solve(problem, warm_start=False)
        assert result.success, f"{name} {corner}: {result.solver.status}"
        assert result.solver.iterations < 1000


def test_a_time_limited_mesh_laid_for_a_target_distance():
    from pacing.optimal.events import TAIL_MARGIN_M, steady_reach
    from pacing.optimal.optimizer import PacingOptimizer
    from pacing.optimal.targets import _laid_for

    problem = load_problem("hour")
    ride = steady_reach(problem, 50_000.0, 3600.0)
    assert np.interp(3600.0, ride.time_s, ride.distance_m) == pytest.approx(50_000.0, abs=20.0)
    laid = time_limited(problem, reach_m=50_000.0)
    end = laid.phase("race_end").end  # the race phase's last part, before the tail in time
    half = problem.velodrome.lap_length_m / 2
    assert 50_000.0 - TAIL_MARGIN_M - half <= end <= 50_000.0 - TAIL_MARGIN_M
    assert end % half == 0
    own = time_limited(problem).phase("race_end").end
    assert own > 55_000.0  # the rider's own ride reaches farther: a target must stop short
    optimizer = PacingOptimizer(problem)
    assert _laid_for(problem, optimizer, "distance", 50_000.0) is not optimizer
    assert _laid_for(problem, optimizer, "time", 200.0) is optimizer
