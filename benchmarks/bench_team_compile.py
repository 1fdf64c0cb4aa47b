"""The team pursuit's cold start: compiling its NLP into an empty cache (run by hand).

    python benchmarks/bench_team_compile.py [--search]

Prints a Markdown table for benchmarks/README.md ("Team pursuit: the cold search"): the
generation of each C piece (seconds and size), gcc on all pieces in parallel and the link
(wall and CPU seconds), the build of the optimiser in all, and the default plan solved from
the library (iterations, finish, IPOPT's time in the Hessian and the Jacobian). With
``--search`` the full search follows, so that the row "cold search" is the time a first
``pacing optimize --problem team-pursuit`` spends. The load average is printed before and
after (the machine is shared: every figure is wall-clock under that load). The cache is a
fresh temporary directory, so the user's is neither used nor filled.
"""

import argparse
import os
import resource
import tempfile
import time

from _timing import once  # benchmarks/_timing.py

import pacing
from pacing import _gcc
from pacing.team.optimizer import TeamOptimizer, default_plan
from pacing.team.search import optimize_team


def row(name, value):
    print(f"| {name} | {value} |")


def _cpu_children():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _instrument():
    """Wrap the compile service to time each piece's generation and gcc's run."""
    generate, compile_library = _gcc.generate, _gcc.compile_library

    def timed_generate(name, functions, directory):
        seconds, path = once(lambda: generate(name, functions, directory))
        row(f"generate {name}", f"{seconds:.1f} s, {os.path.getsize(path) / 1e6:.2f} MB")
        return path

    def timed_compile(*args, **kwargs):
        cpu = _cpu_children()
        seconds, path = once(lambda: compile_library(*args, **kwargs))
        row("generating and gcc, the pieces in parallel, then the link", f"{seconds:.1f} s wall, "
            f"{_cpu_children() - cpu:.1f} s CPU")  # fmt: skip
        return path

    _gcc.generate, _gcc.compile_library = timed_generate, timed_compile


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--search", action="store_true", help="run the full search after")
    args = parser.parse_args()
    os.environ["PACING_CACHE_DIR"] = tempfile.mkdtemp(prefix="pacing-bench-compile-")
    print(f"load average before: {os.getloadavg()}\n")
    print("| measurement | value |\n|---|---|")
    _instrument()
    problem = pacing.load_problem("team-pursuit")
    start = time.perf_counter()
    build, optimizer = once(lambda: TeamOptimizer(problem))
    row("build, compiled into an empty cache", f"{build:.1f} s")
    solve, ride = once(lambda: optimizer.solve(plan=default_plan(problem)))
    stats = optimizer.solver.stats()
    row("the default plan, compiled", f"{solve:.2f} s, {ride.solver.iterations} iterations, "
        f"finish {ride.finish_time_s:.9f} s, Hessian {stats['t_wall_nlp_hess_l']:.2f} s, "
        f"Jacobian {stats['t_wall_nlp_jac_g']:.2f} s")  # fmt: skip
    if args.search:
        wall, search = once(lambda: optimize_team(problem, optimizer=optimizer))
        row("full search from the compiled library", f"{wall:.1f} s, {search.solves} solves, "
            f"{search.best.finish_time_s:.3f} s")  # fmt: skip
        row("cold search (build, then the search)", f"{time.perf_counter() - start:.1f} s")
    print(f"\nload average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
