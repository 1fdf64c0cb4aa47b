"""Fewer Newton steps on the lean where they change nothing that matters, and faster roll-outs
that change nothing at all.

The optimiser solves eq. 9-10 with three Newton steps (``pacing.model.physics``). The
simulator's roll-out takes fewer (:data:`pacing.simulation.LEAN_NEWTON_ITERATIONS`, two): the
issue's bound is the 4 km finish and every split within 1 microsecond of the three-step
roll-out (one step: 0.51 us; two: round-off). The calibration's tangent roll-out takes two
(:data:`pacing.calibration.session.LEAN_NEWTON_ITERATIONS`), which is three's to round-off.
The roll-out's power sampled several chunks a call, and its arrays reserved for the whole
ride, must leave every number as it was, to the bit.
"""

import math

import numpy as np
import pytest

from pacing import integrate, simulation
from pacing.calibration import calibrate, session
from pacing.integrate import rollout
from pacing.model import physics
from pacing.model.dynamics import build_model, parameter_vector
from pacing.problem import Event, Problem, with_value
from pacing.profile import PowerProfile
from pacing.ridden import ActualSplits

MICROSECOND = 1e-6
"""The issue's bound on what the simulator's fewer Newton steps may move a time by [s]."""


@pytest.fixture(scope="module")
def four_km():
    """The default 4 km simulated with the simulator's count and with the optimiser's."""
    fast = simulation.simulate(Problem())
    saved = simulation.LEAN_NEWTON_ITERATIONS
    simulation.LEAN_NEWTON_ITERATIONS = None  # the optimiser's three
    try:
        full = simulation.simulate(Problem())
    finally:
        simulation.LEAN_NEWTON_ITERATIONS = saved
    return fast, full


def test_the_optimiser_keeps_three_newton_steps_and_the_simulator_takes_fewer():
    assert physics.LEAN_NEWTON_ITERATIONS == 3
    assert simulation.LEAN_NEWTON_ITERATIONS < physics.LEAN_NEWTON_ITERATIONS
    assert build_model() is build_model()  # built once
    assert build_model(1) is not build_model()


def test_the_simulators_newton_steps_leave_the_lean_close_to_three():
    speed, radius = np.meshgrid(np.linspace(5.0, 25.0, 41), np.linspace(15.0, 60.0, 46))
    three = physics.tipping_angle(speed, 1 / radius, 1.1)
    assert np.array_equal(three, physics.tipping_angle(speed, 1 / radius, 1.1, 3))
    fewer = physics.tipping_angle(speed, 1 / radius, 1.1, simulation.LEAN_NEWTON_ITERATIONS)
    # Newton's error squares each step: from the point-mass guess (up to 0.05 rad off at
    # 25 m/s on a 15 m radius, L_m = 1.1 m) one step leaves some 1e-4 rad at the worst
    # corner, two some 1e-8 squared: round-off.
    assert np.max(np.abs(fewer - three)) < 1e-10
    assert np.array_equal(physics.tipping_angle(speed, 0 * speed, 1.1, 1), 0 * speed + math.pi / 2)


def test_the_lean_with_its_sines_by_identities_is_the_lean_to_round_off():
    speed, radius, height = np.meshgrid(
        np.linspace(0.0, 25.0, 51), np.linspace(15.0, 60.0, 46), np.linspace(0.3, 1.1, 5)
    )
    kappa = 1 / radius
    for steps in (1, 2, 3):
        alpha, cos_alpha, sin_alpha = physics.lean_solution(speed, kappa, height, steps)
        assert np.max(np.abs(alpha - physics.tipping_angle(speed, kappa, height, steps))) < 1e-13
        assert np.max(np.abs(cos_alpha - np.cos(alpha))) < 1e-15
        assert np.max(np.abs(sin_alpha - np.sin(alpha))) < 1e-15
    converged = physics.tipping_angle(speed, kappa, height, 6)
    alpha, _, _ = physics.lean_solution(speed, kappa, height, simulation.LEAN_NEWTON_ITERATIONS)
    assert np.max(np.abs(alpha - converged)) < 1e-10
    upright = physics.lean_solution(speed, 0 * speed, 1.1, 2)
    assert np.array_equal(upright[0], 0 * speed + math.pi / 2)
    assert np.array_equal(upright[1], 0 * speed) and np.array_equal(upright[2], 0 * speed + 1)


