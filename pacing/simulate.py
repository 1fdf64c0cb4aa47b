"""Forward simulation: ride a power-against-time profile through the model.

:func:`simulate` integrates the model of :mod:`pacing.model` over time, from rest on the
pursuit line (or at the event's flying-start speed), until the rider has covered the event
distance on the wheel path, and returns a :class:`SimulationResult` with the finish time,
lap and half-lap splits, time series and W' balance.

Two procedures are offered (:class:`Integrator`):

``rk4`` (default)
    Classic fourth-order Runge-Kutta at a fixed step ``dt`` (0.05 s by default) on the state
    (wheel distance ``s``, centre-of-mass speed ``v``): ``ds/dt = v_wheel``, ``dv/dt = a``,
    both from ``pacing.model.build_model().dynamics``. The commanded power is sampled at the
    stage times ``t``, ``t + dt/2`` and ``t + dt`` (linear interpolation of the profile) and
    turned into the pedal force by ``pedal_force``, which clips it to the pedalling limit at
    the current cadence, finite at rest, so a standing start needs no fudge speed. One CasADi
    step function (SX, common subexpressions shared) is rolled out with
    ``Function.mapaccum`` over chunks of :data:`CHUNK_S` seconds until the distance is
    reached; the rollout is compiled with CasADi's JIT (gcc) when it can be, else it runs in
    CasADi's virtual machine, and is cached per ``(dt, steps, jit)``. Speed and distance may
    not decrease: a rider at rest with too little power to move stays at rest (rolling
    resistance cannot push the bicycle backwards), ``v = max(v, 0)`` after each step.
    Crossing times (finish, splits) are found on the cubic Hermite interpolant of distance
    against time through both ends of the step, with the wheel speeds there as slopes
    (fourth-order, like the integrator), not by linear interpolation.
``paper``
    The paper's own procedure (Lukes et al. 2012, "Solution procedure", Calculations 1-4):
    explicit steps of 0.05 s, primed with 0.05 m/s for a standing start, ``F_T = eta P / v``
    with no pedalling limit, everything in a step evaluated at its start (the speed ``v_k``
    and the wheel position ``s_k``, which gives the track's curvature and banking): eq. 9-10
    for ``alpha`` and ``r_m``, camber and scrub (eq. 16), forces (eq. 3-7), the speed by
    explicit Euler ``v_{k+1} = v_k + dt a_k``, the centre-of-mass distance from the average
    speed ``(v_k + v_{k+1}) dt / 2`` and the wheel distance from it by eq. 11,
    ``x_wh = x_m r_wh / r_m``. The wheel speed of the step is its wheel distance over ``dt``.
    Crossings are interpolated linearly within the step, which is what constant wheel speed
    over the step means. Plain numpy with the functions of :mod:`pacing.physics`.

W' does not feed back into either procedure: the W' balance is computed afterwards from the
power actually applied (pedal force times speed) with :mod:`pacing.energy`, by the
differential model (Skiba et al. 2015, the default series) and by the integral model
(Skiba et al. 2012, with its tau or Bartram et al. 2018's).
"""

from __future__ import annotations

import enum
import math
import os
import shutil
import tempfile
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import casadi as ca
import numpy as np

from pacing import energy, physics
from pacing.energy import TauModel
from pacing.io import results as results_io
from pacing.io.power import PowerProfile
from pacing.model import AUX_NAMES, PARAMETER_NAMES, build_model, parameter_vector
from pacing.problem import GenericProfile, Problem

__all__ = [
    "CHUNK_S",
    "JIT_OPTIONS",
    "PAPER_DT_S",
    "PAPER_PRIMING_SPEED_MPS",
    "RECORD_NAMES",
    "RK4_DT_S",
    "SERIES_NAMES",
    "Integrator",
    "Lap",
    "PowerSource",
    "SimulationResult",
    "SlipInterval",
    "Split",
    "WPrimeMinimum",
    "hermite",
    "power_source",
    "record_function",
    "rollout_function",
    "simulate",
    "step_function",
    "time_limit_s",
]

RK4_DT_S = 0.05
"""Default step of the RK4 procedure [s]: the paper's step, but fourth order. Against a
converged step (0.00125 s) it moves the default 4 km time by 6 microseconds and simulates
4 km in about 6 ms (benchmarks/README.md); smaller steps buy nothing but time."""

PAPER_DT_S = 0.05
"""Step of the paper's procedure [s] (Lukes et al. 2012, "Input")."""

PAPER_PRIMING_SPEED_MPS = 0.05
"""Speed the paper's procedure is primed with for a standing start [m/s]."""

CHUNK_S = 20.0
"""Duration of one rollout call [s]; the simulation calls it until the distance is reached."""

JIT_OPTIONS: dict[str, Any] = {
    "jit": True,
    "compiler": "shell",
    # Source and objects go to the system's temporary folder, never the user's directory.
    "jit_name": "pacing_jit",
    "jit_options": {"flags": ["-O2"], "directory": tempfile.gettempdir() + os.sep},
}
"""CasADi options used to compile the rollout."""

RECORD_NAMES: tuple[str, ...] = ("v_wheel_mps", "accel_mps2", *AUX_NAMES)
"""Quantities recorded at the start of each step: wheel speed, acceleration and the model's
``aux`` output (:data:`pacing.model.AUX_NAMES`)."""

SERIES_NAMES: tuple[str, ...] = (
    "time_s",
    "distance_m",
    "power_w",
    "power_requested_w",
    "power_limit_w",
    "speed_com_mps",
    "speed_wheel_mps",
    "lean_deg",
    "camber_deg",
    "rolling_force_n",
    "drag_force_n",
    "normal_force_n",
    "slip_ratio",
    "cadence_rpm",
    "w_prime_balance_j",
    "w_prime_balance_integral_j",
    "region",
)
"""Names of :attr:`SimulationResult.series`, in order."""

_REC = {name: i for i, name in enumerate(RECORD_NAMES)}
_W_PRIME = PARAMETER_NAMES.index("w_prime_j")
_CLIP_TOLERANCE_W = 1e-6
"""Requested minus applied power above which power counts as clipped [W]."""


