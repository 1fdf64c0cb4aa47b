"""A long race's start from its optimum on the coarse mesh (pacing.optimal.warm)."""

import dataclasses

import numpy as np
import pytest

from pacing.optimal import warm
from pacing.optimal.collocation import Collocation
from pacing.optimal.events import race, time_limited
from pacing.optimal.mesh import build_mesh, knot_positions
from pacing.optimal.optimizer import IpoptSettings, PacingOptimizer
from pacing.optimal.targets import targeted
from pacing.optimal.warm import interpolated, same_layout
from pacing.problem import Event, Problem

KILO = Problem(event=Event(distance_m=1000.0))
"""Four laps: the first and the last full, the middle two coarse on the coarse mesh."""


def _knots(problem, method):
    mesh = build_mesh(problem, method, 10.0)
    v = problem.velodrome
    lengths = (v.lap_length_m, v.bend_radius_m, v.transition_length_m)
    return mesh, np.asarray(knot_positions(mesh, *lengths)).ravel()


def test_coarse_mesh_keeps_half_laps_and_is_coarse_through_the_middle():
    problem = Problem(event=Event(distance_m=20000.0))
    fine, fine_knots = _knots(problem, Collocation())
    coarse, coarse_knots = _knots(problem, Collocation(coarse=True))
    # Every half-lap mark stays a knot (the splits are read there), in the same order.
    np.testing.assert_allclose(
        coarse_knots[list(coarse.lap_marks)], fine_knots[list(fine.lap_marks)], atol=1e-9
    )
    assert coarse.lap_flags == fine.lap_flags
    # One interval per half lap between the first and the last lap: 2 a lap, not about 10.
    lap = problem.velodrome.lap_length_m
    middle = (coarse_knots[:-1] >= lap) & (coarse_knots[:-1] < 20000.0 - lap)
    np.testing.assert_allclose(np.diff(coarse_knots)[middle], lap / 2, atol=1e-9)
    assert len(coarse_knots) < 0.3 * len(fine_knots)
    # The first and the last lap keep the track's pieces.
    first = fine_knots[fine_knots <= lap]
    assert np.min(np.abs(coarse_knots[:, None] - first[None, :]), axis=0).max() < 1e-9


@pytest.fixture(scope="module")
def kilo_coarse():
    optimiser = PacingOptimizer(KILO, Collocation(intervals=40, coarse=True))
    return optimiser, optimiser.solve()


