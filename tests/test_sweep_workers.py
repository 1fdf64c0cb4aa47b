"""Sweeps in lanes: warm starts from solved neighbours, and the worker processes they run in."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from pacing.io.problems import load_problem
from pacing.neighbours import coordinates, lanes, nearest_path, predicted
from pacing.optimal.optimizer import PacingOptimizer
from pacing.problem import with_value
from pacing.sweeps import grid_scenarios, parse_axis, sweep


def test_a_start_predicted_from_neighbours_is_exact_for_a_linear_solution():
    # x = A p + b: the least-squares linear fit of the neighbours reproduces it; 1e-12 is
    # round-off. On a grid that is x(i, j-1) + x(i-1, j) - x(i-1, j-1).
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(5, 2)), rng.normal(size=5)

    def solution(p):
        x = a @ p + b
        return {"x": x, "lam_x": 2 * x, "lam_g": x[:2]}

    solved = [np.array(p, dtype=float) for p in [(0, 0), (0, 1), (1, 0)]]
    history = [(p, solution(p)) for p in solved]
    start = predicted(np.array([1.0, 1.0]), history)
    assert start is not None
    for key, value in solution(np.array([1.0, 1.0])).items():
        np.testing.assert_allclose(start[key], value, atol=1e-12)
    alone = predicted(np.array([0.0, 0.5]), history[:1])  # one solved point: that one
    assert alone is not None and np.array_equal(alone["x"], history[0][1]["x"])
    assert predicted(np.array([0.0, 0.0]), []) is None


def test_a_grid_keeps_its_snake_and_is_cut_into_contiguous_lanes():
    axes = [parse_axis("rider.cda_m2=0.17:0.23:4"), parse_axis("rider.cp_w=400:500:4")]
    points = coordinates(grid_scenarios(axes))
    assert points.min() == 0 and points.max() == 1  # each key scaled to its range
    order = nearest_path(points)
    assert order == list(range(16))  # ties go to the earlier point: the snake
    steps = np.abs(np.diff(points[order], axis=0)).sum(axis=1)
    assert np.allclose(steps, 1 / 3)  # one step of one axis each
    assert lanes(order, 2) == [list(range(8)), list(range(8, 16))]
    assert lanes(order[:3], 5) == [[0], [1], [2]]


def test_scattered_scenarios_are_ordered_each_to_its_nearest():
    scenarios = [{"rider.cp_w": v} for v in (400.0, 480.0, 410.0, 470.0, 420.0)]
    assert nearest_path(coordinates(scenarios)) == [0, 2, 4, 3, 1]


def test_a_two_worker_grid_matches_cold_solves_within_a_millisecond():
    problem = load_problem()
    grid = {"rider.cda_m2": [0.18, 0.19, 0.2], "rider.cp_w": [430.0, 460.0, 490.0]}
    rows = sweep(problem, grid, workers=2, as_frame=False, compile="no")
    cold = PacingOptimizer(problem)
    assert [row["scenario"] for row in rows] == list(range(9))
    for row in rows:
        scenario = with_value(problem, "rider.cda_m2", row["rider.cda_m2"])
        alone = cold.solve(with_value(scenario, "rider.cp_w", row["rider.cp_w"]), warm_start=False)
        assert row["success"] and row["iterations"] > 0
        # the bound for a sweep's answers: 1 ms of the cold solve's finish
        assert row["finish_time_s"] == pytest.approx(alone.finish_time_s, abs=1e-3)


def _script(tmp_path, body: str):
    path = tmp_path / "study.py"
    path.write_text(textwrap.dedent(body), encoding="utf-8")
    # the timeout is the test: before, an unguarded script respawned dying workers for ever
    return subprocess.run(
        [sys.executable, str(path)], capture_output=True, text=True, timeout=180, cwd=tmp_path
    )


SWEEP = "from pacing import load_problem\nfrom pacing.sweeps import sweep\n"
CALL = (
    'rows = sweep(load_problem(), {"rider.cda_m2": [0.19, 0.2]}, workers=2, as_frame=False,'
    ' compile="no")'
)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forks on Linux only")
def test_an_unguarded_script_forks_its_workers_and_finishes(tmp_path):
    done = _script(tmp_path, SWEEP + CALL + '\nprint("rows", len(rows))\n')
    assert done.returncode == 0 and done.stdout.strip() == "rows 2", done.stderr


def test_an_unguarded_script_that_cannot_fork_is_refused_at_once_naming_the_guard(tmp_path):
    body = SWEEP + textwrap.dedent(
        """
        import threading
        stop = threading.Event()
        threading.Thread(target=stop.wait).start()  # no daemon: the workers are spawned
        try:
            CALL
        finally:
            stop.set()
        """
    ).replace("CALL", CALL)
    done = _script(tmp_path, body)
    last = done.stderr.strip().splitlines()[-1]
    assert done.returncode == 1 and last.startswith("RuntimeError: pacing.sweep:"), done.stderr
    assert 'if __name__ == "__main__":' in last and "study.py (line 8)" in last
    assert done.stderr.count("RuntimeError:") == 1  # no worker started, none died


def test_a_guarded_script_spawns_its_workers_where_it_cannot_fork(tmp_path):
    body = SWEEP + textwrap.dedent(
        """
        import threading

        if __name__ == "__main__":
            stop = threading.Event()
            threading.Thread(target=stop.wait).start()
            try:
                CALL
                print("rows", len(rows), all(r["success"] for r in rows))
            finally:
                stop.set()
        """
    ).replace("CALL", CALL)
    done = _script(tmp_path, body)
    assert done.returncode == 0 and done.stdout.strip() == "rows 2 True", done.stderr


def test_a_sweep_over_the_distance_starts_each_nlp_from_its_own_solutions():
    # The distance changes the NLP's size: a start is predicted only from solutions of the
    # same NLP, so every scenario solves (a start of another size was a broadcast error, each
    # such row "invalid"). Each finish is the cold solve's within IPOPT's tolerance.
    problem = load_problem()
    grid = {"event.distance_m": [500.0, 750.0], "rider.cda_m2": [0.19, 0.2]}
    rows = sweep(problem, grid, workers=1, as_frame=False, compile="no")
    assert [row["status"] for row in rows] == ["Solve_Succeeded"] * 4
    for row in rows:
        scenario = with_value(with_value(problem, "event.distance_m", row["event.distance_m"]),
                              "rider.cda_m2", row["rider.cda_m2"])  # fmt: skip
        cold = PacingOptimizer(scenario, solver=None).solve()
        # 1e-5 s: both converged to IPOPT's tolerance; a start of another size was no start
        assert row["finish_time_s"] == pytest.approx(cold.finish_time_s, abs=1e-5)
