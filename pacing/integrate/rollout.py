"""The roll-out: the RK4 step called over chunks of time until a distance or a time is passed.

- :func:`rollout_function`: :func:`pacing.integrate.step.step_function` rolled out with
  ``Function.mapaccum`` over :data:`CHUNK_S` seconds, compiled to native code when a compiler
  is available (gcc with :data:`ROLLOUT_FLAGS` through :mod:`pacing._gcc`, stopped after
  :data:`COMPILE_TIMEOUT_S`) and kept in the cache directory for later processes
  (:mod:`pacing._function_cache`: a new process loads it in milliseconds instead of
  compiling for a second or more), else run in CasADi's virtual machine;
- :func:`roll_out`: the chunks called from a start state until the distance or the time is
  passed, into a :class:`Grid` of the states and records at every step time.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from pacing import _function_cache, _gcc
from pacing._gcc import jit_unavailable
from pacing.integrate.step import RECORD_NAMES, check_dt, record_at, step_function
from pacing.model.dynamics import PARAMETER_NAMES

__all__ = [
    "CHUNKS_RESERVED",
    "CHUNK_S",
    "COMPILER_FLAGS",
    "COMPILE_TIMEOUT_S",
    "ROLLOUT_FLAGS",
    "Grid",
    "compile_function",
    "compiled_or_vm",
    "function_tag",
    "jit_unavailable",
    "roll_out",
    "rollout_function",
]

CHUNK_S = 20.0
"""Duration of one rollout call [s]; a simulation calls it until the distance is reached."""
COMPILER_FLAGS: tuple[str, ...] = ("-O2",)
"""Flags given to gcc for compiled sweeps and tangent roll-outs."""
ROLLOUT_FLAGS: tuple[str, ...] = (
    "-O3",
    "-fno-semantic-interposition",
    "-fno-math-errno",
    "-std=gnu89",
)
"""Flags given to gcc for the simulator's roll-outs (:func:`rollout_function`): CasADi's
helpers (copies, squares) called directly and inlined, not through the library's PLT, and
no ``errno`` kept for ``sqrt``; with ``-std=gnu89`` CasADi's ``casadi_fmin`` and
``casadi_fmax`` are its comparisons (``x < y ? x : y``), inlined, instead of calls of libm's
``fmin`` and ``fmax`` (they differ only where the second argument is NaN and the first is
not, which no roll-out has: each bound is a constant or comes from the same state). None
changes a value (no fast-math, no FMA contraction on x86-64: the 4 km's every state and
record the same to the bit); together they take about 10-15 % off the compiled roll-out
(benchmarks/README.md)."""

COMPILE_TIMEOUT_S = 120.0
"""Longest a compile may take [s]. A compile that takes longer is stopped and the function
runs in CasADi's virtual machine instead (the same numbers, slower). The largest roll-out
(``dt = 0.001`` s, 20,000 steps a call) compiles in about 1 s, so only a stuck compiler
reaches it."""

_ROLLOUTS: dict[tuple[float, int, bool, int | None], tuple[ca.Function, str]] = {}


# --------------------------------------------------------------------------------------------
# Compiled code


def compile_function(function: ca.Function) -> ca.Function:
    """``function`` compiled with :data:`COMPILER_FLAGS` and loaded (:mod:`pacing._gcc`).

    The source and library live in a private temporary directory, removed once the library
    is loaded (or the compile failed or was interrupted), so nothing is left behind.

    Raises
    ------
    KeyboardInterrupt
        If the compile is interrupted (Ctrl-C reaches gcc and this process).
    RuntimeError
        If gcc fails or takes longer than :data:`COMPILE_TIMEOUT_S`, or loading fails.
    """
    return _gcc.compile_function(function, flags=COMPILER_FLAGS, timeout_s=COMPILE_TIMEOUT_S)


def compiled_or_vm(function: ca.Function) -> tuple[ca.Function, bool]:
    """``function`` compiled (:func:`compile_function`), or itself if that cannot be done.

    Returns the function and whether it is compiled. The first failure (no gcc on PATH, a
    compiler or loader error, a compile past :data:`COMPILE_TIMEOUT_S`) is remembered
    (:func:`jit_unavailable`, which a simulation's notes quote) and no further compile is
    tried in the process; an interrupt is not a failure and propagates.

    Warns
    -----
    RuntimeWarning
        Once, when a compile fails (not when there is no gcc): the reason, and that this
        process runs its functions in the VM from then on.
    """
    return _gcc.compiled_or_vm(
        function, flags=COMPILER_FLAGS, timeout_s=COMPILE_TIMEOUT_S, stacklevel=4
    )


def function_tag(dt: float, steps: int) -> str:
    """``"0p01_2000"``: a step [s] and a step count as part of a C function's name."""
    return f"{dt:.9g}".replace(".", "p").replace("-", "m") + f"_{int(steps)}"


def rollout_function(
    dt: float, steps: int, jit: bool = True, lean_iterations: int | None = None
) -> tuple[ca.Function, str]:
    """``steps`` RK4 steps of :func:`step_function` rolled out with ``Function.mapaccum``.

    ``(x0=[s, v], power (3 x steps), p) -> (x (2 x steps), record (len(RECORD_NAMES) x
    steps))``: the state after each step and the record at the start of each. Built once
    per ``(dt, steps, jit, lean_iterations)`` and cached for the process.

    Parameters
    ----------
    dt : float
        Step [s].
    steps : int
        Steps per call.
    jit : bool
        Compile with gcc (:data:`ROLLOUT_FLAGS`), or load the library an earlier process compiled
        (:func:`pacing._function_cache.compiled_or_vm`). If no compiler is found or
        compilation fails, the CasADi virtual machine is used instead (a failed compile warns,
        once a process); the second value returned says which.
    lean_iterations : int, optional
        Newton steps on the lean (:func:`step_function`); None takes the optimiser's.

    Returns
    -------
    casadi.Function, str
        The rollout and ``"casadi-jit"`` or ``"casadi-vm"``.
    """
    dt = check_dt(dt)
    key = (dt, int(steps), bool(jit), lean_iterations)
    if key not in _ROLLOUTS:
        lean = "" if lean_iterations is None else f"_lean{int(lean_iterations)}"
        name = f"rk4_rollout_{function_tag(dt, steps)}{lean}"
        step = step_function(dt, lean_iterations=lean_iterations)
        _ROLLOUTS[key] = _accumulated(step, name, 3, int(steps), jit, ROLLOUT_FLAGS)
    return _ROLLOUTS[key]


def _accumulated(
    step: ca.Function,
    name: str,
    power_rows: int,
    steps: int,
    jit: bool,
    flags: tuple[str, ...] = COMPILER_FLAGS,
) -> tuple[ca.Function, str]:
    """``step`` accumulated over ``steps`` as ``(x0, power, p) -> (x, record)``.

    Compiled with gcc's ``flags`` when ``jit`` (falling back to CasADi's VM); returned with
    which of the two it is.
    """
    rollout = step.mapaccum(f"{name}_map", steps)
    x0 = ca.MX.sym("x0", step.size1_in(0))
    power = ca.MX.sym("power", power_rows, steps)
    p = ca.MX.sym("p", len(PARAMETER_NAMES))
    wrapped = ca.Function(
        name, [x0, power, p], rollout(x0, power, p), ["x0", "power", "p"], ["x", "record"]
    )
    function, compiled = (
        _function_cache.compiled_or_vm(
            wrapped, flags=flags, timeout_s=COMPILE_TIMEOUT_S, stacklevel=4
        )
        if jit
        else (wrapped, False)
    )
    return function, "casadi-jit" if compiled else "casadi-vm"


# --------------------------------------------------------------------------------------------
# Roll-out


@dataclass
class Grid:
    """States and records of a ride at its step times ``t_k`` (the last one included)."""

    t: np.ndarray
    """Step times [s], ``(K+1,)``."""
    s: np.ndarray
    """Wheel distance [m], ``(K+1,)``."""
    v: np.ndarray
    """Centre-of-mass speed [m/s], ``(K+1,)``."""
    rec: np.ndarray
    """:data:`RECORD_NAMES` at each step time, ``(len(RECORD_NAMES), K+1)``."""
    requested: np.ndarray
    """Commanded power at each step time [W], ``(K+1,)``."""
    hermite: bool
    """Crossings on the Hermite interpolant (RK4) or linear within a step (the paper)."""
    lean_iterations: int | None = None
    """Newton steps on the lean of the model that made it (:func:`rollout_function`), for
    records evaluated between its steps; None for the optimiser's count."""


CHUNKS_RESERVED = 16
"""Chunks of :data:`CHUNK_S` for which a roll-out reserves its arrays at once at least (5 min
20 s of riding; a longer ride doubles them as it goes). Pages are only touched as they are
filled."""

RESERVED_BYTES = 64 * 2**20
"""Most a roll-out reserves for its states and records at once beyond :data:`CHUNKS_RESERVED`
[bytes]: up to this, the arrays are reserved for the whole of its longest time (``stop_s``),
so an hour's tangent roll-out never copies them to grow."""


def _reserved(horizon_s: float, dt: float, steps: int, row_bytes: int) -> int:
    """Chunks to reserve for a ride of at most ``horizon_s`` [s] (:data:`RESERVED_BYTES`)."""
    if not math.isfinite(horizon_s):
        return CHUNKS_RESERVED
    needed = math.ceil(horizon_s / (steps * dt)) + 1
    return max(CHUNKS_RESERVED, min(needed, RESERVED_BYTES // (steps * row_bytes)))


def _chunks(
    rollout: ca.Function,
    x: np.ndarray,
    power_at,
    pv,
    dt,
    steps,
    done,
    slope_at=None,
    horizon_s: float = math.inf,
):
    """Call ``rollout`` chunk by chunk from ``x`` until ``done(x, t)``; states and records.

    Numpy arrays are bound to the function's buffers: no copies through ``casadi.DM``.
    CasADi is column-major, so the ``(steps, n)`` C-ordered rows of one array reserved for the
    whole ride are its ``(n, steps)`` matrix, and each chunk is written in place: returned as
    ``(K+1, n_x)`` states (the start included) and ``(K+1, len(RECORD_NAMES))`` records,
    C-ordered, whose last row is left for the caller (the record at the last state).
    The state's and the power input's sizes are the function's: a tangent roll-out
    (:func:`pacing.integrate.tangent.tangent_rollout_function`) carries its sensitivities in
    the state and takes the power's time derivative (``slope_at``, [W/s]) in rows 3-5 of its
    power input. ``horizon_s`` is the longest the ride may last [s] (its ``stop_s``), for the
    room reserved (:func:`_reserved`).
    """
    n_x, n_power = rollout.size1_in(0), rollout.size1_in(1)
    buffer, evaluate = rollout.buffer()
    buffer.set_arg(2, pv.data)
    reserved = _reserved(horizon_s, dt, steps, 8 * (n_x + len(RECORD_NAMES)))
    states = np.empty((reserved * steps + 1, n_x))
    records = np.empty((reserved * steps + 1, len(RECORD_NAMES)))
    states[0], k0 = x, 0
    sampled = _Sampled(power_at, slope_at, n_power, dt, steps)
    while True:
        if k0 + steps >= records.shape[0]:  # a long ride: twice the room
            states, records = (_doubled(array, k0 + 1) for array in (states, records))
        # The start state and the power are read in place (contiguous rows, alive meanwhile).
        buffer.set_arg(0, states[k0].data)
        buffer.set_arg(1, sampled.chunk(k0).data)
        buffer.set_res(0, states[k0 + 1 : k0 + 1 + steps].data)
        buffer.set_res(1, records[k0 : k0 + steps].data)
        evaluate()
        k0 += steps
        if done(states[k0], k0 * dt):
            return states[: k0 + 1], records[: k0 + 1]


CHUNKS_SAMPLED = 4
"""Chunks whose power a roll-out samples in one call (:class:`_Sampled`)."""


class _Sampled:
    """The power input of a roll-out's chunks, sampled :data:`CHUNKS_SAMPLED` chunks a call.

    Each step's three sample times ``t_k``, ``t_k + dt/2``, ``t_k + dt`` for that many chunks
    at once: the ``2 n + 1`` distinct times ``(2 k + j) dt/2`` of ``n`` steps from step ``k``
    (``t_k = k dt`` exactly, and ``t_k + dt`` is ``t_{k+1}``), each sampled once, so one call
    of the power (and of its slope) per 4 chunks, a third fewer samples, and the same
    numbers however the ride is cut into chunks. Ahead of the ride by at most 3 chunks,
    which it may never reach (tens of microseconds of work).
    """

    def __init__(self, power_at, slope_at, n_power: int, dt: float, steps: int):
        self.functions = ((power_at, 0),) if slope_at is None else ((power_at, 0), (slope_at, 3))
        self.dt, self.steps = dt, steps
        self.first, self.values = 0, np.empty((0, n_power))

    def chunk(self, k0: int) -> np.ndarray:
        """``(steps, n_power)`` power input of the chunk from step ``k0``."""
        if not self.first <= k0 < self.first + self.values.shape[0]:
            n = CHUNKS_SAMPLED * self.steps
            times = (2 * k0 + np.arange(2 * n + 1)) * (self.dt / 2)
            values = np.empty((n, self.values.shape[1]))
            for function, row in self.functions:
                sampled = np.asarray(function(times), dtype=float)
                for column in range(3):  # t_k, t_k + dt/2, t_{k+1}
                    values[:, row + column] = sampled[column : column + 2 * n : 2]
            self.first, self.values = k0, values
        return self.values[k0 - self.first : k0 - self.first + self.steps]


def _doubled(array: np.ndarray, filled: int) -> np.ndarray:
    """``array`` with twice its rows, the first ``filled`` copied."""
    grown = np.empty((2 * array.shape[0], array.shape[1]))
    grown[:filled] = array[:filled]
    return grown


def _grid(xs, records, power_at, pv, dt, lean_iterations: int | None = None) -> Grid:
    """The :class:`Grid` of a roll-out's states and records (:func:`_chunks`).

    The record at the last state is evaluated here (with ``lean_iterations``, as the
    roll-out), into the records' last row; ``rec`` is their transposed view, so no
    row-by-row copy is made.
    """
    t = np.arange(xs.shape[0]) * dt
    requested = power_at(t)
    records[-1] = record_at(xs[-1, :2], requested[-1], pv, lean_iterations)
    s, v = np.ascontiguousarray(xs[:, 0]), np.ascontiguousarray(xs[:, 1])
    return Grid(t, s, v, records.T, requested, True, lean_iterations)


def roll_out(
    x0: Sequence[float],
    power_at: Callable[[np.ndarray], np.ndarray],
    pv: np.ndarray,
    dt: float,
    *,
    distance_m: float,
    stop_s: float,
    jit: bool = True,
    lean_iterations: int | None = None,
) -> tuple[Grid, str]:
    """RK4 from ``x0 = [s, v]`` until the distance is passed or ``stop_s`` is reached.

    Rolls out whole chunks of :data:`CHUNK_S` seconds, so the grid usually runs past both.

    Parameters
    ----------
    x0 : sequence of float
        Start state: wheel distance [m] and centre-of-mass speed [m/s].
    power_at : callable
        Commanded power [W] at an array of times [s].
    pv : numpy.ndarray
        :func:`pacing.model.dynamics.parameter_vector` of the problem (float64, contiguous).
    dt : float
        Step [s].
    distance_m, stop_s : float
        Stop once the wheels pass this distance [m] or the time passes this [s].
    jit : bool
        Compile the roll-out (:func:`rollout_function`).
    lean_iterations : int, optional
        Newton steps on the lean (:func:`rollout_function`); None takes the optimiser's.

    Returns
    -------
    Grid, str
        The states and records at every step time, and the back end used.
    """
    steps = max(1, round(CHUNK_S / dt))
    rollout, backend = rollout_function(dt, steps, jit, lean_iterations)
    pv = np.ascontiguousarray(pv, dtype=float)
    x = np.asarray(x0, dtype=float)
    xs, records = _chunks(
        rollout, x, power_at, pv, dt, steps, lambda x, t: x[0] >= distance_m or t >= stop_s,
        horizon_s=stop_s,
    )  # fmt: skip
    return _grid(xs, records, power_at, pv, dt, lean_iterations), backend