class Integrator(enum.StrEnum):
    """Procedure of :func:`simulate`."""

    RK4 = "rk4"
    """Fixed-step classic Runge-Kutta on the CasADi model, pedalling limit applied."""
    PAPER = "paper"
    """The explicit procedure of Lukes et al. (2012), Calculations 1-4."""


# --------------------------------------------------------------------------------------------
# Result objects


@dataclass(frozen=True)
class Split:
    """Time at which the wheels cross a distance from the start."""

    distance_m: float
    """Race distance on the wheel path [m]."""
    time_s: float
    """Time from the start [s], interpolated at the crossing."""
    lap: bool
    """True at a whole number of laps, False at a half lap."""


@dataclass(frozen=True)
class Lap:
    """One lap (or the last part lap) of the race."""

    number: int
    """Lap number from 1."""
    distance_m: float
    """Race distance at the end of the lap [m]."""
    time_s: float
    """Cumulative time at the end of the lap [s]."""
    lap_time_s: float
    """Time for this lap [s]."""
    length_m: float
    """Length of this lap [m] (the lap length, or less for a last part lap)."""
    mean_power_w: float
    """Time-mean applied power over the lap [W]."""

    @property
    def mean_wheel_speed_mps(self) -> float:
        """Lap length over lap time [m/s] (what a trackside timer measures)."""
        return self.length_m / self.lap_time_s

    @property
    def mean_wheel_speed_kmh(self) -> float:
        """Mean wheel speed [km/h]."""
        return 3.6 * self.mean_wheel_speed_mps


@dataclass(frozen=True)
class WPrimeMinimum:
    """Lowest W' balance of a ride and where it happened."""

    balance_j: float
    """Lowest balance [J]; negative if more than W' was spent."""
    time_s: float
    """Time of the lowest balance [s]."""
    distance_m: float
    """Race distance at that time [m]."""
    fraction_used: float
    """Share of W' used at the lowest point, ``(W' - balance)/W'`` [-]."""
    model: str
    """The W' balance model (and tau model) used."""
    tau_s: float | None = None
    """Recovery time constant of the integral model [s]; None for the differential model."""


@dataclass(frozen=True)
class SlipInterval:
    """A stretch where the side-to-normal force ratio (eq. 17) exceeds the tyre's friction."""

    start_m: float
    """Race distance where the ratio first exceeds the friction [m]."""
    end_m: float
    """Race distance where it falls back below [m]."""
    peak_ratio: float
    """Ratio of largest magnitude in the stretch (signed: positive pushes up the banking)."""
    peak_at_m: float
    """Race distance of the peak [m]."""


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """What :func:`simulate` found. Arrays are read-only; compare results field by field."""

    finish_time_s: float | None
    """Time at which the wheels cross the finish [s]; None if the ride did not finish."""
    finished: bool
    """Whether the event distance was reached."""
    distance_m: float
    """Event distance [m]."""
    distance_reached_m: float
    """Distance covered when the simulation ended [m]; the event distance if finished."""
    time_reached_s: float
    """Time when the simulation ended [s]: the finish time, or the end of the power profile."""
    splits: tuple[Split, ...]
    """Every half lap and lap crossed, in order (``lap`` flags whole laps)."""
    laps: tuple[Lap, ...]
    """One row per lap completed (and a last part lap if the distance is not whole laps)."""
    kilometres: tuple[Split, ...]
    """Times at every whole kilometre crossed."""
    series: Mapping[str, np.ndarray]
    """Time series at every step and at the end (names :data:`SERIES_NAMES`); lean is from
    the vertical, ``90 deg - alpha``; ``region`` is a :class:`pacing.velodrome.Region` value."""
    mean_power_w: float
    """Time-mean applied power over the ride [W]."""
    w_prime_minimum: WPrimeMinimum
    """Lowest W' balance by the differential model (Skiba et al. 2015)."""
    w_prime_minimum_integral: WPrimeMinimum
    """Lowest W' balance by the integral model (Skiba et al. 2012, tau as requested)."""
    clipped_time_s: float
    """Time during which the pedalling limit cut the requested power [s]."""
    clipped_energy_j: float
    """Requested work the pedalling limit did not let through [J]."""
    slip: tuple[SlipInterval, ...]
    """Where the tyres would slip (eq. 17 ratio above ``bike.lateral_friction``)."""
    mode: Integrator
    """Procedure used."""
    dt_s: float
    """Time step [s]."""
    power_source: str
    """What was ridden: the problem's generic profile or a file's path."""
    problem_name: str
    """Name of the problem."""
    air_density_kg_m3: float
    """Air density used (eq. 12-14) [kg/m^3]."""
    backend: str
    """How the steps were computed: ``"casadi-jit"``, ``"casadi-vm"`` or ``"numpy"``."""
    wall_time_s: float
    """Wall-clock time of the simulation [s]."""
    lateral_friction: float
    """Lateral friction coefficient the slip check used [-] (``bike.lateral_friction``)."""
    warnings: tuple[str, ...] = ()
    """The RuntimeWarnings issued (profile ended early, slip, W' model notes)."""
    notes: tuple[str, ...] = ()
    """What was done: power source and its notes, continuation, clipping, start."""

    @property
    def lap_splits(self) -> tuple[Split, ...]:
        """Splits at whole laps only."""
        return tuple(s for s in self.splits if s.lap)

    def series_every(self, every_s: float | None = 0.1) -> dict[str, np.ndarray]:
        """The series decimated to one sample every ``every_s`` seconds, and the last sample.

        ``None`` keeps every step. The decimation keeps whole steps (``every_s`` is rounded
        to a multiple of ``dt``); the finish or end sample is always kept.
        """
        n = self.series["time_s"].size
        if every_s is None:
            keep = np.arange(n)
        else:
            if not every_s > 0:
                raise ValueError(f"every_s must be > 0 s, got {every_s!r}")
            stride = max(1, round(every_s / self.dt_s))
            keep = np.unique(np.append(np.arange(0, n, stride), n - 1))
        return {name: np.asarray(values)[keep] for name, values in self.series.items()}

    def summary(self) -> dict[str, Any]:
        """Everything but the series and the lap table, as a plain dict.

        Half-lap and kilometre splits, W' minima and slip stretches are lists of dicts.
        """
        return {
            "problem": self.problem_name,
            "mode": str(self.mode),
            "dt_s": self.dt_s,
            "backend": self.backend,
            "power_source": self.power_source,
            "air_density_kg_m3": self.air_density_kg_m3,
            "finish_time_s": self.finish_time_s,
            "finished": self.finished,
            "distance_m": self.distance_m,
            "distance_reached_m": self.distance_reached_m,
            "time_reached_s": self.time_reached_s,
            "mean_power_w": self.mean_power_w,
            "w_prime_minimum": _asdict(self.w_prime_minimum),
            "w_prime_minimum_integral": _asdict(self.w_prime_minimum_integral),
            "clipped_time_s": self.clipped_time_s,
            "clipped_energy_j": self.clipped_energy_j,
            "lateral_friction": self.lateral_friction,
            "slip": [_asdict(s) for s in self.slip],
            "half_lap_splits": [_asdict(s) for s in self.splits],
            "kilometre_splits": [
                {"distance_m": s.distance_m, "time_s": s.time_s} for s in self.kilometres
            ],
            "warnings": list(self.warnings),
            "notes": list(self.notes),
            "wall_time_s": self.wall_time_s,
        }

    def lap_rows(self) -> list[dict[str, Any]]:
        """One dict per lap: number, distance, cumulative and lap time, mean speed and power."""
        return [
            {
                "lap": lap.number,
                "distance_m": lap.distance_m,
                "time_s": lap.time_s,
                "lap_time_s": lap.lap_time_s,
                "mean_wheel_speed_kmh": lap.mean_wheel_speed_kmh,
                "mean_power_w": lap.mean_power_w,
            }
            for lap in self.laps
        ]

    def to_dict(self, every_s: float | None = 0.1) -> dict[str, Any]:
        """The result as JSON-ready data.

        Keys are those of :meth:`summary`, plus ``splits`` (one entry per lap, see
        :meth:`lap_rows`), ``series`` (all of :data:`SERIES_NAMES`, equal lengths,
        decimated by :meth:`series_every`) and ``series_every_s``. Finish and splits are
        always at full resolution.
        """
        document = results_io.result_document(
            self.summary(), self.series_every(every_s), self.lap_rows()
        )
        document["series_every_s"] = every_s
        return document

    def write_json(self, path: str | Path, every_s: float | None = 0.1) -> Path:
        """Write :meth:`to_dict` to a JSON file."""
        return results_io.write_json(path, self.to_dict(every_s))

    def write_csv(self, path: str | Path, every_s: float | None = 0.1) -> Path:
        """Write the series (decimated by :meth:`series_every`) to a CSV file."""
        finish = "not finished" if self.finish_time_s is None else f"{self.finish_time_s:.4f} s"
        comments = (
            f"pacing simulation: problem {self.problem_name}, mode {self.mode}, "
            f"dt {self.dt_s:g} s, power {self.power_source}",
            f"finish {finish}; distance reached {self.distance_reached_m:.3f} m",
        )
        return results_io.write_series_csv(path, self.series_every(every_s), comments=comments)


