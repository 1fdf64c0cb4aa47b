"""Sweeps: one question asked of many scenarios, on this machine's cores or a Dask cluster.

A scenario is the base problem with some values changed (``{"rider.cda_m2": 0.18}``, keys as
:func:`pacing.problem.with_value` takes them). :func:`sweep` optimises each (or, with a power
profile, replays it) and returns one row per scenario: its values, the finish, the solver's
status and iterations, and the seconds it took. A scenario that cannot be built or solved is
a row with its status, never the end of the sweep.

Scenarios come from a grid, a table or random draws around the base problem
(:mod:`pacing.scenarios`, re-exported here; for the uncertainty of a plan:
:func:`spread_summary`).

The scenarios are solved along a path through parameter space (a grid's snake, else nearest
to nearest, :mod:`pacing.neighbours`), cut into one lane per worker; each scenario starts,
primal and dual, from the prediction of its lane's solved neighbours, and IPOPT's barrier
parameter from :data:`WARM_MU_INIT`. A lane's chunks go out one after another, each with the
lane's last solutions, to a pool of worker processes (forked where safe,
:mod:`pacing._pool`) that keep their optimisers (the NLP built once a process). With a
``dask.distributed`` client every chunk goes at once to its workers, each warm-started
within itself (:func:`solve_chunk`). Without splits asked, the ride of a solve is not built:
the finish is the last knot's time.
"""

from __future__ import annotations

import functools
import math
import os
import time
import warnings
from collections.abc import Callable, Generator, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from pacing._pool import pool_feed
from pacing.cluster import SCHEDULER_TIMEOUT_S, answered, results
from pacing.frames import require_pandas
from pacing.neighbours import (
    HISTORY,
    coordinates,
    lanes,
    nearest_path,
    predicted,
)
from pacing.problem import (
    Problem,
    check_problem,
    check_single_rider,
    with_value,
)
from pacing.profile import PowerProfile
from pacing.scenarios import (
    DEFAULT_MAX_SCENARIOS,
    MAX_SCENARIOS,
    Axis,
    check_count,
    check_keys,
    grid_scenarios,
    parse_axis,
    sample_scenarios,
)

if TYPE_CHECKING:
    from pacing.optimal.nlp_cache import CompileMode

__all__ = [
    "DEFAULT_MAX_SCENARIOS",
    "MAX_SCENARIOS",
    "SWEEP_COLUMNS",
    "Axis",
    "check_keys",
    "grid_scenarios",
    "parse_axis",
    "sample_scenarios",
    "solve_chunk",
    "spread_summary",
    "sweep",
]

SWEEP_COLUMNS = ("scenario", "finish_time_s", "status", "success", "iterations", "seconds")
"""Columns of every row, beside the scenario's own values (and ``splits_s`` when asked)."""


# --------------------------------------------------------------------------------------------
# Solving


COMPILE_PER_WORKER = 20
"""Optimisations per worker from which a sweep compiles its NLP by default. The compile
(about 7 s of wall time, once per machine, then cached) saves about 0.35 s of each solve of
the default problem (27 warm-started iterations at 6 ms instead of 19 ms): it pays after
about 20 solves a worker (benchmarks/README.md, "Compiled NLP")."""

WARM_MU_INIT = 1e-9
"""IPOPT's barrier parameter at the start of a sweep's warm solve (:class:`IpoptSettings`
``warm_mu_init``): its starts are predicted from solved neighbours, close enough to begin
below the tolerance (6.9 iterations a scenario of a 10 x 10 CdA x CP grid against 13.2 from
1e-6, the finishes within 0.4 microseconds; benchmarks/README.md, "Sweeps that
warm-start")."""

_OPTIMIZERS: list = []
"""Optimisers this process built, kept between chunks (and Dask tasks) for warm starts."""


def _optimizer_for(problem: Problem, compile_mode: CompileMode = "auto"):
    from pacing.optimal.optimizer import IpoptSettings, PacingOptimizer

    for optimizer in _OPTIMIZERS:
        if optimizer.settings.compile != compile_mode:
            continue
        try:
            optimizer.check_compatible(problem)
        except ValueError:
            continue
        return optimizer
    settings = IpoptSettings(compile=compile_mode, warm_mu_init=WARM_MU_INIT)
    optimizer = PacingOptimizer(problem, solver=settings)
    _OPTIMIZERS.append(optimizer)
    return optimizer


