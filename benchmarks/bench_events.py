"""Solve time of the optimiser against the event's length, from 1 km to the hour.

Run by hand: ``python benchmarks/bench_events.py [--distances 1000 4000 ...] [--variants]``.
Prints a Markdown table for benchmarks/README.md: each event's intervals, IPOPT iterations
(a long race's coarse solve's included, :mod:`pacing.optimal.warm`), build and solve wall
time and the process's CPU time (one fresh build and cold solve each, in one process) for
the default rider and for CP 440 W with W' 20 kJ, then the built-in ``hour`` problem. ``--variants``
adds the statements measured against each other (the plain pursuit, the length's smoothing
alone, the rolled-out guess alone).
"""

import argparse
import dataclasses
import os
import time

from pacing.io.problems import load_problem
from pacing.optimal.events import ROLLED_GUESS_FROM_M, _smoothed, guessed, race, steady_guess
from pacing.optimal.optimizer import PacingOptimizer
from pacing.optimal.rider import pursuit
from pacing.problem import Event, Problem, Rider

RIDERS = {"CP 460 W, W' 25 kJ": Rider(), "CP 440 W, W' 20 kJ": Rider(cp_w=440.0, w_prime_j=20e3)}


def smoothing_only(problem, method):
    """The pursuit with the length's smoothing and its own guess."""
    return pursuit(problem, _smoothed(method, problem.event.distance_m))


def guess_only(problem, method):
    """The pursuit with the rolled-out guess at every length and the default smoothing."""
    return guessed(
        pursuit(problem, method), steady_guess(problem, distance_m=problem.event.distance_m)
    )


STATEMENTS = {"race (default)": race, "pursuit": pursuit, "smoothing only": smoothing_only,
              "guess only": guess_only}  # fmt: skip


def run(problem: Problem, statement=None) -> dict:
    t0, c0 = time.perf_counter(), time.process_time()
    opt = PacingOptimizer(problem, statement=statement)
    build = time.perf_counter() - t0
    result = opt.solve()
    return {
        "cpu_s": time.process_time() - c0,
        "intervals": sum(opt.intervals.values()),
        "iterations": result.solver.iterations,
        "build_s": build,
        "solve_s": result.solver.solve_s,
        "status": result.solver.status,
        "result": result.finish_distance_m if problem.event.time_limited else result.timed_s,
    }


def row(label, rider, r) -> str:
    unit = "m" if label == "hour" else "s"
    return (
        f"| {label} | {rider} | {r['intervals']} | {r['iterations']} | {r['build_s']:.2f} | "
        f"{r['solve_s']:.2f} | {r['build_s'] + r['solve_s']:.2f} | {r['cpu_s']:.2f} | "
        f"{r['result']:.4f} {unit} | "
        f"{r['status']} |"
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument(
        "--distances", type=float, nargs="+", default=[1000, 4000, 10000, 20000, 50000]
    )
    parser.add_argument("--variants", action="store_true")
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f}; rolled guess beyond "
          f"{ROLLED_GUESS_FROM_M:g} m")  # fmt: skip
    print()
    print("| event | rider | intervals | iterations | build [s] | solve [s] | total [s] | "
          "CPU [s] | result | status |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    names = STATEMENTS if args.variants else {"race (default)": race}
    for d in args.distances:
        for label, rider in RIDERS.items():
            problem = Problem(rider=rider, event=Event(distance_m=d))
            for name, statement in names.items():
                tag = f"{d / 1000:g} km" + (f", {name}" if args.variants else "")
                print(row(tag, label, run(problem, statement)), flush=True)
    hour = load_problem("hour")
    print(row("hour", "built-in `hour`", run(hour)), flush=True)
    default_rider = dataclasses.replace(hour, rider=Problem().rider)
    print(row("hour", "default rider", run(default_rider)), flush=True)
    print()
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
