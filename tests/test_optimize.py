"""Optimal pacing: constraints, mesh convergence, known results, warm starts and failures."""

import dataclasses
import math
import signal
from functools import partial

import casadi as ca
import numpy as np
import pytest

from pacing.model import physics
from pacing.model.velodrome import Velodrome
from pacing.optimal.optimizer import Collocation, IpoptSettings, PacingOptimizer, optimize
from pacing.optimal.rider import pursuit
from pacing.problem import Event, Problem, Rider

DEFAULT = Collocation()


@pytest.fixture(scope="module")
def default_optimizer():
    return PacingOptimizer(Problem(), DEFAULT)


@pytest.fixture(scope="module")
def default_result(default_optimizer):
    return default_optimizer.solve(warm_start=False)


def test_solves_default_problem(default_result):
    r = default_result
    assert r.success, r.solver.status
    # A plausible elite pursuit for CP 460 W, W' 25 kJ, CdA 0.19 m^2 (world record 3:59.15
    # is ridden at about 600 W with a lower CdA): between 3:55 and 4:30.
    assert 235 < r.finish_time_s < 270
    laps = [s for s in r.splits if s.lap]
    assert len(laps) == 16 and len(r.splits) == 32
    assert laps[-1].distance_m == 4000.0
    assert laps[-1].time_s == pytest.approx(r.finish_time_s, abs=1e-12)
    assert np.all(np.diff([s.time_s for s in r.splits]) > 0)


def test_every_constraint_holds(default_result):
    s = default_result.nodes
    # At rest on the pursuit line at the gun (equality constraints hold to ~1e-12).
    assert s["time_s"][0] == 0.0
    assert s["speed_com_mps"][0] == pytest.approx(0.0, abs=1e-9)
    assert s["distance_m"][0] == pytest.approx(0.0, abs=1e-9)
    assert np.all(np.diff(s["distance_m"]) > 0) and np.all(np.diff(s["time_s"]) > 0)
    # W' balance never below zero (IPOPT's bound tolerance is 1e-8 kJ).
    assert s["w_prime_balance_j"].min() > -1e-3
    assert s["w_prime_balance_j"][0] == pytest.approx(Problem().rider.w_prime_j)
    # Power between zero and the pedalling limit at the current cadence (1e-6 relative).
    assert s["power_w"].min() > -1e-6
    assert np.all(s["power_w"] <= s["power_limit_w"] * (1 + 1e-6) + 1e-6)
    # The wheels run faster than the centre of mass in the bends (eq. 11), never slower.
    assert np.all(s["speed_wheel_mps"] >= s["speed_com_mps"] - 1e-12)


def test_start_is_all_out_and_regular(default_result):
    s = default_result.nodes
    early = (s["time_s"] > 0) & (s["time_s"] < 6)
    # de Koning et al. 1999: the fastest 4 km starts all-out; here the legs' limit binds.
    np.testing.assert_allclose(s["power_w"][early], s["power_limit_w"][early], rtol=1e-3)
    assert default_result.start_phase_m == pytest.approx(min(10, 0.8 * 38.885 / 2), abs=1e-3)


def test_mesh_refinement_changes_little(default_result):
    fine = optimize(Problem(), Collocation(intervals=2 * DEFAULT.intervals))
    assert fine.success
    # The issue asks for < 0.02 s; measured convergence is ~1e-4 s, so 2 ms is a real check.
    assert abs(fine.finish_time_s - default_result.finish_time_s) < 2e-3


def test_legendre_agrees_with_radau(default_result):
    other = optimize(Problem(), Collocation(scheme="legendre"))
    assert other.success
    assert abs(other.finish_time_s - default_result.finish_time_s) < 5e-3


