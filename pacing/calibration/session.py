"""A timed track session as the calibration sees it: observations and the model's times.

A session is a power profile (file time, already cut to the effort window), the clock
offset between that profile and the timing (``clock_offset_s``: the profile time at which
the timing clock reads 0, the rider then on the start line at race distance 0), and what
was timed:

- split times at race distances on the timing system's clock (:class:`pacing.analysis.
  ActualSplits`), and/or
- the wheel's own distance from the power file's speed or distance channel, turned into the
  times at which the wheel passes every half lap (:func:`wheel_splits`). A wheel sensor
  measures the wheel, which runs on a wider line than the centre of mass in the bends
  (eq. 10-11): the model integrates the wheel's distance too (``s`` of
  :mod:`pacing.integrate` is the wheel path), so the two are compared like for like.

Every observation becomes an interval time (from one timed distance to the next of the same
source; the first from the start line at time 0). The model's intervals come from one
tangent roll-out (:func:`pacing.integrate.roll_out_tangent`): the crossing times of every
timed distance and their derivatives by the drag area, the rolling resistance, the start
speed and the clock offset (forward-mode AD through the RK4 roll-out, the implicit function
theorem at each crossing: :func:`pacing.integrate.crossing_derivatives`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pacing.integrate import (
    TANGENT_EXTRA,
    crossing_derivatives,
    crossings,
    roll_out,
    roll_out_tangent,
    time_limit_s,
)
from pacing.model.dynamics import PARAMETER_NAMES, parameter_vector
from pacing.problem import Problem
from pacing.profile import PowerProfile
from pacing.ridden import ActualSplits

__all__ = [
    "BRIDGE_SAMPLES",
    "CALIBRATION_DT_S",
    "DIRECTIONS",
    "LEAN_NEWTON_ITERATIONS",
    "SLOPE_STEP_S",
    "Observations",
    "PowerEndsEarly",
    "bridge_gaps",
    "observations",
    "session_jacobian",
    "session_times",
    "wheel_splits",
]

CALIBRATION_DT_S = 0.1
"""RK4 step of the calibration's roll-out [s]: twice the simulator's default, so a fit costs
half as much. On the four real sessions of tests/data/tcx and a simulated one, its crossing
times are within 0.05 ms of the 0.05 s step's, far inside a timing system's millisecond, and
the fitted drag area within 2e-6 m^2, far below the fits' standard errors (0.0013-0.0046
m^2; tests/test_calibration_speed.py holds it to 1e-5 m^2 and the crossings to 1 ms;
benchmarks/README.md, "Calibration in under a second")."""

LEAN_NEWTON_ITERATIONS = 2
"""Newton steps on the lean (eq. 9-10) in the calibration's tangent roll-out, against the
optimiser's three (:data:`pacing.model.physics.LEAN_NEWTON_ITERATIONS`): two leave the lean
within 4e-12 rad of three's, so every crossing and fitted value moves by round-off only, for a
fifth of the tangent roll-out's time (benchmarks/README.md)."""

MODEL_PARAMETERS: tuple[str, ...] = ("cda_m2", "rolling_resistance")
"""Model parameters the session's Jacobian differentiates by."""

DIRECTIONS: tuple[str, ...] = ("cda_m2", "rolling_resistance", "start_speed_mps", "clock_offset_s")
"""Columns of :func:`session_jacobian`: the two model parameters, the start speed [m/s] and
the clock offset [s] (a later offset rides the profile's power earlier in the session)."""

SLOPE_STEP_S = 1e-3
"""Half-width of the central difference of the profile's power in time [s] (the direction
of the clock offset; the profile is linear between samples, so this is its slope except
within a millisecond of a sample)."""


BRIDGE_SAMPLES = 2
"""Most consecutive missing samples of the wheel's channel that :func:`wheel_splits` bridges
(linearly in time); a longer gap ends the channel there
(:data:`pacing.calibration.stretches.BRIDGE_SAMPLES` is the same rule)."""


class PowerEndsEarly(ValueError):
    """The model's rider does not reach the last timed distance before the power ends.

    At a trial step of the fit (a drag area too high) this only rejects the step.
    """


