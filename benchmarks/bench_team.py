"""Time to the optimal team pursuit plan (run by hand).

    python benchmarks/bench_team.py          # builds into an empty cache first
    python benchmarks/bench_team.py --warm   # the compiled NLP from the user's cache only
    python benchmarks/bench_team.py --warm --nothing-ahead   # no solves ahead on an idle worker

Prints a Markdown table for benchmarks/README.md: building the team NLP (compiled into an
empty cache, then from the cache; expanded and unexpanded for CasADi's VM), one solve of a
given plan (order, turns, pull-off) each way, the full search over turns, pull-off and
orders (:func:`pacing.team.search.optimize_team`) with every solve's time, the replay of the
optimum, and the optimum's figures against published ones. The machine's load average is
printed beside them (other jobs slow every figure), and beside the search and the given
plan their iterations (per solve) and the CPU time of the process and its workers. The
cache is a temporary directory, so the user's is neither used nor filled; with ``--warm``
the user's cache is used and only the search and the given plan are measured.
"""

import dataclasses
import os
import platform
import sys
import tempfile
import time

import casadi as ca
from _timing import once  # benchmarks/_timing.py

import pacing
from pacing.team import search as search_module
from pacing.team import workers
from pacing.team.optimizer import TEAM_SETTINGS, TeamOptimizer, default_plan
from pacing.team.search import optimize_team
from pacing.team.simulation import replay_optimum


def row(name, value):
    print(f"| {name} | {value} |")


def cpu_s():
    """CPU time of this process and its ended children [s]."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def counted(func):
    """``func()``'s wall [s], CPU [s], value, and every solve's iterations and batch sizes."""
    iterations, sizes, solve = [], [], workers.Workers.solve

    def counting(self, plans, starts=None):
        rides = solve(self, plans, starts)
        sizes.append(len(plans))
        iterations.extend(r.solver.iterations for r in rides)
        return rides

    workers.Workers.solve = counting
    try:
        c0, t0 = cpu_s(), time.perf_counter()
        value = func()
        return time.perf_counter() - t0, cpu_s() - c0, value, iterations, sizes
    finally:
        workers.Workers.solve = solve


def search_rows(problem, optimizer, label):
    """The search's row: wall, CPU, solves, batches, iterations; returns the search."""
    load = os.getloadavg()[0]
    wall, cpu, search, iterations, sizes = counted(
        lambda: optimize_team(problem, optimizer=optimizer)
    )
    row(
        f"full search, {label}, {os.cpu_count()} workers",
        f"{wall:.1f} s wall, {cpu:.1f} s CPU (load {load:.1f} to {os.getloadavg()[0]:.1f}), "
        f"{search.solves} solves in {search.batches} batches {sizes}, "
        f"{search.ahead[0]} solved ahead ({search.ahead[1]} of them asked for), "
        f"{search.best.finish_time_s:.3f} s",
    )
    row(
        "iterations per solve",
        f"{sum(iterations) / len(iterations):.1f} mean, {iterations}",
    )
    return search


def given_row(optimizer, plan, label):
    """One given plan solved from the statement's guess: wall, CPU, iterations."""
    c0 = time.process_time()
    wall, ride = once(lambda: optimizer.solve(plan=plan))
    row(
        f"one given plan ({label}), compiled NLP from the cache",
        f"{wall:.2f} s wall, {time.process_time() - c0:.2f} s CPU (load "
        f"{os.getloadavg()[0]:.1f}), {ride.solver.iterations} iterations, "
        f"{ride.finish_time_s:.3f} s",
    )


def warm_main():
    """The search and one given plan, the compiled NLP from the user's cache."""
    problem = pacing.load_problem("team-pursuit")
    print(f"Python {platform.python_version()}, CasADi {ca.__version__}, {os.cpu_count()} cores")
    print(f"load average before: {os.getloadavg()[0]:.2f}\n")
    print("| measurement | value |\n|---|---|")
    build, optimizer = once(lambda: TeamOptimizer(problem))
    row("build, compiled, from the cache", f"{build:.2f} s")
    given_row(optimizer, default_plan(problem), "the default plan")
    search = search_rows(problem, optimizer, "compiled NLP from the cache")
    given_row(optimizer, search.best.plan, "the best")
    print(f"\nload average after: {os.getloadavg()[0]:.2f}")


def main():
    if "--nothing-ahead" in sys.argv[1:]:  # the search's idle worker waits (the before)
        search_module.SOLVE_AHEAD = False
    if "--warm" in sys.argv[1:]:
        return warm_main()
    os.environ["PACING_CACHE_DIR"] = tempfile.mkdtemp(prefix="pacing-bench-team-")
    problem = pacing.load_problem("team-pursuit")
    plan = default_plan(problem)
    print(f"Python {platform.python_version()}, CasADi {ca.__version__}, {os.cpu_count()} cores")
    print(f"load average before: {os.getloadavg()[0]:.2f}\n")
    print("| measurement | value |\n|---|---|")
    settings = {
        "compiled, empty cache (the default)": TEAM_SETTINGS,
        "compiled, from the cache (the default)": TEAM_SETTINGS,
        "VM, expanded (without a compiler)": dataclasses.replace(TEAM_SETTINGS, compile="no"),
        "VM, unexpanded": dataclasses.replace(TEAM_SETTINGS, compile="no", expand=False),
    }
    builds = {}
    for label, solver in settings.items():
        build, optimizer = once(lambda s=solver: TeamOptimizer(problem, solver=s))
        builds[label] = build
        solve, ride = once(lambda o=optimizer: o.solve(plan=plan))
        row(f"build, {label}", f"{build:.2f} s")
        row(
            f"one plan (the default plan), {label}",
            f"{solve:.2f} s, {ride.solver.iterations} iterations, {ride.finish_time_s:.3f} s",
        )
    compile_s = next(iter(builds.values()))
    optimizer = TeamOptimizer(problem)  # compiled, from the cache
    t0 = time.perf_counter()
    search = search_rows(problem, optimizer, "compiled NLP from the cache")
    wall, best = time.perf_counter() - t0, search.best
    given_row(optimizer, best.plan, "the best")
    serial_s, serial = once(lambda: optimize_team(problem, optimizer=optimizer, workers=1))
    row(
        "the same search, one solve after another (workers=1)",
        f"{serial_s:.1f} s, {serial.solves} solves, {serial.best.finish_time_s:.3f} s "
        f"({serial_s / serial.solves:.2f} s a solve)",
    )
    row("full search after a compile into an empty cache", f"{wall + compile_s:.1f} s")
    replay_s, replay = once(lambda: replay_optimum(best))
    row(
        "replay of the optimum (RK4, dt 0.02 s)",
        f"{replay_s:.2f} s, finish {replay.finish_time_s - best.finish_time_s:+.4f} s",
    )
    splits = {s.distance_m: s.time_s for s in best.splits}
    row("best plan", f"order {best.plan.order}, turns {best.plan.turns}, pull-off "
        f"after turn {best.plan.pull_off}")  # fmt: skip
    off = next(r for r in best.riders if not r.finishes)
    row("pull-off", f"{off.name} at {off.pulled_off_at_m:.0f} m")
    row("first km / mean km", f"{splits[1000.0]:.2f} s / {best.finish_time_s / 4:.2f} s")
    row(
        "W' left (min) per rider",
        ", ".join(f"{r.name} {r.w_prime_min_j:.0f} J" for r in best.riders),
    )
    print(f"\nload average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