def test_straight_course_known_result():
    # On a straight with a linear W' budget (power stays above CP, so Skiba 2015 has no
    # recovery) the optimum is an all-out start, then constant speed (de Koning et al. 1999;
    # de Jong et al. 2016), with constant power that satisfies
    # eta P = (1/2 rho CdA v^2 + m g mu_R C_S) v.
    problem = Problem()
    beta = math.radians(problem.velodrome.straight_banking_deg)
    s, p = ca.SX.sym("s"), ca.SX.sym("p", 22)
    straight = ca.Function("straight", [s, p], [ca.vertcat(0 * s, beta + 0 * s)])
    result = PacingOptimizer(problem, DEFAULT, track=straight).solve()
    assert result.success
    ser = result.nodes
    cruise = (ser["distance_m"] > 400) & (ser["w_prime_balance_j"] > 500)
    speed = ser["speed_com_mps"][cruise]
    power = ser["power_w"][cruise]
    assert speed.max() - speed.min() < 0.01 * speed.mean()
    assert power.min() > problem.rider.cp_w
    rho = problem.environment.air_density
    scrub = physics.scrub_coefficient(math.degrees(beta))  # upright: camber = banking
    m = problem.total_mass_kg
    steady = (
        0.5 * rho * problem.rider.cda_m2 * speed**3
        + m * physics.GRAVITY * problem.bike.rolling_resistance * scrub * speed
    ) / problem.bike.efficiency
    # Not quite steady (speed changes by < 1 %): 1 % on power.
    np.testing.assert_allclose(power, steady, rtol=1e-2)
    early = (ser["time_s"] > 0) & (ser["time_s"] < 6)
    np.testing.assert_allclose(ser["power_w"][early], ser["power_limit_w"][early], rtol=1e-3)


def test_warm_start_after_a_change(default_optimizer, default_result):
    changed = dataclasses.replace(
        Problem(), rider=dataclasses.replace(Problem().rider, cda_m2=0.185)
    )
    warm = default_optimizer.solve(changed)
    cold = PacingOptimizer(changed, DEFAULT).solve(warm_start=False)
    assert warm.success and cold.success
    assert warm.solver.iterations < cold.solver.iterations
    assert warm.finish_time_s == pytest.approx(cold.finish_time_s, abs=1e-6)
    assert warm.finish_time_s < default_result.finish_time_s  # less drag, faster


def test_incompatible_problem_needs_a_new_optimizer(default_optimizer):
    other = dataclasses.replace(Problem(), event=Event(distance_m=3000.0))
    with pytest.raises(ValueError, match="build a new PacingOptimizer"):
        default_optimizer.solve(other)


def test_failure_returns_last_iterate_and_warns():
    with pytest.warns(RuntimeWarning, match="optimisation failed"):
        result = optimize(Problem(), solver=IpoptSettings(max_iterations=3))
    assert not result.success
    assert "Maximum_Iterations" in result.solver.status
    assert np.isfinite(result.finish_time_s)


def test_fatigue_limit_costs_time(default_result):
    tired = dataclasses.replace(
        Problem(), rider=dataclasses.replace(Rider(), power_limit_falls_with_w_prime=True)
    )
    result = optimize(tired)
    assert result.success
    s = result.nodes
    frac = s["w_prime_balance_j"] / tired.rider.w_prime_j
    limit = s["power_limit_w"] * frac + tired.rider.cp_w * (1 - frac)
    assert np.all(s["power_w"][1:] <= limit[1:] + 1e-3)
    assert result.finish_time_s >= default_result.finish_time_s - 1e-6


def test_flying_start_is_faster(default_result):
    flying = dataclasses.replace(Problem(), event=Event(standing_start=False, start_speed_mps=15.0))
    result = optimize(flying)
    assert result.success
    assert result.series["speed_com_mps"][0] == pytest.approx(15.0)
    assert result.finish_time_s < default_result.finish_time_s - 2