@dataclass(frozen=True, eq=False)
class Observations:
    """The timed intervals of a session, on the timing clock."""

    targets_m: np.ndarray
    """Every timed distance from the start line [m], increasing and unique."""
    start: np.ndarray
    """Index into ``targets_m`` of each interval's start (-1: the start line at time 0)."""
    end: np.ndarray
    """Index into ``targets_m`` of each interval's end."""
    observed_s: np.ndarray
    """Time over each interval [s]."""
    end_time_s: np.ndarray
    """Timing-clock time at each interval's end [s]."""
    sources: tuple[str, ...]
    """``"splits"`` or ``"wheel"`` for each interval."""

    @property
    def from_m(self) -> np.ndarray:
        """Race distance at each interval's start [m]."""
        return np.where(self.start < 0, 0.0, self.targets_m[self.start])

    @property
    def to_m(self) -> np.ndarray:
        """Race distance at each interval's end [m]."""
        return self.targets_m[self.end]

    @property
    def speeds_mps(self) -> np.ndarray:
        """Mean wheel speed over each interval [m/s] (distance over time)."""
        return (self.to_m - self.from_m) / self.observed_s


def bridge_gaps(t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``values`` with interior runs of at most :data:`BRIDGE_SAMPLES` NaNs interpolated.

    Returns the values and the mask of the samples bridged; longer runs, and NaNs before the
    first or after the last sample, stay NaN.
    """
    missing = np.isnan(values)
    if not missing.any():
        return values, np.zeros(values.size, dtype=bool)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], missing.astype(int), [0]])))
    fill = np.zeros(values.size, dtype=bool)
    for first, stop in zip(edges[::2], edges[1::2], strict=True):
        if first > 0 and stop < values.size and stop - first <= BRIDGE_SAMPLES:
            fill[first:stop] = True
    out = values.copy()
    if fill.any():
        out[fill] = np.interp(t[fill], t[~missing], values[~missing])
    return out, fill


def wheel_splits(
    power: PowerProfile,
    lap_length_m: float,
    clock_offset_s: float,
    *,
    end_s: float | None = None,
    scale: float = 1.0,
) -> ActualSplits:
    """Times at which the wheel's measured distance passes every half lap, timing clock.

    The distance is the profile's distance channel if it has one, else its speed channel
    integrated by the trapezoid rule, times ``scale`` (the track's lap over the wheel's, to
    make the wheel the track's), counted from the profile time ``clock_offset_s`` (race
    distance 0) up to the profile time ``end_s`` (default the channel's end) and shifted to
    the timing clock (``time - clock_offset_s``). Gaps of at most :data:`BRIDGE_SAMPLES`
    missing samples are bridged (:func:`bridge_gaps`, counted in the splits' source).

    Raises
    ------
    ValueError
        If the profile has neither channel, or the wheel does not cover half a lap before
        the channel's first longer gap (NaN) after the start (the channel is used up to there).
    """
    t = power.time_s
    channel = "distance" if power.distance_m is not None else "speed"
    raw = power.distance_m if power.distance_m is not None else power.speed_mps
    if raw is None:
        raise ValueError(f"{power.source}: no speed or distance channel for the wheel's splits")
    values, filled = bridge_gaps(t, np.asarray(raw, dtype=float))
    last = t[-1] if end_s is None else end_s
    bridged = int(np.sum(filled & (t >= clock_offset_s) & (t <= last)))
    missing = np.flatnonzero(np.isnan(values) & (t >= clock_offset_s))
    end = missing[0] if missing.size else t.size  # the channel up to its first gap
    if end < 2:
        raise ValueError(
            f"{power.source}: the {channel} channel is missing from the start "
            f"({clock_offset_s:g} s in the file)"
        )
    t, values = t[:end], np.nan_to_num(values[:end])
    if channel == "speed":
        values = np.concatenate([[0.0], np.cumsum(0.5 * (values[1:] + values[:-1]) * np.diff(t))])
    distance = scale * np.maximum.accumulate(values)
    zero = float(np.interp(clock_offset_s, t, distance))
    reached = float(np.interp(min(last, t[-1]), t, distance)) - zero
    marks = lap_length_m / 2 * np.arange(1, int(reached // (lap_length_m / 2)) + 1)
    if marks.size == 0:
        raise ValueError(
            f"{power.source}: the {channel} channel covers {reached:.0f} m after the start, "
            f"less than half a lap ({lap_length_m / 2:g} m)"
        )
    keep = np.append(np.diff(distance) > 0, True)
    times = np.interp(zero + marks, distance[keep], t[keep]) - clock_offset_s
    how = f", {bridged} missing samples bridged" if bridged else ""
    return ActualSplits(marks, times, source=f"{power.source} ({channel} channel{how})")


def observations(*timed: ActualSplits | None, kinds: tuple[str, ...]) -> Observations:
    """The intervals of one or more timed series (``kinds`` names each: splits, wheel)."""
    series = [(s, k) for s, k in zip(timed, kinds, strict=True) if s is not None]
    if not series:
        raise ValueError("calibrate needs split times or a wheel speed/distance channel")
    targets = np.unique(np.concatenate([s.distance_m for s, _ in series]))
    start, end, observed, ends, sources = [], [], [], [], []
    for splits, kind in series:
        index = np.searchsorted(targets, splits.distance_m)
        start.append(np.concatenate([[-1], index[:-1]]))
        end.append(index)
        observed.append(np.diff(np.concatenate([[0.0], splits.time_s])))
        ends.append(splits.time_s)
        sources += [kind] * index.size
    return Observations(
        targets, np.concatenate(start), np.concatenate(end), np.concatenate(observed),
        np.concatenate(ends), tuple(sources),
    )  # fmt: skip


def _power_functions(power: PowerProfile, offset: float, samples: dict | None = None):
    """Power [W] and its time derivative [W/s] against session time (profile time - offset).

    With ``samples`` (a dict kept by the caller for one profile) an array of times asked for
    is interpolated once and kept there under its first and last time, and the next array of
    the same ends is the same array if it is equal (else it replaces it): a fit's roll-outs
    ask for the same times at every evaluation, and get the same numbers back.
    """

    def power_at(t):
        return power.power_at(np.asarray(t) + offset)

    def slope_at(t):
        t = np.asarray(t) + offset
        return (power.power_at(t + SLOPE_STEP_S) - power.power_at(t - SLOPE_STEP_S)) / (
            2 * SLOPE_STEP_S
        )

    if samples is None:
        return power_at, slope_at

    def kept(function, kind):
        def at(t):
            t = np.asarray(t, dtype=float)
            key = (kind, offset, t.size, float(t.flat[0]), float(t.flat[-1]))
            known = samples.get(key)
            if known is not None and np.array_equal(known[0], t):  # cheaper than a hash
                return known[1]
            values = function(t)
            samples[key] = (t.copy(), values)
            return values

        return at

    return kept(power_at, "power"), kept(slope_at, "slope")


def session_jacobian(
    problem: Problem,
    power: PowerProfile,
    targets_m: np.ndarray,
    values: dict[str, float],
    *,
    dt: float = CALIBRATION_DT_S,
    jit: bool = True,
    samples: dict | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Times [s] at which the wheels pass each target, and their derivatives.

    Parameters
    ----------
    problem : Problem
        Rider, bike, air and track; ``values`` replaces its drag area and rolling resistance.
    power : PowerProfile
        The session's power against profile time.
    targets_m : numpy.ndarray
        Race distances from the start line [m], increasing.
    values : dict
        ``cda_m2`` [m^2], ``rolling_resistance`` [-], ``start_speed_mps`` (the centre-of-mass
        speed on the start line, 0 for a standing start) and ``clock_offset_s`` [s].
    dt : float
        RK4 step [s].
    jit : bool
        Compile the roll-out.
    samples : dict, optional
        An empty dict that the caller keeps across the calls of one fit (one profile, one
        ``dt``): the power sampled at the roll-out's times is kept in it, so each time is
        interpolated once per fit instead of once per call (the same numbers).

    Returns
    -------
    times, jacobian : numpy.ndarray
        Timing-clock times ``(M,)`` and their derivatives ``(M, 4)`` by :data:`DIRECTIONS`.

    Raises
    ------
    ValueError
        If the profile ends before the wheels reach the last target.
    """
    pv, power_at, slope_at, x0, last, stop = _ride(problem, power, targets_m, values, samples)
    grid, tangent = roll_out_tangent(x0, power_at, slope_at, pv, dt, MODEL_PARAMETERS,
                                     distance_m=last, stop_s=stop, jit=jit,
                                     lean_iterations=LEAN_NEWTON_ITERATIONS)  # fmt: skip
    _check_reached(grid, power, values["clock_offset_s"], last)
    seeds = np.zeros((len(PARAMETER_NAMES), len(MODEL_PARAMETERS) + len(TANGENT_EXTRA)))
    for j, name in enumerate(MODEL_PARAMETERS):
        seeds[PARAMETER_NAMES.index(name), j] = 1.0
    return crossing_derivatives(grid, tangent, targets_m, pv, seeds)


def _session_crossings(
    problem: Problem,
    power: PowerProfile,
    targets_m: np.ndarray,
    values: dict[str, float],
    *,
    dt: float = CALIBRATION_DT_S,
    jit: bool = True,
    samples: dict | None = None,
) -> np.ndarray:
    """:func:`session_jacobian`'s times [s] alone, from a roll-out without the tangent.

    Its states are the tangent roll-out's to the bit (the same step, the same Newton count),
    so are the crossing times; it costs a third as much. For a trial step the least squares
    may refuse, whose Jacobian would not be used.
    """
    pv, power_at, _, x0, last, stop = _ride(problem, power, targets_m, values, samples)
    grid, _ = roll_out(x0, power_at, pv, dt, distance_m=last, stop_s=stop, jit=jit,
                       lean_iterations=LEAN_NEWTON_ITERATIONS)  # fmt: skip
    _check_reached(grid, power, values["clock_offset_s"], last)
    k, tau = crossings(grid, targets_m)
    return (k + tau) * float(grid.t[1] - grid.t[0])  # as crossing_derivatives gives them


def _ride(problem, power, targets_m, values, samples):
    """Parameter vector, power and slope functions, start state, last target and stop [s]."""
    parameters = problem.parameters()
    parameters.update({name: values[name] for name in MODEL_PARAMETERS})
    pv = parameter_vector(parameters)
    offset = values["clock_offset_s"]
    power_at, slope_at = _power_functions(power, offset, samples)
    last = float(targets_m[-1])
    stop = min(power.end_s - offset, time_limit_s(last))
    return pv, power_at, slope_at, [0.0, values["start_speed_mps"]], last, stop


def _check_reached(grid, power: PowerProfile, offset: float, last: float) -> None:
    """PowerEndsEarly if the roll-out stopped before the last timed distance ``last`` [m]."""
    if grid.s[-1] < last:
        raise PowerEndsEarly(
            f"{power.source}: the power ends {power.end_s - offset:.1f} s after the start with "
            f"the wheels at {grid.s[-1]:.0f} m, before the last timed distance {last:g} m "
            f"(cut the window later, or check the clock offset and the splits)"
        )


def session_times(
    problem: Problem,
    power: PowerProfile,
    distances_m,
    *,
    clock_offset_s: float = 0.0,
    start_speed_mps: float | None = None,
    dt: float = CALIBRATION_DT_S,
) -> np.ndarray:
    """The model's timing-clock times at race distances of a session [s].

    With the problem's own drag area and rolling resistance (a calibrated problem,
    :attr:`pacing.calibration.fit.CalibrationResult.problem`, predicts held-out laps this way).
    ``start_speed_mps`` defaults to the problem's event (0 for a standing start).
    """
    distances = np.asarray(distances_m, dtype=float)
    values = {name: problem.parameters()[name] for name in MODEL_PARAMETERS}
    speed = problem.event.start_speed_mps if start_speed_mps is None else start_speed_mps
    values.update(start_speed_mps=float(speed), clock_offset_s=float(clock_offset_s))
    order = np.argsort(distances)
    times = session_jacobian(problem, power, distances[order], values, dt=dt)[0]
    out = np.empty_like(times)
    out[order] = times
    return out
