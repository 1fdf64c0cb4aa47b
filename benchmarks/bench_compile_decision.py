"""When compiling a single rider's NLP on a cache miss pays (run by hand).

    python benchmarks/bench_compile_decision.py [--distances 4000 20000 ...] [--hour]

Prints a Markdown table for benchmarks/README.md ("Compile what pays"): for each event, its
intervals and variables, the VM's build and solve (``compile="no"``), then the compile into an
empty private cache and the compiled solve (``compile="yes"``): iterations, wall seconds,
this process's CPU and gcc's (children's) CPU, with the load average before and after. The
cache is a fresh temporary directory, so the user's is neither used nor filled.
"""

import argparse
import dataclasses
import os
import resource
import tempfile
import time

from pacing.io.problems import load_problem
from pacing.optimal.optimizer import IpoptSettings, PacingOptimizer
from pacing.problem import Event, Problem


def _children_cpu():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def measure(problem, compile_mode):
    """(build wall, build CPU, gcc CPU, solve wall, solve CPU, iterations, result)."""
    w0, c0, g0 = time.perf_counter(), time.process_time(), _children_cpu()
    opt = PacingOptimizer(problem, solver=IpoptSettings(compile=compile_mode))
    w1, c1, g1 = time.perf_counter(), time.process_time(), _children_cpu()
    ride = opt.solve()
    w2, c2 = time.perf_counter(), time.process_time()
    variables = opt.transcription.nlp["x"].numel()
    result = ride.finish_distance_m if problem.event.time_limited else ride.timed_s
    return {
        "intervals": sum(opt.intervals.values()), "variables": variables,
        "build": w1 - w0, "build_cpu": c1 - c0, "gcc_cpu": g1 - g0,
        "solve": w2 - w1, "solve_cpu": c2 - c1, "iterations": ride.solver.iterations,
        "result": result, "compiled": opt.library is not None,
    }  # fmt: skip


def report(label, problem):
    os.environ["PACING_CACHE_DIR"] = tempfile.mkdtemp(prefix="pacing-bench-decision-")
    vm = measure(problem, "no")
    c = measure(problem, "yes")
    print(
        f"| {label} | {vm['intervals']} | {vm['variables']} | {vm['iterations']} | "
        f"{vm['build']:.1f} + {vm['solve']:.1f} s ({vm['solve_cpu']:.1f} s CPU) | "
        f"{c['build']:.1f} s ({c['gcc_cpu']:.1f} s gcc CPU) + {c['solve']:.1f} s "
        f"({c['solve_cpu']:.1f} s CPU) | {c['iterations']} | "
        f"{vm['result']:.6f} / {c['result']:.6f} | {os.getloadavg()[0]:.2f} |",
        flush=True,
    )


def background(label, problem):
    """``compile="auto"`` on a miss in the background window: the VM's solve beside gcc."""
    os.environ["PACING_CACHE_DIR"] = tempfile.mkdtemp(prefix="pacing-bench-decision-")
    w0, c0, g0 = time.perf_counter(), time.process_time(), _children_cpu()
    opt = PacingOptimizer(problem)
    w1 = time.perf_counter()
    first = opt.solve(warm_start=False)
    w2, c2 = time.perf_counter(), time.process_time()
    waited = opt.pending is not None and opt.pending.wait()
    w3, g3 = time.perf_counter(), _children_cpu()
    second = opt.solve(warm_start=False)
    w4, c4 = time.perf_counter(), time.process_time()
    print(
        f"| {label}, in the background | build {w1 - w0:.1f} s, VM solve {w2 - w1:.1f} s "
        f"({first.solver.iterations} iterations, compiled {first.solver.compiled}), then "
        f"{w3 - w2:.1f} s waiting for gcc ({waited}; gcc {g3 - g0:.1f} s CPU); the first run "
        f"{w3 - w0:.1f} s wall, {c2 - c0:.1f} s CPU | next solve {w4 - w3:.1f} s "
        f"({c4 - c2:.1f} s CPU, compiled {second.solver.compiled}) | "
        f"{first.timed_s:.6f} / {second.timed_s:.6f} | {os.getloadavg()[0]:.2f} |",
        flush=True,
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--distances", type=float, nargs="*", default=[4000, 10000, 20000])
    parser.add_argument("--hour", action="store_true", help="the hour for the default rider")
    parser.add_argument("--background", type=float, nargs="*", default=[],
                        help="distances compiled in the background (compile='auto')")  # fmt: skip
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()}\n")
    print("| event | intervals | variables | iterations | VM: build + solve | compiled: "
          "build (compile) + solve | iterations | result VM / compiled | load |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for d in args.distances:
        report(f"{d / 1000:g} km", Problem(event=Event(distance_m=d)))
    for d in args.background:
        background(f"{d / 1000:g} km", Problem(event=Event(distance_m=d)))
    if args.hour:
        hour = load_problem("hour")
        report("hour, default rider", dataclasses.replace(hour, rider=Problem().rider))
    print(f"\nload average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