def test_the_simulators_newton_count_moves_the_4_km_by_under_a_microsecond(four_km):
    fast, full = four_km
    assert abs(fast.finish_time_s - full.finish_time_s) < MICROSECOND
    assert len(fast.splits) == len(full.splits) == 32
    for a, b in zip(fast.splits, full.splits, strict=True):
        assert a.distance_m == b.distance_m
        assert abs(a.time_s - b.time_s) < MICROSECOND
    for a, b in zip(fast.kilometres, full.kilometres, strict=True):
        assert abs(a.time_s - b.time_s) < MICROSECOND
    # the lean itself: the simulator's model's, two Newton steps, three's to round-off
    assert np.max(np.abs(fast.series["lean_deg"] - full.series["lean_deg"])) < 1e-9


def test_a_grid_records_its_newton_count_and_its_end_record_agrees():
    problem = Problem()
    pv = parameter_vector(problem.parameters())
    grid, _ = integrate.roll_out([0.0, 0.0], problem.profile.power_at, pv, 0.05,
                                 distance_m=500.0, stop_s=100.0, lean_iterations=1)  # fmt: skip
    assert grid.lean_iterations == 1
    x = np.array([grid.s[-1], grid.v[-1]])
    expected = integrate.record_function(1)(x, grid.requested[-1], pv).full().ravel()
    assert np.array_equal(grid.rec[:, -1], expected)
    assert np.array_equal(integrate.record_at(x, grid.requested[-1], pv, 1), expected)


def _grid(power_at, pv):
    return integrate.roll_out([0.0, 0.0], power_at, pv, 0.5, distance_m=20000.0, stop_s=2000.0,
                              jit=False, lean_iterations=1)[0]  # fmt: skip


def test_power_sampled_several_chunks_a_call_and_room_reserved_change_no_number(monkeypatch):
    problem = Problem()
    pv = parameter_vector(problem.parameters())
    power = problem.profile.power_at
    reference = _grid(power, pv)
    assert reference.t.size > 5 * round(integrate.CHUNK_S / 0.5)
    monkeypatch.setattr(rollout, "CHUNKS_SAMPLED", 1)  # one call a chunk, as before
    monkeypatch.setattr(rollout, "RESERVED_BYTES", 0)  # 16 chunks reserved, then doubled
    for name in ("t", "s", "v", "rec", "requested"):
        assert np.array_equal(getattr(_grid(power, pv), name), getattr(reference, name)), name


def test_room_is_reserved_for_the_whole_ride_within_its_bound():
    assert rollout._reserved(math.inf, 0.05, 400, 128) == rollout.CHUNKS_RESERVED
    assert rollout._reserved(3600.0, 0.1, 200, 192) == 181  # the hour, no doubling
    assert rollout._reserved(100.0, 0.05, 400, 128) == rollout.CHUNKS_RESERVED
    huge = rollout._reserved(1e6, 0.001, 20000, 128)
    assert huge * 20000 * 128 <= rollout.RESERVED_BYTES


def test_the_calibrations_two_newton_steps_are_three_to_round_off(monkeypatch):
    problem = Problem(event=Event(4000.0, False, 14.0))
    t = np.arange(0.0, 400.0, 1.0)
    power = PowerProfile.from_points(t, 380.0 + 60.0 * np.sin(t / 30.0), "steady")
    targets = 125.0 * np.arange(1, 40)
    values = {"cda_m2": 0.21, "rolling_resistance": 0.003, "start_speed_mps": 14.0,
              "clock_offset_s": 0.0}  # fmt: skip
    assert session.LEAN_NEWTON_ITERATIONS == 2
    times, jacobian = session.session_jacobian(problem, power, targets, values)
    monkeypatch.setattr(session, "LEAN_NEWTON_ITERATIONS", None)  # the optimiser's three
    times_3, jacobian_3 = session.session_jacobian(problem, power, targets, values)
    # round-off: the lean agrees to 4e-12 rad; 1e-9 s is a millionth of a timing system's ms
    assert np.max(np.abs(times - times_3)) < 1e-9
    assert np.allclose(jacobian, jacobian_3, rtol=1e-7, atol=1e-12)


