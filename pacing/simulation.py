"""Forward simulation: ride a power-against-time profile through the model.

:func:`simulate` integrates the model of :mod:`pacing.model.dynamics` over time, from rest on the
pursuit line (or at the event's flying-start speed), until the rider has covered the event
distance on the wheel path, or for a time-limited event (the hour) until the gun, and
returns a :class:`SimulationResult` (a :class:`pacing.ride.Ride`) with the finish time and
distance (the distance at the gun), lap and half-lap splits, time series and W' balance.

Two procedures are offered (:class:`Integrator`):

``rk4`` (default)
    Classic fourth-order Runge-Kutta at a fixed step ``dt`` (0.05 s by default), rolled out
    in compiled chunks, with crossings (finish, splits) on the cubic Hermite interpolant of
    distance against time: :mod:`pacing.integrate`. The commanded power is clipped to the
    pedalling limit at the current cadence, finite at rest, so a standing start needs no
    fudge speed.
``paper``
    The paper's own explicit procedure (Lukes et al. 2012, Calculations 1-4): 0.05 s steps,
    primed with 0.05 m/s, ``F_T = eta P / v`` with no pedalling limit, crossings linear
    within a step: :mod:`pacing.paper`.

W' does not feed back into either procedure: the W' balance is computed afterwards from the
power actually applied (pedal force times speed) with :mod:`pacing.model.energy`, by the
differential model (Skiba et al. 2015, the default series) and by the integral model
(Skiba et al. 2012, with its tau or Bartram et al. 2018's).

A measured profile ends at its last sample. One that ends just before the finish (the plan
of ``pacing optimize --csv`` replayed finishes a few ms after its last sample) has its last
power held for at most :func:`pacing.profile.profile_hold_s` (``min(1 s, 0.5 %`` of the profile's
duration)), and the ride finishes; a profile that ends earlier leaves the ride unfinished
where it ends.
"""

from __future__ import annotations

import enum
import math
import time
import warnings
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from pacing._arguments import check_type
from pacing.integrate import (
    RECORD_NAMES,
    Grid,
    check_dt,
    jit_unavailable,
    roll_out,
    rollout_function,
    step_function,
)
from pacing.model.dynamics import parameter_vector
from pacing.model.energy import TauModel
from pacing.paper import PAPER_DT_S, PAPER_PRIMING_SPEED_MPS, paper_grid, paper_problem
from pacing.postprocess import (
    SERIES_NAMES,
    EndSample,
    clipping,
    end_of_ride,
    hold_note,
    ride_limits,
    series_of,
    splits_of,
    unfinished_message,
    w_prime_minimum,
)
from pacing.problem import PROBLEM_EXPECTED, GenericProfile, Problem, check_single_rider
from pacing.profile import (
    ArgumentTypeError,
    PowerProfile,
    PowerSource,
    power_source,
)
from pacing.ride import Ride, Split, WPrimeMinimum, jsonable, laps_from_splits
from pacing.slip import SlipInterval, slip_check

__all__ = [
    "LEAN_NEWTON_ITERATIONS",
    "RECORD_NAMES",
    "RK4_DT_S",
    "SERIES_NAMES",
    "Integrator",
    "SimulationResult",
    "rollout_function",
    "simulate",
    "step_function",
]

RK4_DT_S = 0.05
"""Default step of the RK4 procedure [s]: the paper's step, but fourth order. Against a
converged step (0.00125 s) it moves the default 4 km time by 6 microseconds and simulates
4 km in about 5 ms (benchmarks/README.md); smaller steps buy nothing but time."""


LEAN_NEWTON_ITERATIONS = 2
"""Newton steps on the lean (eq. 9-10, :func:`pacing.model.physics.lean_solution`) in the RK4
roll-out, against the optimiser's three (:data:`pacing.model.physics.LEAN_NEWTON_ITERATIONS`).
From the point-mass guess two steps are three's to round-off (the 4 km finish the same to the
bit, every split within 6e-14 s) for about a tenth of the roll-out's time. One step would
save a quarter and move the finish by only 0.5 microseconds, but with its lean (1.5e-4 deg
off) the wheel's speed departs from eq. 11 at the converged lean by up to 1.1e-6 m/s, which
the virtual elevation's inversion of eq. 11 holds to 1e-10 m/s (benchmarks/README.md)."""


class Integrator(enum.StrEnum):
    """Procedure of :func:`simulate`."""

    RK4 = "rk4"
    """Fixed-step classic Runge-Kutta on the CasADi model, pedalling limit applied."""
    PAPER = "paper"
    """The explicit procedure of Lukes et al. (2012), Calculations 1-4."""


