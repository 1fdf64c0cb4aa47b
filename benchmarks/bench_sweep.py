"""Sweep throughput: 100 CdA x CP scenarios optimised on local workers and on a Dask cluster.

Run by hand: ``python benchmarks/bench_sweep.py [--dask] [--workers 1 2]``. Prints, for each
run, scenarios per second, the IPOPT iterations (total and per scenario), the wall time, the
CPU time of this process and of its workers (user + sys), and the load average. The grid is
solved in lanes through parameter space, one per worker, each scenario warm-started from its
solved neighbours (pacing.neighbours).
"""

import argparse
import os

from _timing import once

from pacing import load_problem
from pacing.sweeps import parse_axis, sweep

GRID = ("rider.cda_m2=0.17:0.23:10", "rider.cp_w=400:500:10")


def _cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def report(label, seconds, cpu, rows):
    failed = sum(not row["success"] for row in rows)
    iterations = sum(row["iterations"] for row in rows)
    load = os.getloadavg()[0]
    print(
        f"{label:28} {len(rows)} scenarios in {seconds:6.1f} s ({len(rows) / seconds:5.2f}/s), "
        f"{iterations} iterations ({iterations / len(rows):.1f} each), CPU {cpu:.1f} s, "
        f"load {load:.2f}, {failed} failed"
    )


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--dask", action="store_true", help="also on a two-worker LocalCluster")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    problem = load_problem()
    axes = [parse_axis(item) for item in GRID]
    for workers in args.workers:
        cpu = _cpu()
        seconds, rows = once(lambda w=workers: sweep(problem, axes, workers=w, as_frame=False))
        report(f"local, {workers} worker(s)", seconds, _cpu() - cpu, rows)
    if args.dask:
        from distributed import Client, LocalCluster

        with (
            LocalCluster(
                n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
            ) as cluster,
            Client(cluster) as client,
        ):
            seconds, rows = once(lambda: sweep(problem, axes, client=client, as_frame=False))
            report("Dask LocalCluster, 2 workers", seconds, 0.0, rows)


if __name__ == "__main__":
    main()