def _compile_mode(mode: str, power: PowerProfile | None, count: int, workers: int) -> CompileMode:
    """The optimisers' :class:`IpoptSettings` ``compile`` for ``count`` scenarios.

    ``"auto"`` compiles (once per machine, :mod:`pacing.optimal.nlp_cache`) from
    :data:`COMPILE_PER_WORKER` optimisations per worker on, where it pays; a replay solves
    nothing.
    """
    from pacing.optimal.nlp_cache import check_compile_mode

    checked = check_compile_mode("sweep: compile", mode)
    if power is not None:
        return "no"
    if checked == "auto":
        return "yes" if count >= COMPILE_PER_WORKER * max(1, workers) else "auto"
    return "yes" if checked == "yes" else "no"


def _prepared(problem: Problem, mode: CompileMode) -> CompileMode:
    """Build the sweep's compiled NLP here, once, before the workers look for it.

    Returns the mode for the workers: ``"auto"`` (use what is cached) if the compile could
    not be done here, so that they do not each try and fail again.
    """
    if mode != "yes":
        return mode
    try:
        optimizer = _optimizer_for(problem, mode)
    except (ValueError, TypeError, ArithmeticError, RuntimeError):
        return mode  # the base problem itself fails: its scenarios' rows will say why
    return mode if optimizer.library is not None else "auto"


def _row(index: int, values: Mapping[str, Any], splits: bool) -> dict[str, Any]:
    row = {"scenario": index, **values, "finish_time_s": math.nan, "status": "", "success": False}
    row.update(iterations=-1, seconds=0.0)
    if splits:
        row["splits_s"] = []
    return row


def _solve_one(
    base: Problem,
    values,
    power: PowerProfile | None,
    row: dict,
    compile_mode: CompileMode = "auto",
    start: Callable[[tuple], Mapping[str, np.ndarray] | None] | None = None,
) -> dict[str, Any] | None:
    """Fill ``row`` with the outcome of one scenario; every failure is its status.

    ``start(structure)``: the primal-dual point the solve of the NLP of that structure starts
    from (:func:`_start`); without one, IPOPT's cold start. Returns the solution of a
    successful solve, with its ``"structure"``.
    """
    from pacing.simulation import simulate

    problem = base
    for key, value in values.items():
        problem = with_value(problem, key, value)
    if power is None:
        return _optimised(problem, row, compile_mode, start)
    result = simulate(problem, power)
    row["status"] = "finished" if result.finished else "not finished"
    row["success"] = bool(result.success and result.finished)
    if result.finished and result.finish_time_s is not None:
        row["finish_time_s"] = float(result.finish_time_s)
    if "splits_s" in row:
        row["splits_s"] = [float(split.time_s) for split in result.splits]
    return None


def _optimised(problem: Problem, row: dict, compile_mode: CompileMode, start) -> dict | None:
    """Fill ``row`` with the optimum of ``problem``; its solution if the solve converged.

    Without splits the ride is not built, only its knots (``rides`` False: 57 of
    146 ms of CPU a warm-started scenario saved).
    """
    optimizer = _optimizer_for(problem, compile_mode)
    start = start(optimizer.structure) if start else None
    if start is not None:
        optimizer.warm_from(start)
    optimizer.rides = "splits_s" in row
    result = optimizer.solve(problem, warm_start=start is not None)
    row.update(status=result.solver.status, iterations=result.solver.iterations)
    row["success"] = bool(result.success and result.finished)
    if result.finished:
        row["finish_time_s"] = float(result.finish_time_s)
    if "splits_s" in row:
        row["splits_s"] = [float(split.time_s) for split in result.splits]
    solution = optimizer.solution
    return {**solution, "structure": optimizer.structure} if result.success and solution else None