# --------------------------------------------------------------------------------------------
# The result


@dataclass(frozen=True, eq=False, kw_only=True)
class SimulationResult(Ride):
    """What :func:`simulate` found. Arrays are read-only; compare results field by field.

    ``series`` holds every step and the end sample (names :data:`SERIES_NAMES`); lean is
    from the vertical, ``90 deg - alpha``; ``region`` is a :class:`pacing.model.velodrome.Region`
    value.
    """

    finish_distance_m: float | None
    """Race distance at the finish [m]: the event's, or a time-limited event's at the gun (as
    :attr:`pacing.optimal.optimum.OptimalPacing.finish_distance_m`); None if not finished."""
    distance_reached_m: float
    """Distance covered when the simulation ended [m]; the event distance if finished."""
    time_reached_s: float
    """Time when the simulation ended [s]: the finish time, or the end of the power profile."""
    kilometres: tuple[Split, ...]
    """Times at every whole kilometre crossed."""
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
    air_density_kg_m3: float
    """Air density used (eq. 12-13, the pressure as ``problem.environment`` gives it) [kg/m^3]."""
    backend: str
    """How the steps were computed: ``"casadi-jit"``, ``"casadi-vm"`` or ``"numpy"``."""
    wall_time_s: float
    """Wall-clock time of the simulation [s]."""
    lateral_friction: float
    """Lateral friction coefficient the slip check used [-] (``bike.lateral_friction``)."""

    kind = "simulation"

    @property
    def label(self) -> str:
        """``"simulation, <procedure>"``: ``"simulation, rk4"`` or ``"simulation, paper"``."""
        return f"simulation, {self.mode}"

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

    def series_table(self, every_s: float | None = None) -> dict[str, np.ndarray]:
        """The series written by the writers: every step, or every ``every_s`` seconds."""
        return self.series_every(every_s)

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
            "air_pressure_pa": self.problem.environment.air_pressure_pa,
            "air_pressure_source": self.problem.environment.air_pressure_source,
            "finish_time_s": self.finish_time_s,
            "finished": self.finished,
            "distance_m": self.distance_m,
            "finish_distance_m": self.finish_distance_m,
            "distance_reached_m": self.distance_reached_m,
            "time_reached_s": self.time_reached_s,
            "mean_power_w": self.mean_power_w,
            "w_prime_minimum": jsonable(self.w_prime_minimum),
            "w_prime_minimum_integral": jsonable(self.w_prime_minimum_integral),
            "clipped_time_s": self.clipped_time_s,
            "clipped_energy_j": self.clipped_energy_j,
            "lateral_friction": self.lateral_friction,
            "slip": jsonable(self.slip),
            "half_lap_splits": jsonable(self.splits),
            "kilometre_splits": [
                {"distance_m": s.distance_m, "time_s": s.time_s} for s in self.kilometres
            ],
            "warnings": list(self.warnings),
            "notes": list(self.notes),
            "wall_time_s": self.wall_time_s,
        }

    def to_dict(self, every_s: float | None = 0.1) -> dict[str, Any]:
        """The result as JSON-ready data.

        Keys are those of :meth:`summary`, plus ``splits`` (one entry per lap, see
        :meth:`lap_rows`), ``schedule`` (:meth:`lap_table`), ``series`` (all of
        :data:`SERIES_NAMES`, equal lengths, decimated by :meth:`series_every`) and
        ``series_every_s``. Finish and splits are always at full resolution.
        """
        document = self.document(self.series_every(every_s))
        document["series_every_s"] = every_s
        return document

    def file_comments(self) -> tuple[str, ...]:
        """Header lines of a CSV file of the series."""
        finish = "not finished" if self.finish_time_s is None else f"{self.finish_time_s:.4f} s"
        return (
            f"pacing simulation: problem {self.problem_name}, mode {self.mode}, "
            f"dt {self.dt_s:g} s, power {self.power_source}",
            f"finish {finish}; distance reached {self.distance_reached_m:.3f} m",
        )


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
    """Ride a power profile through the model from the start to the finish, or to the gun.

    Parameters
    ----------
    problem : Problem
        Rider, bike, air, track and event. A standing start begins at rest on the pursuit
        line (lap distance 0); a flying start at ``event.start_speed_mps``. A time-limited
        event (``event.duration_s``) is ridden to the gun: its ``finish_distance_m`` is the
        distance there, interpolated within the step the gun falls in.
    power : PowerProfile or GenericProfile, optional
        Measured power against time, which ends at its last sample (held for at most
        :func:`profile_hold_s` if that lets the ride finish); or a generic profile, held at
        its last power after its last point. None rides ``problem.profile``. A file is read
        with :func:`pacing.io.power.read_power_file` first.
    dt : float, optional
        Time step [s] in :data:`pacing.integrate.DT_RANGE_S`; None gives :data:`RK4_DT_S`
        (0.05 s), or :data:`PAPER_DT_S` (0.05 s) with ``paper=True``.
    paper : bool
        Use the paper's explicit procedure (:mod:`pacing.paper`) instead of RK4; for a race
        over a distance only.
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
        Compile the RK4 rollout if a compiler is available (falls back to the CasADi VM
        silently). Ignored with ``paper=True``.

    Returns
    -------
    SimulationResult

    Raises
    ------
    TypeError
        If an argument has the wrong type (``power`` a file name, ``tau_s`` a string, ...).
    ValueError
        If ``dt`` is out of range, ``paper`` is asked of a time-limited event, or the ride's
        numbers are not finite (a power beyond anything the model can ride).
    KeyboardInterrupt
        If interrupted, also while the roll-out is being compiled.

    Warns
    -----
    RuntimeWarning
        If the profile ends before the finish or the gun (``"power profile ends at 212.0 s
        after 3,812 m of 4,000 m"``), if the rider does not finish within the time limit, if
        the tyres would slip (eq. 17), or if the integral W' model has no power below CP.
    """
    started = time.perf_counter()
    settings = _settings(
        problem,
        dt=dt,
        paper=paper,
        continue_with_generic=continue_with_generic,
        tau_model=tau_model,
        tau_s=tau_s,
        jit=jit,
    )
    if settings.paper:
        problem = paper_problem(problem)  # the paper's air: eq. 14 unless measured
    # An absurd power (1e300 W) may overflow on the way: the result's checks refuse it.
    with np.errstate(over="ignore", invalid="ignore"):
        source = power_source(problem, power, continue_with_generic, where="simulate")
        rollout = _roll_out(problem, source, settings)
        return _result(problem, settings, rollout, started)