def test_lap_schedule(default_result):
    rows = default_result.lap_table()
    assert len(rows) == 32
    assert sum(r["half_lap_s"] for r in rows) == pytest.approx(default_result.finish_time_s)
    laps = [r for r in rows if not math.isnan(r["lap_s"])]
    assert sum(r["lap_s"] for r in laps) == pytest.approx(default_result.finish_time_s)
    # The standing-start lap is the slowest.
    assert laps[0]["lap_s"] == max(r["lap_s"] for r in laps)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"intervals": 4}, r"collocation.intervals must be in \[16, 20000\]"),
        ({"degree": 0}, "collocation.degree"),
        ({"scheme": "euler"}, "collocation.scheme must be 'radau' or 'legendre'"),
        ({"smoothing": -1.0}, "collocation.smoothing"),
        ({"first_lap_refinement": 0.5}, "collocation.first_lap_refinement"),
        ({"time_intervals": 1}, r"collocation.time_intervals must be in \[2, 20000\]"),
    ],
)
def test_bad_collocation(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Collocation(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"max_iterations": -1}, r"ipopt.max_iterations must be in \[1, 100000\]"),
        ({"max_iterations": True}, r"ipopt.max_iterations must be in \[1, 100000\]"),
        ({"tolerance": 0.0}, "ipopt.tolerance"),
        ({"mu_strategy": "probing"}, "ipopt.mu_strategy must be 'monotone' or 'adaptive'"),
        ({"pivot_order": "nested"}, r"ipopt.pivot_order must be one of auto, amd, .*'nested'"),
    ],
)
def test_bad_ipopt_settings(kwargs, message):
    with pytest.raises(ValueError, match=message):
        IpoptSettings(**kwargs)


def test_pivot_order_reaches_mumps_by_its_number():
    # IPOPT's mumps_pivot_order: 0 AMD (ours by default), 7 MUMPS's own choice (IPOPT's)
    assert IpoptSettings().options()["ipopt"]["mumps_pivot_order"] == 0
    assert IpoptSettings(pivot_order="auto").options()["ipopt"]["mumps_pivot_order"] == 7
    assert IpoptSettings(pivot_order="amd").options()["ipopt"]["mumps_pivot_order"] == 0
    assert IpoptSettings(pivot_order="metis").options()["ipopt"]["mumps_pivot_order"] == 5


def test_start_phase_must_lie_on_home_straight():
    # The length is the pursuit statement's option, and the message names it.
    with pytest.raises(ValueError, match=r"pursuit start_phase_m must be in .* home straight"):
        PacingOptimizer(Problem(), statement=partial(pursuit, start_phase_m=30.0))
    with pytest.raises(ValueError, match="pursuit start_phase_m must be a length > 0 m"):
        pursuit(Problem(), start_phase_m="10")


def test_replayed_optimum_finishes_at_the_optimisers_time(default_result):
    # Consistency: the optimal power against time, ridden by the independent time-domain
    # simulator (RK4, 0.005 s), finishes where the optimiser said and keeps W' >= -1 J.
    from pacing.profile import PowerProfile
    from pacing.simulation import simulate

    t, p = default_result.power_against_time()
    # Hold the last power a little past the optimiser's finish in case the replay is slower.
    profile = PowerProfile.from_points(np.append(t, t[-1] + 5), np.append(p, p[-1]), "optimum")
    replay = simulate(Problem(), profile, dt=0.005)
    assert replay.finished
    # The issue asks for 0.05 s; measured 2 ms (two discretisations of one model), so 10 ms.
    assert abs(replay.finish_time_s - default_result.finish_time_s) < 0.01
    assert replay.w_prime_minimum.balance_j >= -1.0
    for ours, theirs in zip(default_result.splits, replay.splits, strict=True):
        assert theirs.distance_m == pytest.approx(ours.distance_m)
        assert abs(theirs.time_s - ours.time_s) < 0.01