def solve_chunk(
    base: Problem,
    chunk: Sequence[tuple[int, Mapping[str, Any]]],
    power: PowerProfile | None = None,
    splits: bool = False,
    compile_mode: CompileMode = "auto",
) -> list[dict[str, Any]]:
    """Rows of the scenarios ``(index, values)`` of a chunk, solved in order in this process.

    What a worker runs: optimisers are kept in the process between calls, and each solve
    after the first is warm-started (primal and dual) from the solutions of the chunk's
    scenarios solved before it (:func:`pacing.neighbours.predicted`); ``compile_mode`` is
    their :class:`IpoptSettings` ``compile``. A scenario the problem refuses (a value out of
    range) or whose solve raises is a row with ``"invalid: ..."`` or ``"error: ..."`` as
    status.
    """
    points = coordinates([values for _, values in chunk])
    rows, _ = _solved_along(base, chunk, points, power, splits, compile_mode, [])
    return rows


def _start(point, history, structure: tuple) -> dict[str, np.ndarray] | None:
    """A start for ``point`` from ``history``'s solutions of the NLP of ``structure`` only."""
    # PacingOptimizer.structure, not the size: a lap more moves a long race's blocks only
    same = [(p, s) for p, s in history if s.get("structure") == structure]
    return predicted(point, same)


def _solved_along(base, chunk, points, power, splits, compile_mode, history):
    """Rows of ``chunk``'s scenarios solved in order, and the ``(point, solution)`` solved."""
    rows, solved, history = [], [], list(history)
    for (index, values), point in zip(chunk, points, strict=True):
        row = _row(index, values, splits)
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                start = functools.partial(_start, point, history) if power is None else None
                solution = _solve_one(base, values, power, row, compile_mode, start)
            if solution is not None:
                solved.append((point, solution))
                history = [*history, (point, solution)][-HISTORY:]
        except (ValueError, TypeError) as exc:
            row["status"] = f"invalid: {exc}"
        except (ArithmeticError, RuntimeError) as exc:
            row["status"] = f"error: {type(exc).__name__}: {exc}"
        row["seconds"] = time.perf_counter() - t0
        rows.append(row)
    return rows, solved


def _solve_task(task: tuple) -> tuple[int, list[dict[str, Any]], list]:
    """What a worker runs: one chunk of a lane, started from the lane's solved history."""
    lane, *args = task
    return (lane, *_solved_along(*args))


class _Lanes:
    """The scenarios in lanes (one per worker), each lane's chunks one after the other.

    A chunk goes out when the one before it in its lane is back, with the lane's last
    :data:`HISTORY` solutions, so each scenario starts from its neighbours solved before it
    whichever process solves it. A grid keeps its snake (``ordered``); other scenarios go in
    :func:`pacing.neighbours.nearest_path` order.
    """

    def __init__(self, base, todo: list[dict], workers: int, power, splits, mode, ordered):
        points = coordinates(todo)
        order = list(range(len(todo))) if ordered else nearest_path(points)
        self.base, self.power, self.splits, self.mode = base, power, splits, mode
        self.points = points
        self.todo = todo
        self.pending = [_cut(lane) for lane in lanes(order, workers)]
        self.history: list[list] = [[] for _ in self.pending]

    def first(self) -> list[tuple]:
        """The first chunk of every lane."""
        return [self._task(lane) for lane in range(len(self.pending)) if self.pending[lane]]

    def follow(self, done: tuple) -> tuple | None:
        """The next chunk of the lane of the chunk ``done`` (None at the lane's end)."""
        lane, _, solved = done
        self.history[lane] = [*self.history[lane], *solved][-HISTORY:]
        return self._task(lane) if self.pending[lane] else None

    def chunks(self) -> list[list[tuple[int, dict]]]:
        """Every chunk, lane after lane, as ``(index, values)`` pairs: for a cluster."""
        return [[(i, self.todo[i]) for i in chunk] for lane in self.pending for chunk in lane]

    def _task(self, lane: int) -> tuple:
        indexes = self.pending[lane].pop(0)
        chunk = [(i, self.todo[i]) for i in indexes]
        points = self.points[indexes]
        args = (self.base, chunk, points, self.power, self.splits, self.mode)
        return (lane, *args, self.history[lane])


