"""Wall-clock helpers shared by the benchmark scripts."""

import statistics
import time

REPEATS = 21


def clock(func, repeats=REPEATS):
    """Median and minimum wall time of ``func()`` [s]."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return statistics.median(times), min(times)


def once(func):
    """Wall time of one call of ``func()`` [s] and its value."""
    start = time.perf_counter()
    value = func()
    return time.perf_counter() - start, value