def _asdict(obj) -> dict[str, Any]:
    return {name: getattr(obj, name) for name in obj.__dataclass_fields__}


# --------------------------------------------------------------------------------------------
# CasADi step and rollout


def _stage(model, track: ca.Function, s, v, power, p):
    """Wheel speed, acceleration and aux of the model at one state and commanded power."""
    kb = track(s, p)
    force = model.pedal_force(power, v, kb[0], p)
    xdot, v_wheel, aux = model.dynamics(ca.vertcat(v, p[_W_PRIME]), force, kb, p)
    return v_wheel, xdot[0], aux


def _symbols():
    x = ca.SX.sym("x", 2)
    power = ca.SX.sym("power", 3)
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    return x, power, p


def _build_step(dt: float, track: ca.Function | None) -> ca.Function:
    model = build_model()
    track = model.track if track is None else track
    x, power, p = _symbols()
    s, v = x[0], x[1]
    ds1, dv1, aux = _stage(model, track, s, v, power[0], p)
    ds2, dv2, _ = _stage(model, track, s + dt / 2 * ds1, v + dt / 2 * dv1, power[1], p)
    ds3, dv3, _ = _stage(model, track, s + dt / 2 * ds2, v + dt / 2 * dv2, power[1], p)
    ds4, dv4, _ = _stage(model, track, s + dt * ds3, v + dt * dv3, power[2], p)
    s_next = s + dt / 6 * (ds1 + 2 * ds2 + 2 * ds3 + ds4)
    v_next = v + dt / 6 * (dv1 + 2 * dv2 + 2 * dv3 + dv4)
    # At rest with too little power the model's acceleration is negative (rolling resistance
    # acts whatever the speed); a bicycle at rest stays at rest instead of rolling backwards.
    x_next = ca.vertcat(ca.fmax(s_next, s), ca.fmax(v_next, 0))
    record = ca.vertcat(ds1, dv1, aux)
    return ca.Function(
        "rk4_step",
        [x, power, p],
        [x_next, record],
        ["x", "power", "p"],
        ["x_next", "record"],
        {"cse": True},
    )


_STEPS: dict[float, ca.Function] = {}
_ROLLOUTS: dict[tuple[float, int, bool], tuple[ca.Function, str]] = {}
_RECORD: list[ca.Function] = []
_JIT_UNAVAILABLE: list[str] = []