def _cut(lane: list[int]) -> list[list[int]]:
    """A lane's chunks: about four per lane (a progress report each), at most 25 scenarios."""
    size = max(1, min(25, math.ceil(len(lane) / 4)))
    return [lane[i : i + size] for i in range(0, len(lane), size)]


def _run_local(lanes_: _Lanes, workers: int) -> Generator[tuple]:
    if workers == 1:
        task: tuple | None
        for task in lanes_.first():
            while task is not None:
                done = _solve_task(task)
                yield done
                task = lanes_.follow(done)
        return
    yield from pool_feed(_solve_task, lanes_.first(), workers, lanes_.follow, "pacing.sweep")


def _run_dask(lanes_: _Lanes, client, timeout_s) -> Generator[tuple]:
    """The lanes' chunks mapped at once on the cluster, each warm-started within itself."""
    chunks = lanes_.chunks()
    count = len(chunks)
    futures = client.map(
        solve_chunk,
        [lanes_.base] * count,
        chunks,
        [lanes_.power] * count,
        [lanes_.splits] * count,
        [lanes_.mode] * count,
        pure=False,
    )
    for rows in results(client, futures, timeout_s):
        yield -1, rows, []


def sweep(
    problem: Problem,
    grid: Mapping[str, Sequence[float]] | Sequence[Axis] | None = None,
    *,
    scenarios: Sequence[Mapping[str, Any]] | None = None,
    power: PowerProfile | None = None,
    client: Any = None,
    workers: int | None = None,
    splits: bool = False,
    progress: Callable[[int, int], None] | None = None,
    as_frame: bool | None = None,
    compile: str = "auto",
    timeout_s: float = SCHEDULER_TIMEOUT_S,
    max_scenarios: int = DEFAULT_MAX_SCENARIOS,
):
    """Optimise (or, with ``power``, replay) every scenario: one row each.

    Parameters
    ----------
    problem : Problem
        The base problem; each scenario changes some of its values.
    grid : mapping or sequence of Axis, optional
        Keys and their values (``{"rider.cda_m2": [0.18, 0.19], "rider.cp_w": [440, 460]}``):
        every combination is a scenario.
    scenarios : sequence of mapping, optional
        Or the scenarios themselves, one mapping of keys to values each.
    power : PowerProfile, optional
        Replay this profile in each scenario instead of optimising.
    client : dask.distributed.Client, optional
        Run on that cluster's workers; default: this machine's cores.
    workers : int, optional
        Local worker processes (default: the cores; 1 solves in this process), one lane of
        scenarios each. Forked on Linux where safe; spawned elsewhere, when a script must
        call ``sweep`` under ``if __name__ == "__main__":`` (a script that does not is
        refused at once, RuntimeError naming the guard).
    splits : bool
        Add each scenario's half-lap times (``splits_s``).
    progress : callable, optional
        ``progress(done, total)`` after each chunk.
    as_frame : bool, optional
        Return a pandas DataFrame (default: when pandas is installed), else a list of dicts.
    compile : {"auto", "yes", "no"}
        Evaluate the NLP as compiled code (:mod:`pacing.optimal.nlp_cache`), built here once before
        the workers start (a Dask worker on another machine builds its own, once):
        ``"auto"`` compiles from :data:`COMPILE_PER_WORKER` optimisations per worker on, and
        below that uses a cached library if there is one; ``"yes"`` always; ``"no"`` never.
    timeout_s : float
        With ``client``: the longest the scheduler may leave a question unanswered
        (:data:`pacing.cluster.SCHEDULER_TIMEOUT_S`); then TimeoutError.
    max_scenarios : int
        Most scenarios taken (default :data:`DEFAULT_MAX_SCENARIOS`, at most
        :data:`MAX_SCENARIOS`); a grid or list with more is a ValueError before any solve.

    Returns
    -------
    pandas.DataFrame or list of dict
        One row per scenario, in scenario order: ``scenario`` (its number), its values, then
        ``finish_time_s`` (NaN if none), ``status``, ``success``, ``iterations`` (-1 for a
        replay), ``seconds``.
    """
    check_problem("sweep", problem)
    check_single_rider("sweep", problem)
    todo = _scenarios(grid, scenarios, max_scenarios)
    check_keys(dict.fromkeys(k for s in todo for k in s), "the sweep's scenarios")
    workers = _workers(workers, len(todo))
    cores = workers if client is None else _threads(client, timeout_s)
    mode = _prepared(problem, _compile_mode(compile, power, len(todo), cores))
    lanes_count = cores if client is not None else workers
    paths = _Lanes(problem, todo, lanes_count, power, splits, mode, ordered=grid is not None)
    runs = _run_dask(paths, client, timeout_s) if client is not None else _run_local(paths, workers)
    rows: list[dict] = []
    try:
        for _, done, _ in runs:
            rows += done
            if progress is not None:
                progress(len(rows), len(todo))
    finally:
        runs.close()  # the pool stops now, also when progress() raised
    rows.sort(key=lambda row: row["scenario"])
    return _table(rows, as_frame)