def test_even_pacing_after_the_start_is_slower(default_result):
    # The optimum beats a plausible alternative: the optimal start, then the constant power
    # that empties W' exactly at the line (found by bisection on the replay).
    from pacing.profile import PowerProfile
    from pacing.simulation import simulate

    t, p = default_result.power_against_time()
    early = t < 20.0

    def ride(power):
        times = np.concatenate([t[early], [20.5, 400.0]])
        powers = np.concatenate([p[early], [power, power]])
        return simulate(Problem(), PowerProfile.from_points(times, powers), dt=0.01)

    low, high = 480.0, 600.0
    for _ in range(20):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if ride(mid).w_prime_minimum.balance_j > 0 else (low, mid)
    even = ride(low)
    assert even.finished
    # Measured: 0.61 s slower (README). Half a second leaves room for the bisection.
    assert even.finish_time_s > default_result.finish_time_s + 0.5


def test_track_without_a_home_straight_is_named():
    # A lap exactly as long as its bends and transitions: straights of 0 m, no room for the
    # time-domain start phase. The velodrome itself is refused, and the message names the
    # track's geometry, not an option of the optimiser.
    v = Velodrome()
    lap = v.lap_length_m - 2 * v.straight_length_m
    with pytest.raises(ValueError, match=r"the straights are 0\.00 m long") as info:
        Velodrome(lap_length_m=lap)
    message = str(info.value)
    assert "collocation" not in message and "\n" not in message
    assert f"lap_length_m = {lap:.2f} m" in message and "bend_radius_m" in message


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: PacingOptimizer("default"), "PacingOptimizer: problem must be a pacing.problem"),
        (lambda: optimize(None), "optimize: problem must be a pacing.problem.Problem"),
        (
            lambda: PacingOptimizer(Problem(), "radau"),
            "method must be a pacing.Collocation or None",
        ),
        (
            lambda: optimize(Problem(), solver={"tol": 1}),
            "solver must be a pacing.IpoptSettings or None",
        ),
    ],
)
def test_wrong_argument_types_are_type_errors(call, message):
    with pytest.raises(TypeError, match=message) as info:
        call()
    assert "\n" not in str(info.value)
    if "problem must" in message:
        assert "pacing.load_problem(name)" in str(info.value)


def test_wrong_problem_type_in_solve(default_optimizer):
    with pytest.raises(TypeError, match=r"solve: problem must be a pacing\.problem\.Problem"):
        default_optimizer.solve("default")


class _InterruptAt(ca.Callback):
    """An IPOPT iteration callback that sends this process SIGINT at one iteration, as a
    Ctrl-C in the terminal would while IPOPT iterates."""

    def __init__(self, nlp, at: int):
        ca.Callback.__init__(self)
        self.sizes = (nlp["x"].numel(), nlp["g"].numel(), nlp["p"].numel())
        self.at, self.calls = at, 0
        self.construct("interrupt_at", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        n = {"f": 1, "x": self.sizes[0], "lam_x": self.sizes[0], "g": self.sizes[1]}
        n |= {"lam_g": self.sizes[1], "p": self.sizes[2], "lam_p": self.sizes[2]}
        return ca.Sparsity.dense(n[ca.nlpsol_out(i)], 1)

    def eval(self, arg):
        self.calls += 1
        if self.calls == self.at:
            signal.raise_signal(signal.SIGINT)
        return [0]


def test_ctrl_c_during_the_solve_raises_keyboard_interrupt():
    # CasADi turns a KeyboardInterrupt into an IPOPT status (NonIpopt_Exception_Thrown);
    # the optimiser must raise it again so `pacing optimize` exits 130 and `compare` stops.
    optimizer = PacingOptimizer(Problem(), Collocation(intervals=16))
    callback = _InterruptAt(optimizer.transcription.nlp, at=3)
    options = {**optimizer.settings.options(), "iteration_callback": callback}
    optimizer.solver = ca.nlpsol("interrupted", "ipopt", optimizer.transcription.nlp, options)
    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt, match="optimisation interrupted"):
        optimizer.solve(warm_start=False)
    assert callback.calls == 3  # stopped at the interrupt, not at convergence
    assert signal.getsignal(signal.SIGINT) is before
    # The optimiser is still usable: the next solve runs to the end.
    optimizer.solver = ca.nlpsol("again", "ipopt", optimizer.transcription.nlp, options)
    callback.at = -1
    assert optimizer.solve(warm_start=False).success