@dataclass(frozen=True)
class _Settings:
    """How :func:`simulate` integrates and models W' (its options, checked).

    The step ``dt`` [s], ``paper`` (or RK4), ``jit`` (a compiled roll-out), and the integral
    W' model's recovery time constant: ``tau_model``, or a fitted ``tau_s`` [s].
    """

    dt: float
    paper: bool
    jit: bool
    tau_model: TauModel
    tau_s: float | None


@dataclass(frozen=True)
class _Rollout:
    """What the integration gave.

    The power ridden (``source``), the integrator's samples (``grid``, which may run past the
    end), the last sample (``end``: the finish crossing, the gun or where the ride stopped),
    whether it ``finished``, and what evaluated the steps (``backend``).
    """

    source: PowerSource
    grid: Grid
    end: EndSample
    finished: bool
    backend: str


def _settings(problem: Problem, **options: Any) -> _Settings:
    """Types of :func:`simulate`'s arguments (TypeError naming the one) and its settings."""

    def check(name, value, kinds, expected, optional=False):
        check_type("simulate", name, value, kinds, expected, optional=optional,
                   error=ArgumentTypeError)  # fmt: skip

    check("problem", problem, Problem, PROBLEM_EXPECTED)
    check_single_rider("simulate", problem, "pacing.simulate_team")
    for name in ("paper", "continue_with_generic", "jit"):
        check(name, options[name], bool, "True or False")
    check("tau_model", options["tau_model"], TauModel, "a pacing.model.energy.TauModel")
    seconds = (int, float, np.integer, np.floating)
    check("tau_s", options["tau_s"], seconds, "a number of seconds", optional=True)
    dt = options["dt"]
    check("dt", dt, seconds, "a number of seconds", optional=True)
    if options["paper"] and problem.event.time_limited:  # the paper's procedure ends at a distance
        raise ValueError(
            f"simulate: paper=True needs a race over a distance, not {problem.event.describe()}"
        )
    default = PAPER_DT_S if options["paper"] else RK4_DT_S
    kept = {name: options[name] for name in ("paper", "jit", "tau_model", "tau_s")}
    return _Settings(dt=check_dt(default if dt is None else dt), **kept)