def step_function(dt: float, track: ca.Function | None = None) -> ca.Function:
    """One classic RK4 step of the model as a CasADi function.

    ``(x=[s, v], power=[P(t), P(t + dt/2), P(t + dt)], p) -> (x_next, record)``: wheel
    distance ``s`` [m] and centre-of-mass speed ``v`` [m/s] after ``dt``, and the quantities
    :data:`RECORD_NAMES` at the start of the step. Power is the commanded crank power [W],
    clipped to the pedalling limit inside each stage; ``p`` is
    :func:`pacing.model.parameter_vector`.

    Parameters
    ----------
    dt : float
        Step [s], > 0.
    track : casadi.Function, optional
        ``(s, p) -> [kappa, beta]``; the velodrome of the parameters by default
        (:attr:`pacing.model.Model.track`). Tests pass a straight or a constant bend.
    """
    dt = _check_dt(dt)
    if track is not None:
        return _build_step(dt, track)
    if dt not in _STEPS:
        _STEPS[dt] = _build_step(dt, None)
    return _STEPS[dt]


def record_function() -> ca.Function:
    """``(x=[s, v], power, p) -> record``: :data:`RECORD_NAMES` at one state (CasADi VM)."""
    if not _RECORD:
        model = build_model()
        x, power, p = _symbols()
        v_wheel, accel, aux = _stage(model, model.track, x[0], x[1], power[0], p)
        _RECORD.append(
            ca.Function(
                "record",
                [x, power[0], p],
                [ca.vertcat(v_wheel, accel, aux)],
                ["x", "power", "p"],
                ["record"],
            )
        )
    return _RECORD[0]


def _wrap(name: str, rollout: ca.Function, steps: int, jit: bool) -> ca.Function:
    """The rollout with ``p`` given once (broadcast over the steps), compiled if ``jit``."""
    x0 = ca.MX.sym("x0", 2)
    power = ca.MX.sym("power", 3, steps)
    p = ca.MX.sym("p", len(PARAMETER_NAMES))
    wrapped = ca.Function(
        name, [x0, power, p], rollout(x0, power, p), ["x0", "power", "p"], ["x", "record"],
        JIT_OPTIONS if jit else {},
    )  # fmt: skip
    if jit:
        # Evaluate once so that a compiler failure shows here, not in the caller's loop.
        wrapped(np.zeros(2), np.zeros((3, steps)), parameter_vector(Problem().parameters()))
    return wrapped


def rollout_function(dt: float, steps: int, jit: bool = True) -> tuple[ca.Function, str]:
    """``steps`` RK4 steps of :func:`step_function` rolled out with ``Function.mapaccum``.

    ``(x0=[s, v], power (3 x steps), p) -> (x (2 x steps), record (len(RECORD_NAMES) x
    steps))``: the state after each step and the record at the start of each. Built once
    per ``(dt, steps, jit)`` and cached for the process.

    Parameters
    ----------
    dt : float
        Step [s].
    steps : int
        Steps per call.
    jit : bool
        Compile with CasADi's JIT (gcc, ``-O2``). If no compiler is found or compilation
        fails, the CasADi virtual machine is used instead, silently; the second value
        returned says which.

    Returns
    -------
    casadi.Function, str
        The rollout and ``"casadi-jit"`` or ``"casadi-vm"``.
    """
    dt = _check_dt(dt)
    key = (dt, int(steps), bool(jit))
    if key in _ROLLOUTS:
        return _ROLLOUTS[key]
    rollout = step_function(dt).mapaccum("rk4_rollout", int(steps))
    built = (_wrap("rk4_rollout_vm", rollout, int(steps), False), "casadi-vm")
    if jit and not _JIT_UNAVAILABLE:
        if shutil.which("gcc") is None:
            _JIT_UNAVAILABLE.append("no gcc on PATH")
        else:
            tag = f"{dt:.9g}".replace(".", "p").replace("-", "m")
            try:
                compiled = _wrap(f"rk4_rollout_{tag}_{steps}", rollout, int(steps), True)
                built = (compiled, "casadi-jit")
            except Exception as exc:  # any compiler or loader failure: use the VM
                _JIT_UNAVAILABLE.append(f"{type(exc).__name__}: {exc}")
    _ROLLOUTS[key] = built
    return built


def _check_dt(dt) -> float:
    value = float(dt)
    if not (math.isfinite(value) and 0 < value <= 1.0):
        raise ValueError(f"dt must be in (0, 1] s, got {dt!r}")
    return value


# --------------------------------------------------------------------------------------------
# Power source


@dataclass(frozen=True)
class PowerSource:
    """The power a simulation rides: commanded power against time, and where it ends."""

    power_at: Callable[[np.ndarray], np.ndarray]
    stop_s: float  # end of the power (inf if it never ends)
    label: str
    notes: tuple[str, ...]


def power_source(problem: Problem, power, continue_with_generic: bool = False) -> PowerSource:
    """What :func:`simulate` rides: a file's profile, the generic one, or the two joined.

    Parameters are as for :func:`simulate`; a profile that is neither a
    :class:`~pacing.io.power.PowerProfile`, a :class:`~pacing.problem.GenericProfile` nor None
    is a ValueError.
    """
    generic = problem.profile
    if power is None or isinstance(power, GenericProfile):
        own = power is None
        profile = generic if own else power
        label = "generic profile of the problem" if own else "generic profile"
        last_t, last_p = profile.time_s[-1], profile.power_w[-1]
        return PowerSource(
            profile.power_at,
            math.inf,
            label,
            (
                f"power: {label}, {len(profile.time_s)} points, linear between them, held at "
                f"{last_p:g} W after {last_t:g} s",
            ),
        )
    if not isinstance(power, PowerProfile):
        raise ValueError(
            f"power must be a PowerProfile, a GenericProfile or None (the problem's generic "
            f"profile), got {type(power).__name__}"
        )
    end = power.end_s
    notes = (
        f"power: {power.source}, {power.time_s.size} samples over {end:g} s, mean "
        f"{power.mean_power_w:.1f} W, linear between samples",
        *(f"{power.source}: {note}" for note in power.notes),
    )
    if not continue_with_generic:
        return PowerSource(power.power_at, end, power.source, notes)

    def continued(t):
        t = np.asarray(t, dtype=float)
        return np.where(t <= end, power.power_at(t), generic.power_at(t))

    after = float(generic.power_at(end))
    notes += (
        f"after the file ends at {end:g} s the problem's generic profile continues at the same "
        f"race time (P(t) = generic(t) for t > {end:g} s; {after:g} W at the join"
        + (", its held steady value)" if end >= generic.time_s[-1] else ")"),
    )
    return PowerSource(continued, math.inf, f"{power.source} + generic profile", notes)