# --------------------------------------------------------------------------------------------
# Another event through the public statement API: as far as possible in 40 s from rest

FORTY_S = 40.0


def forty_seconds(problem, method):
    """Ride as far as possible in 40 s from a standing start: one time-domain phase of fixed
    duration, the distance a state, the objective minus the distance at the end."""
    from pacing.model.dynamics import build_model
    from pacing.optimal.ocp import W_SCALE, Constraint, OptimalControlProblem
    from pacing.optimal.rider import MAX_SPEED_MPS, rider_phase, rider_rates

    rate, _ = rider_rates(problem.rider.power_limit_falls_with_w_prime)
    w0 = problem.rider.w_prime_j / W_SCALE

    def guess(t):
        v = 14.0 * (1 - np.exp(-t / 8.0))
        s = 14.0 * (t - 8.0 * (1 - np.exp(-t / 8.0)))
        return np.vstack([s, v, w0 * (1 - 0.5 * t / FORTY_S)]), np.full(t.size, 100.0)

    ride = rider_phase(
        problem,
        rate,
        name="ride",
        domain="time",
        states=("distance_m", "speed_mps", "w_prime_balance_kj"),
        state_lower=(0.0, 0.0, 0.0),
        state_upper=(FORTY_S * MAX_SPEED_MPS, MAX_SPEED_MPS, 1.01 * w0),
        start=0.0,
        end=FORTY_S,
        distance_state=0,
        grading=4.0,
        intervals=method.intervals,  # 0.25 s each at the default: the replay agrees to 2 cm
        guess=guess,
    )
    at_rest = Constraint(
        "initial", lambda e, q: e["ride"].x0 - ca.vertcat(0, 0, q["w_prime_j"] / W_SCALE)
    )
    return OptimalControlProblem(
        problem=problem,
        phases=(ride,),
        boundary=(at_rest,),
        objective=lambda e, q: -e["ride"].xf[0],
        track=build_model().track,
        splits_phase="ride",
        result="distance",
        performance=lambda e, q: e["ride"].xf[0],
    )


@pytest.fixture(scope="module")
def forty():
    return PacingOptimizer(Problem(), statement=forty_seconds).solve()


def test_time_limited_event_beats_the_pursuits_first_40_s(forty, default_result):
    assert forty.success, forty.solver.status
    assert forty.finish_time_s == pytest.approx(FORTY_S, abs=1e-9)  # sum of the mesh shares
    # The pursuit's first 40 s are a feasible ride for this event (W' never below 0), so
    # the optimum for it goes at least as far; it saves nothing for later, so farther.
    s = default_result.series
    pursuit_at_40 = np.interp(FORTY_S, s["time_s"], s["distance_m"])
    assert forty.finish_distance_m > pursuit_at_40
    n = forty.nodes
    assert n["w_prime_balance_j"].min() > -1e-3  # IPOPT's bound tolerance is 1e-8 kJ
    assert np.all(n["power_w"] <= n["power_limit_w"] * (1 + 1e-6) + 1e-6)
    assert n["power_w"].min() > -1e-6
    # W' left at the end could have bought distance: the optimum spends it all.
    assert n["w_prime_balance_j"][-1] < 0.01 * Problem().rider.w_prime_j


