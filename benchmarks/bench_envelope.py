"""Long races in blocks of laps against the full mesh (python benchmarks/bench_envelope.py).

Each race is solved twice from a cold start in this process: with the middle laps in blocks
(the default ``Collocation()``, :mod:`pacing.optimal.envelope`) and with every lap on the
mesh (``Collocation(block_laps=0)``, which starts a long race from its coarse solve). Prints
a Markdown table: the finish (or the distance at the gun) of each, their difference, the
race intervals, iterations and solve time (the compiled NLP where the cache holds one,
else CasADi's VM: the solve times compare like with like only within a row), and then the
replay of the hour's plan in blocks through the simulator. ``--blocks N`` sets the blocks'
most laps.
"""

import argparse
import dataclasses
import os
import warnings

import numpy as np

import pacing
from pacing.optimal.collocation import BLOCK_LAPS, Collocation
from pacing.optimal.optimizer import PacingOptimizer
from pacing.problem import Event
from pacing.profile import PowerProfile
from pacing.simulation import simulate

RACES = (
    ("20 km", "default", {"distance_m": 20000.0}, {}),
    ("50 km", "default", {"distance_m": 50000.0}, {}),
    ("50 km, CP 440 W", "default", {"distance_m": 50000.0}, {"cp_w": 440.0}),
    ("100 km", "default", {"distance_m": 100000.0}, {}),
    ("30 km at altitude", "altitude", {"distance_m": 30000.0}, {}),
    ("the hour", "hour", {}, {}),
)


def problem_of(name, event, rider):
    problem = pacing.load_problem(name)
    return dataclasses.replace(
        problem,
        event=dataclasses.replace(problem.event, **event),
        rider=dataclasses.replace(problem.rider, **rider),
    )


def solved(problem, block_laps):
    optimizer = PacingOptimizer(problem, Collocation(block_laps=block_laps))
    ride = optimizer.solve()
    race = sum(n for name, n in optimizer.intervals.items() if name.startswith("race"))
    return ride, race


def replay_gap(problem, ride):
    """Largest gap [m] between the plan's distance and its replay's, on a 5 s grid."""
    t, p = ride.power_against_time()
    cp = problem.rider.cp_w
    profile = PowerProfile.from_points(np.append(t, [t[-1] + 1e-3, t[-1] + 100.0]), [*p, cp, cp])
    longer = dataclasses.replace(problem, event=Event(distance_m=ride.finish_distance_m + 500))
    replay = simulate(longer, profile, dt=0.01)
    grid = np.arange(0.0, ride.finish_time_s, 5.0)
    gap = np.interp(grid, replay.series["time_s"], replay.series["distance_m"]) - np.interp(
        grid, ride.series["time_s"], ride.series["distance_m"]
    )
    at_end = np.interp(ride.finish_time_s, replay.series["time_s"], replay.series["distance_m"])
    return float(np.abs(gap).max()), float(at_end - ride.finish_distance_m)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--blocks", type=int, default=BLOCK_LAPS)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    print(f"load {os.getloadavg()[0]:.2f}; blocks of at most {args.blocks} laps")
    print("| race | in blocks | full mesh | difference | race intervals | iterations | solve |")
    print("|---|---|---|---|---|---|---|")
    for label, name, event, rider in RACES:
        problem = problem_of(name, event, rider)
        (blocked, n_b), (full, n_f) = solved(problem, args.blocks), solved(problem, 0)
        if problem.event.time_limited:
            a, b, unit, small = blocked.finish_distance_m, full.finish_distance_m, "m", "mm"
        else:
            a, b, unit, small = blocked.finish_time_s, full.finish_time_s, "s", "ms"
        print(
            f"| {label} | {a:.6f} {unit} | {b:.6f} {unit} | {1e3 * (a - b):+.3f} {small} "
            f"| {n_b} / {n_f} | {blocked.solver.iterations} / {full.solver.iterations} "
            f"| {blocked.solver.solve_s:.2f} / {full.solver.solve_s:.2f} s |"
        )
    hour = problem_of("hour", {}, {})
    ride, _ = solved(hour, args.blocks)
    worst, end = replay_gap(hour, ride)
    print(
        f"\nthe hour's plan in blocks replayed (RK4, 0.01 s): the distance at most {worst:.2f} m "
        f"from the plan's, {end:+.2f} m at the gun; load {os.getloadavg()[0]:.2f}"
    )


if __name__ == "__main__":
    main()