# --------------------------------------------------------------------------------------------
# The two procedures: each returns a grid of states and records at t_k = k dt


@dataclass
class _Grid:
    t: np.ndarray  # (K+1,)
    s: np.ndarray  # (K+1,) wheel distance
    v: np.ndarray  # (K+1,) CoM speed
    rec: np.ndarray  # (len(RECORD_NAMES), K+1) at each grid time
    requested: np.ndarray  # (K+1,) commanded power
    hermite: bool  # RK4: cubic Hermite crossings; paper: linear


def _rk4_grid(problem, source, dt, stop_s, jit) -> tuple[_Grid, str]:
    steps = max(1, round(CHUNK_S / dt))
    rollout, backend = rollout_function(dt, steps, jit)
    pv = parameter_vector(problem.parameters())
    distance = problem.event.distance_m
    x = np.array([0.0, problem.event.start_speed_mps])
    states, records = [x[:, None]], []
    # Numpy arrays bound to the function's buffers: no copies through casadi.DM. CasADi is
    # column-major, so a (steps, n) C-ordered array is its (n, steps) matrix.
    buffer, evaluate = rollout.buffer()
    x0 = np.empty(2)
    power = np.empty((steps, 3))
    buffer.set_arg(0, memoryview(x0))
    buffer.set_arg(1, memoryview(power))
    buffer.set_arg(2, memoryview(pv))
    k0 = 0
    while True:
        xs = np.empty((steps, 2))
        rec = np.empty((steps, len(RECORD_NAMES)))
        buffer.set_res(0, memoryview(xs))
        buffer.set_res(1, memoryview(rec))
        x0[:] = x
        tk = (k0 + np.arange(steps)) * dt
        power[:, 0] = source.power_at(tk)
        power[:, 1] = source.power_at(tk + dt / 2)
        power[:, 2] = source.power_at(tk + dt)
        evaluate()
        states.append(xs.T)
        records.append(rec.T)
        k0 += steps
        x = xs[-1]
        if x[0] >= distance or k0 * dt >= stop_s:
            break
    xs = np.hstack(states)
    t = np.arange(xs.shape[1]) * dt
    requested = source.power_at(t)
    last = record_function()(xs[:, -1], requested[-1], pv).full()
    rec = np.hstack([*records, last])
    return _Grid(t, xs[0], xs[1], rec, requested, True), backend


def _paper_grid(problem, source, dt, stop_s) -> _Grid:
    rider, bike, track = problem.rider, problem.bike, problem.velodrome
    mass = problem.total_mass_kg
    eta = bike.efficiency
    rho = problem.environment.air_density
    cda = rider.drag_area_m2
    com = rider.com_height_m
    development = bike.development_m
    distance = problem.event.distance_m
    v = problem.event.start_speed_mps if not problem.event.standing_start else 0.0
    v = v or PAPER_PRIMING_SPEED_MPS
    s, k = 0.0, 0
    rows = []
    t_s, s_s, v_s = [], [], []
    while True:
        t = k * dt
        power = float(source.power_at(t))
        # Calculation 2: alpha and r_m (eq. 9-10), the wheel-to-CoM ratio (eq. 11), camber.
        kappa = float(track.curvature(s))
        beta = float(track.banking(s))
        alpha = float(physics.tipping_angle(v, kappa, com))
        ratio = float(physics.wheel_to_com_distance_ratio(kappa, alpha, com))
        kappa_m = float(physics.com_curvature(kappa, alpha, com))
        camber = float(physics.camber_angle_deg(alpha, beta))
        scrub = float(physics.scrub_coefficient(camber, bike.scrub_per_deg))
        # Calculation 1: forces (eq. 3-7) and the CoM speed at the end of the step.
        normal = float(physics.normal_force(mass, v, kappa_m, alpha))
        rolling = float(physics.rolling_resistance_force(normal, bike.rolling_resistance, scrub))
        drag = float(physics.drag_force(rho, cda, v))
        transmitted = float(physics.transmitted_force(power, v, eta))
        accel = float(physics.acceleration(transmitted, drag, rolling, mass))
        # Calculation 3: slip (eq. 17).
        slip = float(physics.slip_ratio(v, kappa_m, beta))
        v_next = v + dt * accel
        # Calculation 4: distance of the CoM from the mean speed, of the wheels by eq. 11.
        ds = 0.5 * (v + v_next) * dt * ratio
        cadence = 60.0 * v * ratio / development
        rows.append(
            {
                "v_wheel_mps": ds / dt,
                "accel_mps2": accel,
                "power_w": power,
                "alpha_rad": alpha,
                "camber_deg": camber,
                "drag_n": drag,
                "rolling_n": rolling,
                "normal_n": normal,
                "slip_ratio": slip,
                "cadence_rpm": cadence,
                "wheel_ratio": ratio,
                "scrub": scrub,
            }
        )
        t_s.append(t)
        s_s.append(s)
        v_s.append(v)
        s, v, k = s + ds, v_next, k + 1
        if s >= distance or k * dt >= stop_s or v <= 0:
            break
    # The last state gets the last step's values: the end sample is interpolated within it.
    t_s.append(k * dt)
    s_s.append(s)
    v_s.append(v)
    rows.append(rows[-1])
    rec = np.full((len(RECORD_NAMES), len(rows)), np.nan)  # force_limit_n stays NaN
    for name in rows[0]:
        rec[_REC[name]] = [row[name] for row in rows]
    rec[_REC["power_limit_w"]] = energy.pedal_power_limit(
        rec[_REC["cadence_rpm"]], rider.peak_power_w, rider.optimal_cadence_rpm
    )
    t = np.array(t_s)
    return _Grid(t, np.array(s_s), np.array(v_s), rec, source.power_at(t), False)