def _roll_out(problem: Problem, source: PowerSource, settings: _Settings) -> _Rollout:
    """Integrate the ride from the start until the finish (or the gun) or the profile's end."""
    pv = parameter_vector(problem.parameters())
    distance, limit = ride_limits(problem)
    stop = min(source.stop_s + source.hold_s, limit)
    if settings.paper:
        grid, backend = paper_grid(problem, source.power_at, settings.dt, stop), "numpy"
    else:
        x0 = [0.0, problem.event.start_speed_mps]
        grid, backend = roll_out(x0, source.power_at, pv, settings.dt, distance_m=distance,
                                 stop_s=stop, jit=settings.jit,
                                 lean_iterations=LEAN_NEWTON_ITERATIONS)  # fmt: skip
    end, finished = end_of_ride(grid, problem, source, pv)
    return _Rollout(source, grid, end, finished, backend)


def _notes(
    problem: Problem,
    settings: _Settings,
    rollout: _Rollout,
    series: dict[str, np.ndarray],
    tail: list[str],
) -> tuple[float, float, tuple[str, ...]]:
    """Clipped time [s] and work [J], and the notes (``tail``: the W' models')."""
    source, end = rollout.source, rollout.end
    notes = [
        *source.notes,
        *hold_note(end, source, rollout.finished, problem.event.time_limited),
        *tail,
    ]
    if settings.paper:
        clipped_time = clipped_energy = 0.0
        notes.append(_paper_note(problem, settings.dt))
    else:
        clipped_time, clipped_energy, clip_note = clipping(series, settings.dt)
        if not math.isfinite(clipped_energy):
            raise ValueError(
                f"the requested work the pedalling limit cut is not finite (up to "
                f"{np.max(series['power_requested_w']):.6g} W asked for): the power is beyond "
                f"anything the model can ride"
            )
        notes.extend(clip_note)
        if rollout.backend == "casadi-vm" and settings.jit and jit_unavailable():
            notes.append(f"RK4 rollout ran in the CasADi VM (JIT unavailable: {jit_unavailable()})")
    if problem.rider.power_limit_falls_with_w_prime:
        notes.append(
            "rider.power_limit_falls_with_w_prime is an optimiser setting: a replay rides "
            "the power it is given, clipped only by the fresh pedalling limit"
        )
    return clipped_time, clipped_energy, tuple(notes)


def _result(
    problem: Problem, settings: _Settings, rollout: _Rollout, started: float
) -> SimulationResult:
    """Assemble the result from the roll-out and its end sample, and issue the warnings."""
    source, grid, end, finished = rollout.source, rollout.grid, rollout.end, rollout.finished
    found = [] if finished else [unfinished_message(end, source, problem.event, settings.paper)]
    series, differential, integral, tail = series_of(
        problem, grid, end, settings.tau_model, settings.tau_s
    )
    clipped_time, clipped_energy, notes = _notes(problem, settings, rollout, series, tail)
    friction = problem.bike.lateral_friction
    slip, slip_warning = slip_check(series["distance_m"], series["slip_ratio"], friction)
    found.extend(slip_warning)
    splits, kilometres = splits_of(grid, problem.velodrome.lap_length_m, end, finished)
    t, applied = series["time_s"], series["power_w"]
    work = np.concatenate([[0.0], np.cumsum(0.5 * (applied[1:] + applied[:-1]) * np.diff(t))])
    for message in found:
        warnings.warn(message, RuntimeWarning, stacklevel=3)
    return SimulationResult(
        problem=problem,
        finish_time_s=end["t"] if finished else None,
        finish_distance_m=end["s"] if finished else None,
        splits=splits,
        laps=laps_from_splits(splits, t, work, (end["s"], end["t"]) if finished else None),
        series=MappingProxyType(series),
        warnings=tuple(found),
        notes=notes,
        distance_reached_m=end["s"],
        time_reached_s=end["t"],
        kilometres=kilometres,
        w_prime_minimum=w_prime_minimum(differential, series["distance_m"]),
        w_prime_minimum_integral=w_prime_minimum(integral, series["distance_m"]),
        clipped_time_s=clipped_time,
        clipped_energy_j=clipped_energy,
        slip=slip,
        mode=Integrator.PAPER if settings.paper else Integrator.RK4,
        dt_s=settings.dt,
        power_source=source.label,
        air_density_kg_m3=problem.environment.air_density,
        backend=rollout.backend,
        wall_time_s=time.perf_counter() - started,
        lateral_friction=friction,
    )


def _paper_note(problem: Problem, dt: float) -> str:
    primed = (
        f", primed with {PAPER_PRIMING_SPEED_MPS:g} m/s" if problem.event.standing_start else ""
    )
    air = "" if problem.environment.pressure_pa is not None else ", air pressure by eq. 14"
    return (
        f"paper procedure: steps of {dt:g} s, F_T = eta P / v with no pedalling limit{primed}{air}"
    )