def test_time_limited_event_replays_to_the_same_distance(forty):
    from pacing.profile import PowerProfile
    from pacing.simulation import simulate

    t, p = forty.power_against_time()
    # After 40 s the rider rides on at CP to the line (only the first 40 s are compared).
    cp = Problem().rider.cp_w
    profile = PowerProfile.from_points(np.append(t, [t[-1] + 1e-3, 600.0]), [*p, cp, cp])
    replay = simulate(Problem(), profile, dt=0.005)
    reached = np.interp(FORTY_S, replay.series["time_s"], replay.series["distance_m"])
    # Two discretisations of one model: measured 1.3 cm at 160 intervals of 0.25 s (4 cm
    # of 0.5 s cost 12 cm), so 10 cm, a tenth of the distance covered in 10 ms, is a check.
    assert reached == pytest.approx(forty.finish_distance_m, abs=0.1)
    # The splits, crossed on the optimum's own trajectory, against the replay's.
    assert forty.splits and all(sp.distance_m < forty.finish_distance_m for sp in forty.splits)
    for ours, theirs in zip(forty.splits, replay.splits, strict=False):
        assert theirs.distance_m == pytest.approx(ours.distance_m)
        assert abs(theirs.time_s - ours.time_s) < 0.01
    # Laps end at the whole-lap splits and at the finish (a part lap).
    assert forty.laps[-1].time_s == forty.finish_time_s
    assert forty.laps[-1].distance_m == pytest.approx(forty.finish_distance_m)


def test_power_at_the_gun_is_the_first_moving_samples(default_result):
    # At rest P = F v is 0 for any force (0 to within 1e-37 W here, of either sign); the
    # exported profile holds the first moving sample's power back to the gun, so a replay
    # starts on the pedalling limit whatever the sign of that round-off.
    s = default_result.series
    assert abs(s["speed_com_mps"][0]) < 1e-9 and s["power_w"][0] < 1e-6
    t, p = default_result.power_against_time()
    assert s["speed_com_mps"][1] > 1e-3 and p[0] == p[1] == s["power_w"][1] > 0
    np.testing.assert_array_equal(p[1:], s["power_w"][1:])
    np.testing.assert_array_equal(t, s["time_s"])


def test_plan_csv_reads_back_as_a_power_file(default_result, tmp_path):
    from pacing.io.power import read_power_file
    from pacing.io.results import write_ride_csv
    from pacing.optimal.optimum import SERIES_KEYS

    path = write_ride_csv(tmp_path / "plan.csv", default_result)
    lines = path.read_text().splitlines()
    comments = [line for line in lines if line.startswith("#")]
    assert comments and "OptimalPacing" in comments[0] and "Solve_Succeeded" in comments[1]
    assert lines[len(comments)].split(",") == list(SERIES_KEYS)
    profile = read_power_file(path)
    # The plan to ride, to the file's 10 significant digits.
    np.testing.assert_allclose(profile.power_w, default_result.power_against_time()[1], rtol=1e-9)


def test_a_speed_below_zero_by_round_off_is_reported_as_rest():
    # The NLP holds "at rest on the line" to round-off: samples of -6e-37 m and -7e-38 m/s
    # (a cadence of -7e-38 rpm) made plans' CSVs that could not be read back.
    from pacing.model.dynamics import build_model, parameter_vector
    from pacing.optimal.optimum import ride_quantities

    values = {
        "time_s": np.array([0.0, 1.0]),
        "distance_m": np.array([-6e-37, 2.0]),
        "speed_com_mps": np.array([-7e-38, 4.0]),
        "w_prime_balance_j": np.array([25.0, 24.0]),
        "pedal_force_n": np.array([300.0, 300.0]),
    }
    series = ride_quantities(values, build_model().track, parameter_vector(Problem().parameters()))
    assert series["speed_com_mps"][0] == 0.0 and series["cadence_rpm"][0] == 0.0
    assert series["distance_m"][0] == 0.0
    assert series["speed_wheel_mps"][0] == 0.0 and series["power_w"][0] == 0.0
    assert series["cadence_rpm"][1] > 0.0


def test_a_kilo_plan_csv_reads_back(tmp_path):
    # Under AMD's ordering the kilo's optimum starts at -5.8e-37 m: its CSV was refused.
    import pacing
    from pacing.io.power import read_power_file
    from pacing.io.results import write_ride_csv

    ride = optimize(pacing.load_problem("kilo"))
    assert ride.success and ride.series["distance_m"].min() == 0.0
    profile = read_power_file(write_ride_csv(tmp_path / "kilo.csv", ride))
    np.testing.assert_allclose(profile.power_w, ride.power_against_time()[1], rtol=1e-9)