# --------------------------------------------------------------------------------------------
# Crossings and the end of the ride


def hermite(tau, h, y0, y1, m0, m1):
    """Cubic Hermite interpolant over a step of length ``h`` at fraction ``tau``.

    Values ``y0``, ``y1`` and slopes ``m0``, ``m1`` (per unit of the step's variable) at its
    ends; returns the value and its derivative in ``tau``. Plain arithmetic, so it also
    builds CasADi expressions.
    """
    t2, t3 = tau * tau, tau * tau * tau
    value = (
        (2 * t3 - 3 * t2 + 1) * y0
        + (t3 - 2 * t2 + tau) * h * m0
        + (-2 * t3 + 3 * t2) * y1
        + (t3 - t2) * h * m1
    )
    slope = (
        (6 * t2 - 6 * tau) * y0
        + (3 * t2 - 4 * tau + 1) * h * m0
        + (-6 * t2 + 6 * tau) * y1
        + (3 * t2 - 2 * tau) * h * m1
    )
    return value, slope


def _crossings(grid: _Grid, targets) -> tuple[np.ndarray, np.ndarray]:
    """Step index k and fraction tau in (0, 1] at which distance reaches each target.

    Targets must lie in ``(s[0], s[-1]]``.
    """
    targets = np.asarray(targets, dtype=float)
    k = np.searchsorted(grid.s, targets, side="left") - 1
    s0, s1 = grid.s[k], grid.s[k + 1]
    lo, hi = np.zeros_like(targets), np.ones_like(targets)
    tau = (targets - s0) / (s1 - s0)
    if grid.hermite:
        h = grid.t[1] - grid.t[0]
        m0 = grid.rec[_REC["v_wheel_mps"], k]
        m1 = grid.rec[_REC["v_wheel_mps"], k + 1]
        scale = np.maximum(np.abs(targets), 1.0)
        # Newton's method kept inside a shrinking bracket (bisection when it leaves it).
        for _ in range(60):
            value, slope = hermite(tau, h, s0, s1, m0, m1)
            f = value - targets
            if np.all(np.abs(f) <= 1e-13 * scale):
                break
            lo = np.where(f < 0, tau, lo)
            hi = np.where(f > 0, tau, hi)
            with np.errstate(divide="ignore", invalid="ignore"):
                newton = tau - f / slope
            inside = np.isfinite(newton) & (newton > lo) & (newton < hi)
            tau = np.where(inside, newton, 0.5 * (lo + hi))
    return k, tau


def _sample(grid: _Grid, k: int, tau: float, pv, source) -> dict[str, float]:
    """State and record at ``t_k + tau dt`` (Hermite for RK4, linear for the paper)."""
    h = grid.t[k + 1] - grid.t[k]
    t = grid.t[k] + tau * h
    if grid.hermite:
        vw, acc = grid.rec[_REC["v_wheel_mps"]], grid.rec[_REC["accel_mps2"]]
        s, _ = hermite(tau, h, grid.s[k], grid.s[k + 1], vw[k], vw[k + 1])
        v, _ = hermite(tau, h, grid.v[k], grid.v[k + 1], acc[k], acc[k + 1])
        v = max(float(v), 0.0)
        requested = float(source.power_at(t))
        rec = record_function()([s, v], requested, pv).full().ravel()
    else:
        s = grid.s[k] + tau * (grid.s[k + 1] - grid.s[k])
        v = grid.v[k] + tau * (grid.v[k + 1] - grid.v[k])
        requested = float(source.power_at(t))
        rec = grid.rec[:, k] + tau * (grid.rec[:, k + 1] - grid.rec[:, k])
        rec[_REC["v_wheel_mps"]] = grid.rec[_REC["v_wheel_mps"], k]  # the step's wheel speed
    return {"k": k, "t": float(t), "s": float(s), "v": float(v), "requested": requested, "rec": rec}


# --------------------------------------------------------------------------------------------
# simulate