def test_the_calibrations_fit_with_two_newton_steps_is_the_fit_with_three(monkeypatch):
    truth = with_value(with_value(Problem(event=Event(4000.0, False, 14.0)), "rider.cda_m2",
                                  0.205), "bike.rolling_resistance", 0.003)  # fmt: skip
    t = np.arange(0.0, 600.0, 1.0)
    power = PowerProfile.from_points(t, np.where(t < 300.0, 300.0, 480.0), "two blocks")
    distances = 250.0 * np.arange(1, 32)
    splits = ActualSplits(distances, session.session_times(truth, power, distances,
                                                           start_speed_mps=14.0))  # fmt: skip
    start = Problem(event=Event(4000.0, False, 13.0))
    fast = calibrate(start, power, splits)
    monkeypatch.setattr(session, "LEAN_NEWTON_ITERATIONS", None)  # the optimiser's three
    full = calibrate(start, power, splits)
    for name in ("cda_m2", "rolling_resistance", "start_speed_mps"):
        a, b = fast.parameters[name], full.parameters[name]
        # round-off of the crossings (1e-12 s) through the fit; the errors are 1e-6 of these
        assert abs(a.value - b.value) <= 1e-9 * abs(b.value), name
    assert abs(fast.parameters["cda_m2"].value - 0.205) < 1e-4


def test_a_fits_power_samples_kept_across_evaluations_change_no_number():
    problem = Problem(event=Event(4000.0, False, 14.0))
    t = np.arange(0.0, 400.0, 1.0)
    power = PowerProfile.from_points(t, 380.0 + 60.0 * np.sin(t / 30.0), "steady")
    targets = 125.0 * np.arange(1, 40)
    values = {"cda_m2": 0.21, "rolling_resistance": 0.003, "start_speed_mps": 14.0,
              "clock_offset_s": 1.5}  # fmt: skip
    samples: dict = {}
    fresh = session.session_jacobian(problem, power, targets, values)
    first = session.session_jacobian(problem, power, targets, values, samples=samples)
    kept = len(samples)
    assert kept > 0
    moved = {**values, "cda_m2": 0.2}  # another evaluation of the same fit: the same times
    again = session.session_jacobian(problem, power, targets, moved, samples=samples)
    assert len(samples) == kept
    for a, b in zip(fresh, first, strict=True):
        assert np.array_equal(a, b)
    for a, b in zip(session.session_jacobian(problem, power, targets, moved), again, strict=True):
        assert np.array_equal(a, b)


def test_the_times_without_the_tangent_are_the_tangents_to_the_bit():
    problem = Problem(event=Event(4000.0, False, 14.0))
    t = np.arange(0.0, 400.0, 1.0)
    power = PowerProfile.from_points(t, 380.0 + 60.0 * np.sin(t / 30.0), "steady")
    targets = 125.0 * np.arange(1, 40)
    values = {"cda_m2": 0.21, "rolling_resistance": 0.003, "start_speed_mps": 14.0,
              "clock_offset_s": 1.5}  # fmt: skip
    times, _ = session.session_jacobian(problem, power, targets, values)
    assert np.array_equal(session._session_crossings(problem, power, targets, values), times)


def test_trials_after_a_refused_step_by_residuals_alone_take_the_same_steps():
    from pacing.calibration.least_squares import levenberg_marquardt

    x = np.linspace(0.0, 4.0, 40)
    observed = 2.0 * np.exp(-1.3 * x) + 0.01 * np.sin(7.0 * x)  # not the model: a minimum > 0
    calls = {"full": 0, "residuals": 0}

    def residuals(theta):
        calls["residuals"] += 1
        return observed - theta[0] * np.exp(-theta[1] * x)

    def evaluate(theta):
        calls["full"] += 1
        e = np.exp(-theta[1] * x)
        jac = -np.column_stack([e, -theta[0] * x * e])
        return observed - theta[0] * e, jac, theta[0] * e

    # a far start (rolling_resistance's bounds are wide enough for these values)
    start, names = np.array([0.04, 0.001]), ["rolling_resistance", "rolling_resistance"]
    plain = levenberg_marquardt(evaluate, start, names, 200)
    full_only = calls["full"]
    calls.update(full=0, residuals=0)
    lazy = levenberg_marquardt(evaluate, start, names, 200, residuals)
    assert calls["residuals"] > 0  # some step was refused, and the next tried cheaply
    assert calls["full"] < full_only
    assert lazy.iterations == plain.iterations and lazy.converged == plain.converged
    for name in ("theta", "residuals", "jacobian", "predicted"):
        assert np.array_equal(getattr(lazy, name), getattr(plain, name)), name


def test_a_parameter_named_twice_is_refused_by_name():
    # the step's Jacobian is taken by its inputs: one symbol twice has no Jacobian
    with pytest.raises(ValueError, match=r"parameters named twice \['cda_m2'\]"):
        integrate.tangent_rollout_function(0.05, 10, ("cda_m2", "cda_m2"))