def _threads(client, timeout_s: float) -> int:
    """The cluster's worker threads (the scheduler's answer, within ``timeout_s``)."""
    return sum(answered(client.nthreads, timeout_s, client).values())


def _scenarios(grid, scenarios, max_scenarios: int) -> list[dict]:
    if (grid is None) == (scenarios is None):
        raise ValueError("sweep: give either a grid or the scenarios, not both or neither")
    if scenarios is not None:
        check_count(len(scenarios), max_scenarios)
        todo = [dict(s) for s in scenarios]
    else:
        axes = [Axis(k, tuple(v)) for k, v in grid.items()] if isinstance(grid, Mapping) else grid
        sizes = " x ".join(f"{axis.key} {len(axis.values)}" for axis in axes)
        count = math.prod(len(axis.values) for axis in axes)
        check_count(count, max_scenarios, f" in the grid ({sizes})")
        todo = grid_scenarios(list(axes))
    if not todo or len(todo) > MAX_SCENARIOS:
        raise ValueError(f"sweep: from 1 to {MAX_SCENARIOS} scenarios, got {len(todo)}")
    return todo


def _workers(workers: int | None, count: int) -> int:
    if workers is None:
        return max(1, min(os.cpu_count() or 1, count))
    if not isinstance(workers, int) or isinstance(workers, bool) or not 1 <= workers <= 256:
        raise ValueError(f"sweep: workers must be a whole number from 1 to 256, got {workers!r}")
    return min(workers, count)


def _table(rows: list[dict], as_frame: bool | None):
    if as_frame is False:
        return rows
    if as_frame:
        return require_pandas("sweep(as_frame=True)").DataFrame(rows)
    try:
        import pandas
    except ImportError:
        return rows
    return pandas.DataFrame(rows)


def spread_summary(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The spread of the finish and of each half-lap time over the scenarios that finished.

    Returns ``{"count", "finished", "finish_time_s": {mean, std, p5, p50, p95},
    "splits": [{half_lap, mean_s, std_s, p5_s, p95_s}, ...]}`` (splits when the rows have
    them).
    """
    done = [r for r in rows if r["success"]]
    finish = np.array([r["finish_time_s"] for r in done], dtype=float)
    summary: dict[str, Any] = {"count": len(rows), "finished": len(done)}
    summary["finish_time_s"] = _stats(finish)
    laps: list[Sequence[float]] = [r["splits_s"] for r in done if r.get("splits_s")]
    width = min((len(s) for s in laps), default=0)
    table = np.array([s[:width] for s in laps], dtype=float).reshape(len(laps), width)
    summary["splits"] = [
        {"half_lap": k + 1, **{f"{n}_s": v for n, v in _stats(table[:, k]).items()}}
        for k in range(width)
    ]
    return summary


def _stats(values: np.ndarray) -> dict[str, float]:
    if values.size == 0:
        return dict.fromkeys(("mean", "std", "p5", "p50", "p95"), math.nan)
    p5, p50, p95 = np.percentile(values, [5, 50, 95])
    std = float(np.std(values, ddof=1)) if values.size > 1 else 0.0
    return {"mean": float(np.mean(values)), "std": std, "p5": p5, "p50": p50, "p95": p95}