def simulate(
    problem: Problem,
    power: PowerProfile | GenericProfile | None = None,
    *,
    dt: float | None = None,
    paper: bool = False,
    continue_with_generic: bool = False,
    tau_model: TauModel = TauModel.SKIBA_2012,
    tau_s: float | None = None,
    jit: bool = True,
) -> SimulationResult:
    """Ride a power profile through the model from the start to the event distance.

    Parameters
    ----------
    problem : Problem
        Rider, bike, air, track and event. A standing start begins at rest on the pursuit
        line (lap distance 0); a flying start at ``event.start_speed_mps``.
    power : PowerProfile or GenericProfile, optional
        Measured power against time, which ends at its last sample; or a generic profile,
        held at its last power after its last point. None rides ``problem.profile``.
    dt : float, optional
        Time step [s]; None gives :data:`RK4_DT_S` (0.05 s), or :data:`PAPER_DT_S` (0.05 s)
        with ``paper=True``.
    paper : bool
        Use the paper's explicit procedure (module documentation) instead of RK4.
    continue_with_generic : bool
        If the measured profile ends before the finish, continue with the problem's generic
        profile at the same race time: ``P(t) = generic(t)`` for ``t`` after the file's last
        sample (the file's last power holds up to it, then power steps to the generic
        value), which past the generic profile's last point is its steady, held power. By
        default the simulation stops where the file ends and the result is not finished.
    tau_model : TauModel
        Recovery time constant of the integral W' balance model.
    tau_s : float, optional
        A recovery time constant fitted for the rider [s], used instead of ``tau_model``'s
        formula (useful when the ride is almost never below CP, so D_CP says little).
    jit : bool
        Compile the RK4 rollout with CasADi's JIT if a compiler is available (falls back to
        the CasADi VM silently). Ignored with ``paper=True``.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        If ``power`` is not a PowerProfile, ``dt`` is out of (0, 1] s, or ``tau_model`` is
        not a TauModel.

    Warns
    -----
    RuntimeWarning
        If the profile ends before the finish (``"power profile ends at 212.0 s after
        3,812 m of 4,000 m"``), if the rider does not finish within the time limit, if the
        tyres would slip (eq. 17), or if the integral W' model has no power below CP.
    """
    started = time.perf_counter()
    if not isinstance(problem, Problem):
        raise ValueError(f"problem must be a Problem, got {type(problem).__name__}")
    if not isinstance(tau_model, TauModel):
        raise ValueError(f"tau_model must be a TauModel, got {tau_model!r}")
    dt = _check_dt((PAPER_DT_S if paper else RK4_DT_S) if dt is None else dt)
    source = power_source(problem, power, continue_with_generic)
    distance = problem.event.distance_m
    stop_s = min(source.stop_s, time_limit_s(distance))
    if paper:
        grid, backend = _paper_grid(problem, source, dt, stop_s), "numpy"
    else:
        grid, backend = _rk4_grid(problem, source, dt, stop_s, jit)

    end, finished = _end_of_ride(grid, distance, stop_s, problem, source)
    found = [] if finished else [_unfinished_message(end, source, distance, paper)]
    notes = list(source.notes)
    if problem.rider.power_limit_falls_with_w_prime:
        notes.append(
            "rider.power_limit_falls_with_w_prime is an optimiser setting: a replay rides "
            "the power it is given, clipped only by the fresh pedalling limit"
        )
    n = end["k"] + 1  # grid points before the end sample
    t = np.append(grid.t[:n], end["t"])
    s = np.append(grid.s[:n], end["s"])
    rec = np.hstack([grid.rec[:, :n], end["rec"][:, None]])
    requested = np.append(grid.requested[:n], end["requested"])
    applied = rec[_REC["power_w"]]

    splits, kilometres = _splits(grid, problem.velodrome.lap_length_m, end, finished)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (applied[1:] + applied[:-1]) * np.diff(t))])
    laps = _laps(splits, t, work, end, finished)

    if paper:
        clipped_time = clipped_energy = 0.0
        primed = (
            f", primed with {PAPER_PRIMING_SPEED_MPS:g} m/s" if problem.event.standing_start else ""
        )
        notes.append(
            f"paper procedure: steps of {dt:g} s, F_T = eta P / v with no pedalling limit{primed}"
        )
    else:
        clipped_time, clipped_energy, note = _clipping(t, requested, applied, dt)
        notes.extend(note)
        if backend == "casadi-vm" and jit and _JIT_UNAVAILABLE:
            notes.append(
                f"RK4 rollout ran in the CasADi VM (JIT unavailable: {_JIT_UNAVAILABLE[0]})"
            )

    differential, integral, w_notes = _w_prime_balances(t, applied, problem.rider, tau_model, tau_s)
    notes.extend(w_notes)

    friction = problem.bike.lateral_friction
    slip = _slip_intervals(s, rec[_REC["slip_ratio"]], friction)
    if slip:
        found.append(_slip_message(slip, friction))

    series = {
        "time_s": t,
        "distance_m": s,
        "power_w": applied,
        "power_requested_w": requested,
        "power_limit_w": rec[_REC["power_limit_w"]],
        "speed_com_mps": np.append(grid.v[:n], end["v"]),
        "speed_wheel_mps": rec[_REC["v_wheel_mps"]],
        "lean_deg": 90.0 - np.degrees(rec[_REC["alpha_rad"]]),
        "camber_deg": rec[_REC["camber_deg"]],
        "rolling_force_n": rec[_REC["rolling_n"]],
        "drag_force_n": rec[_REC["drag_n"]],
        "normal_force_n": rec[_REC["normal_n"]],
        "slip_ratio": rec[_REC["slip_ratio"]],
        "cadence_rpm": rec[_REC["cadence_rpm"]],
        "w_prime_balance_j": differential.balance_j,
        "w_prime_balance_integral_j": integral.balance_j,
        "region": problem.velodrome.region(s).astype(int),
    }
    for message in found:
        warnings.warn(message, RuntimeWarning, stacklevel=2)
    return SimulationResult(
        finish_time_s=end["t"] if finished else None,
        finished=finished,
        distance_m=distance,
        distance_reached_m=end["s"],
        time_reached_s=end["t"],
        splits=splits,
        laps=laps,
        kilometres=kilometres,
        series=MappingProxyType({name: _read_only(series[name]) for name in SERIES_NAMES}),
        mean_power_w=float(work[-1] / t[-1]),
        w_prime_minimum=_minimum(differential, s),
        w_prime_minimum_integral=_minimum(integral, s),
        clipped_time_s=clipped_time,
        clipped_energy_j=clipped_energy,
        slip=slip,
        mode=Integrator.PAPER if paper else Integrator.RK4,
        dt_s=dt,
        power_source=source.label,
        problem_name=problem.name,
        air_density_kg_m3=problem.environment.air_density,
        backend=backend,
        wall_time_s=time.perf_counter() - started,
        warnings=tuple(found),
        notes=tuple(notes),
        lateral_friction=friction,
    )


def _w_prime_balances(t, applied, rider, tau_model, tau_s):
    """W' balance of the applied power by both models, and notes on how tau was found.

    The W' models' own caveats (e.g. an undefined D_CP for a ride that never recovers, as in
    most pursuits) describe the analysis, not the ride: they become notes, not warnings.
    """
    notes = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        differential = energy.w_prime_balance_differential(t, applied, rider.cp_w, rider.w_prime_j)
        integral = energy.w_prime_balance_integral(
            t, applied, rider.cp_w, rider.w_prime_j, tau_model, tau_s=tau_s
        )
    notes.extend(str(w.message) for w in caught)
    if tau_s is not None:
        notes.append(f"integral W' model: tau = {tau_s:g} s as given")
    elif integral.d_cp_w is not None:
        notes.append(
            f"integral W' model: D_CP = {integral.d_cp_w:.1f} W (CP minus the mean power below "
            f"CP) gives tau = {integral.tau_s:.0f} s ({tau_model.value})"
        )
    return differential, integral, notes