def test_a_solution_carried_onto_its_own_mesh_is_itself(kilo_coarse):
    optimiser, optimum = kilo_coarse
    assert optimum.solver.success
    pvec = optimiser.statement.parameters
    t = optimiser.transcription
    carried = interpolated(t, optimum.raw, t, pvec)
    # The polynomials through the points give back the points (round-off only).
    np.testing.assert_allclose(carried["x0"], optimum.raw["x"], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(carried["lam_g0"], optimum.raw["lam_g"], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(carried["lam_x0"], optimum.raw["lam_x"], rtol=1e-9, atol=1e-12)


def test_the_fine_solve_from_the_coarse_optimum_finds_the_cold_optimum(kilo_coarse, monkeypatch):
    coarse, _ = kilo_coarse
    method = Collocation(intervals=40)
    cold = PacingOptimizer(KILO, method).solve()
    fine = PacingOptimizer(KILO, method)
    assert same_layout(coarse.transcription, fine.transcription)
    monkeypatch.setattr(warm, "COARSE_START_FROM_M", 500.0)
    started = fine.solve()
    assert cold.solver.success and started.solver.success
    # One optimum: the tolerance is IPOPT's (1e-8) on a 60 s ride, not the mesh's.
    assert started.timed_s == pytest.approx(cold.timed_s, abs=1e-6)
    assert started.nodes["w_prime_balance_j"].min() >= -1e-3


@pytest.mark.parametrize("tolerance", [1e-8, 1e-3])
def test_the_coarse_solve_stops_at_its_own_tolerance_or_a_looser_one(monkeypatch, tolerance):
    seen = []
    solve = PacingOptimizer.solve

    def recorded(self, *args, **kwargs):
        seen.append((self.method.coarse, self.settings.tolerance))
        return solve(self, *args, **kwargs)

    monkeypatch.setattr(PacingOptimizer, "solve", recorded)
    monkeypatch.setattr(warm, "COARSE_START_FROM_M", 500.0)
    settings = IpoptSettings(tolerance=tolerance)
    PacingOptimizer(KILO, Collocation(intervals=40), solver=settings).solve()
    assert seen == [(False, tolerance), (True, max(warm.COARSE_TOLERANCE, tolerance))]


def test_a_short_race_never_starts_coarse(monkeypatch):
    calls = []
    monkeypatch.setattr(warm, "coarse_start", lambda optimiser, problem: calls.append(problem))
    PacingOptimizer(KILO, Collocation(intervals=40)).solve()
    assert calls == []


def test_a_coarse_mesh_needs_the_same_layout():
    a = PacingOptimizer(KILO, Collocation(intervals=40)).transcription
    flying = dataclasses.replace(KILO, event=Event(distance_m=1000.0, standing_start=False,
                                                   start_speed_mps=15.0))  # fmt: skip
    b = PacingOptimizer(flying, Collocation(intervals=40)).transcription
    assert not same_layout(a, b)
    with pytest.raises(ValueError, match="more than their distance meshes"):
        interpolated(a, {"x": [], "lam_x": [], "lam_g": []}, b, np.zeros(3))


def test_which_solves_start_coarse(monkeypatch):
    monkeypatch.setattr(warm, "COARSE_START_FROM_M", 500.0)
    kilo = race(KILO, Collocation(intervals=40))
    assert warm.starts_coarse(kilo, Collocation(intervals=40))
    assert not warm.starts_coarse(kilo, Collocation(intervals=40, coarse=True))
    # A time-limited event never does (its coarse solve wandered, benchmarks/README.md).
    minute = Problem(event=Event(distance_m=None, duration_s=60.0))
    assert not warm.starts_coarse(time_limited(minute, Collocation(intervals=40)), Collocation())
    monkeypatch.setattr(warm, "COARSE_START_FROM_M", 2000.0)
    assert not warm.starts_coarse(kilo, Collocation(intervals=40))


def test_a_per_point_block_carried_between_meshes_keeps_a_linear_density():
    # Each interval's block holds point r's rows stacked (row s of point r at s + rows * r),
    # as the transcription's residuals, path rows and XC multipliers are. A density linear in
    # the independent variable, times the interval's length, is carried exactly between two
    # meshes at every point inside the coarse one's range (np.interp is exact on a line).
    from pacing.optimal.warm import _carry_points

    rows, tau = 2, np.array([0.155051, 0.644949, 1.0])  # Radau degree 3's points
    coarse, fine = np.linspace(0.0, 12.0, 4), np.linspace(0.0, 12.0, 13)
    points = [k[None, :-1] + tau[:, None] * np.diff(k)[None, :] for k in (coarse, fine)]
    slopes = np.array([1.0, -2.0])

    def block(pts, h):
        values = slopes[:, None, None] * pts[None, :, :] + 7.0  # (rows, d, n)
        return (values * h[None, None, :]).reshape(rows * tau.size, -1, order="F")

    hc, hf = np.diff(coarse), np.diff(fine)
    carried = _carry_points(block(points[0], hc), rows, 3, points[0], points[1], hc, hf)
    inside = (points[1] >= points[0][:, :1]) & (points[1] <= points[0][:, -1:])  # (d, n)
    expected = block(points[1], hf).reshape(rows, tau.size, -1, order="F")
    got = carried.reshape(rows, tau.size, -1, order="F")
    assert inside.sum() > 20
    np.testing.assert_allclose(got[:, inside], expected[:, inside], rtol=0, atol=1e-12)


def test_a_rolled_out_guess_starts_the_cold_solve_near_itself():
    # A long race and a time-limited event start from a rolled-out ride that obeys every
    # limit; a short race from the pursuit's own guess, whose cold solve keeps IPOPT's
    # defaults (the 4 km's optimum is the same to the last bit).
    long_race = race(Problem(event=Event(distance_m=20000.0)))
    minute = time_limited(Problem(event=Event(distance_m=None, duration_s=60.0)))
    assert long_race.feasible_guess and minute.feasible_guess
    assert not race(KILO).feasible_guess
    # A target's statement adds a bound its guess need not meet: IPOPT's own start.
    held = targeted(race, 2000.0, "cp")(Problem(event=Event(distance_m=20000.0)), Collocation())
    assert not held.feasible_guess
    near = warm.cold_options(IpoptSettings(), long_race)["ipopt"]
    assert near["mu_init"] == warm.FEASIBLE_GUESS_OPTIONS["mu_init"] < 1e-4
    assert near["perturb_always_cd"] == "yes"
    plain = warm.cold_options(IpoptSettings(), race(KILO))["ipopt"]
    assert "mu_init" not in plain and "perturb_always_cd" not in plain
    assert plain == IpoptSettings().options()["ipopt"]


def test_a_cold_solve_started_near_a_feasible_guess_finds_the_same_optimum():
    method = Collocation(intervals=40)
    plain = PacingOptimizer(KILO, method).solve()
    near = PacingOptimizer(
        KILO,
        method,
        statement=lambda p, m: dataclasses.replace(race(p, m), feasible_guess=True),
    ).solve()
    assert plain.solver.success and near.solver.success
    assert near.timed_s == pytest.approx(plain.timed_s, abs=1e-6)