def time_limit_s(distance: float) -> float:
    """Longest simulated time [s]: slower than 1 m/s on average is not a race."""
    return 60.0 + distance / 1.0


def _end_of_ride(grid: _Grid, distance, stop_s, problem, source) -> tuple[dict, bool]:
    """The end sample (finish, or where the power or the time limit ends) and if finished."""
    pv = parameter_vector(problem.parameters())
    if grid.s[-1] >= distance:
        steps, fractions = _crossings(grid, [distance])
        k, tau = int(steps[0]), float(fractions[0])
        if grid.t[k] + tau * (grid.t[k + 1] - grid.t[k]) <= stop_s:
            end = _sample(grid, k, tau, pv, source)
            end["s"] = float(distance)  # the crossing is solved to 1e-13 m
            return end, True
    t_stop = min(stop_s, grid.t[-1])
    k = max(int(np.searchsorted(grid.t, t_stop, side="left")) - 1, 0)
    tau = float((t_stop - grid.t[k]) / (grid.t[k + 1] - grid.t[k]))
    return _sample(grid, k, tau, pv, source), False


def _unfinished_message(end, source, distance, paper) -> str:
    where = f"{end['s']:,.0f} m of {distance:,.0f} m"
    if end["t"] >= source.stop_s - 1e-9:
        return f"power profile ends at {end['t']:.1f} s after {where}"
    if paper and end["v"] <= 0:
        return (
            f"paper procedure: speed fell to zero at {end['t']:.2f} s after {where} "
            f"(F_T = eta P / v cannot continue)"
        )
    return f"not finished after {end['t']:.0f} s (the time limit): {where}"


def _splits(grid, lap_length, end, finished) -> tuple[tuple[Split, ...], tuple[Split, ...]]:
    """Half-lap and lap splits, and kilometre splits, up to the distance reached."""
    reached = end["s"]

    def times(targets):
        if targets.size == 0:
            return targets
        k, tau = _crossings(grid, targets)
        crossed = grid.t[k] + tau * (grid.t[k + 1] - grid.t[k])
        # the finish is the end sample's time exactly
        return np.where(finished & (np.abs(targets - reached) < 1e-9), end["t"], crossed)

    half = lap_length / 2
    targets = half * np.arange(1, math.floor(reached / half + 1e-9) + 1)
    splits = tuple(
        Split(float(d), float(ts), bool(i % 2 == 1))
        for i, (d, ts) in enumerate(zip(targets, times(targets), strict=True))
    )
    km = 1000.0 * np.arange(1, math.floor(reached / 1000.0 + 1e-9) + 1)
    kilometres = tuple(
        Split(float(d), float(ts), bool(abs(d / lap_length - round(d / lap_length)) < 1e-9))
        for d, ts in zip(km, times(km), strict=True)
    )
    return splits, kilometres


def _laps(splits, t, work, end, finished) -> tuple[Lap, ...]:
    """Lap rows from the whole-lap splits (and the finish if it is not at a whole lap)."""
    ends = [(sp.distance_m, sp.time_s) for sp in splits if sp.lap]
    if finished and (not ends or ends[-1][0] < end["s"] - 1e-9):
        ends.append((end["s"], end["t"]))
    laps = []
    previous_d, previous_t = 0.0, 0.0
    for number, (d, ts) in enumerate(ends, start=1):
        lap_time = ts - previous_t
        energy_j = np.interp(ts, t, work) - np.interp(previous_t, t, work)
        laps.append(Lap(number, d, ts, lap_time, d - previous_d, float(energy_j / lap_time)))
        previous_d, previous_t = d, ts
    return tuple(laps)


def _clipping(t, requested, applied, dt) -> tuple[float, float, list[str]]:
    """Time and energy the pedalling limit cut from the requested power, and a note."""
    cut = np.maximum(requested - applied, 0.0)
    clipped = (cut > _CLIP_TOLERANCE_W * np.maximum(1.0, requested))[:-1]
    seconds = float(np.sum(np.diff(t)[clipped]))
    joules = float(np.sum(0.5 * (cut[1:] + cut[:-1]) * np.diff(t)))
    if seconds == 0:
        return 0.0, joules, []
    when = t[:-1][clipped]
    note = (
        f"the pedalling limit cut the requested power for {seconds:.2f} s ({joules:,.0f} J) "
        f"between t = {when[0]:.2f} s and {when[-1] + dt:.2f} s"
    )
    return seconds, joules, [note]


def _slip_message(slip, friction) -> str:
    worst = max(slip, key=lambda x: abs(x.peak_ratio))
    message = (
        f"tyre slips at s = {slip[0].start_m:.0f} m: side/normal force "
        f"{abs(worst.peak_ratio):.2f} > {friction:g}"
    )
    if len(slip) > 1:
        message += f" ({len(slip)} stretches, worst at s = {worst.peak_at_m:.0f} m)"
    return message


def _read_only(values) -> np.ndarray:
    array = np.array(values)
    array.setflags(write=False)
    return array


def _minimum(balance: energy.WPrimeBalance, distance: np.ndarray) -> WPrimeMinimum:
    i = balance.index_of_minimum
    return WPrimeMinimum(
        balance_j=balance.minimum_j,
        time_s=balance.time_of_minimum_s,
        distance_m=float(distance[i]),
        fraction_used=balance.fraction_used,
        model=balance.model,
        tau_s=balance.tau_s,
    )


def _slip_intervals(s, ratio, friction) -> tuple[SlipInterval, ...]:
    over = np.abs(ratio) > friction
    if not over.any():
        return ()
    edges = np.diff(np.concatenate([[0], over.astype(int), [0]]))
    starts = np.flatnonzero(edges == 1)
    stops = np.flatnonzero(edges == -1) - 1
    intervals = []
    for a, b in zip(starts, stops, strict=True):
        i = a + int(np.argmax(np.abs(ratio[a : b + 1])))
        intervals.append(SlipInterval(float(s[a]), float(s[b]), float(ratio[i]), float(s[i])))
    return tuple(intervals)
