"""Calibration: the drag area and rolling resistance of a rider from a timed track session.

:func:`calibrate` fits the chosen parameters (``cda_m2``, ``rolling_resistance``, optionally
``clock_offset_s``; always the start speed of a flying start) by least squares on the
session's interval times (:mod:`pacing.calibration.session`): the measured power ridden
through the same model the planner uses, on the same velodrome, and the times it predicts
between timed distances set against those timed. The solver is Levenberg-Marquardt
(:mod:`pacing.calibration.least_squares`). The Jacobian comes from one tangent
roll-out a step (forward-mode AD through the RK4 roll-out and the crossings).

Precision: each value's standard error is ``sqrt(diag(s^2 (J^T J)^-1))`` with ``s^2`` the
residual variance ``sum(r^2) / (n - m)``; the correlation matrix is that covariance
normalised. Both read the residuals as independent, which they are not: a split's timing
error enters two intervals with opposite signs (the errors come out too cautious), and a
power meter's noise moves the rider's momentum into the next intervals and, averaged over a
block, the parameters themselves without leaving a residual (the errors come out too
small). A delete-a-group jackknife (:func:`pacing.calibration.checks.jackknife`) is given
beside them; docs/CALIBRATION.md has both measured against the scatter of fits to simulated
sessions.

Rolling resistance can be told apart from drag only by riding at different speeds (drag
grows with v^2, rolling resistance does not, bar the bends' normal force). By default it is
fitted when the session holds **two clearly different speeds**: the mean speeds of the
timed intervals (those not starting on the start line) span at least
:data:`SPEED_SPREAD` (10 %) of their median, between their 10th and 90th percentiles, about
5 km/h at 50 km/h. Otherwise it is held at the problem's value with a warning.

Warnings (in the result and as RuntimeWarning): rolling resistance not identifiable (one
speed only, or a correlation with the drag area beyond :data:`CORRELATION_LIMIT`); a trend
in the residuals over the session (a drift in conditions), or residuals that follow the
power changes (a wrong clock offset, :mod:`pacing.calibration.checks`); no convergence.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from pacing._arguments import check_type
from pacing.calibration.checks import (
    CORRELATION_LIMIT,
    TREND_T,
    check_count,
    diagnose,
    jackknife,
)
from pacing.calibration.design import std_with_power_noise
from pacing.calibration.least_squares import BOUNDS, LeastSquares, levenberg_marquardt, precision
from pacing.calibration.result import (
    PROBLEM_KEYS,
    CalibrationResult,
    FittedValue,
    implausible,
    speed_spread,
)
from pacing.calibration.session import (
    BRIDGE_SAMPLES,
    CALIBRATION_DT_S,
    DIRECTIONS,
    Observations,
    PowerEndsEarly,
    _session_crossings,
    bridge_gaps,
    observations,
    session_jacobian,
    wheel_splits,
)
from pacing.integrate import check_dt
from pacing.problem import Problem, check_problem, check_single_rider, with_value
from pacing.profile import PowerProfile
from pacing.ridden import ActualSplits

__all__ = [
    "CORRELATION_LIMIT",
    "FITTABLE",
    "SPEED_SPREAD",
    "TREND_T",
    "CalibrationResult",
    "FittedValue",
    "calibrate",
    "speed_spread",
]

FITTABLE: tuple[str, ...] = ("cda_m2", "rolling_resistance", "clock_offset_s")
"""Names ``fit`` may hold."""

SPEED_SPREAD = 0.10
"""Least spread of the interval speeds (10th to 90th percentile over the median) that counts
as two clearly different speeds."""

MAX_ITERATIONS = 40
"""Levenberg-Marquardt iterations before the fit gives up."""


def _choose(fit, obs: Observations, problem: Problem, found: list[str]) -> list[str]:
    """The parameters to fit: ``fit`` checked, or the default; and warn of one speed."""
    spread = speed_spread(obs)
    one_speed = spread < SPEED_SPREAD
    if fit is None:
        fit = ["cda_m2"] + ([] if one_speed else ["rolling_resistance"])
    else:
        fit = list(dict.fromkeys(fit))
        unknown = [name for name in fit if name not in FITTABLE]
        if unknown or not fit:
            raise ValueError(f"calibrate: fit must name some of {', '.join(FITTABLE)}, got {fit!r}")
    if one_speed:
        held = (
            ""
            if "rolling_resistance" in fit
            else (f"; held at {problem.bike.rolling_resistance:g} from the problem")
        )
        found.append(
            f"rolling resistance is not identifiable: the session holds one speed only (interval "
            f"speeds span {100 * spread:.1f} %, less than {100 * SPEED_SPREAD:g} %){held}; ride "
            f"blocks at two or more speeds"
        )
    if not problem.event.standing_start:
        fit.append("start_speed_mps")
    return fit


def _start_values(problem: Problem, obs: Observations, offset: float) -> dict[str, float]:
    """Where the fit starts: the problem's values, the given offset, a start speed."""
    speed = problem.event.start_speed_mps
    if not problem.event.standing_start:
        first = int(np.argmin(obs.end_time_s))
        speed = float(np.clip(obs.to_m[first] / obs.end_time_s[first], 1.0, 30.0))
    parameters = problem.parameters()
    return {
        "cda_m2": parameters["cda_m2"],
        "rolling_resistance": parameters["rolling_resistance"],
        "start_speed_mps": speed,
        "clock_offset_s": float(offset),
    }


def _evaluate(problem, power, obs, values, dt, samples=None):
    """Residuals (observed - model) of the intervals, the model's intervals and Jacobian.

    The Jacobian has the columns of :data:`pacing.calibration.session.DIRECTIONS`;
    ``samples`` is the fit's dict of power samples (:func:`session_jacobian`).
    """
    times, jac = session_jacobian(problem, power, obs.targets_m, values, dt=dt, samples=samples)
    times, jac = np.append(times, 0.0), np.vstack([jac, np.zeros(jac.shape[1])])
    predicted = times[obs.end] - times[obs.start]  # index -1 is the start line at t = 0
    return obs.observed_s - predicted, jac[obs.end] - jac[obs.start], predicted


def _residuals(problem, power, obs, values, names, theta0, dt, samples):
    """``theta -> residuals`` as :func:`_evaluate` gives them, to the bit, without the Jacobian.

    From a roll-out without the tangent (:func:`pacing.calibration.session._session_crossings`);
    None where the power ends before the last timed distance (a trial step refused).
    """

    def residuals(theta):
        here = {**values, **dict(zip(names, theta, strict=True))}
        try:
            times = _session_crossings(problem, power, obs.targets_m, here, dt=dt,
                                       samples=samples)  # fmt: skip
        except PowerEndsEarly:
            if np.array_equal(theta, theta0):
                raise
            return None
        times = np.append(times, 0.0)
        return obs.observed_s - (times[obs.end] - times[obs.start])

    return residuals


def _check(problem, power, splits, speed_channel, clock_offset_s, fit, dt, max_iterations,
           power_noise) -> None:  # fmt: skip
    where = "calibrate"
    check_problem(where, problem)
    check_single_rider(where, problem, "one rider's problem per session")
    check_type(where, "power", power, PowerProfile, "a pacing.PowerProfile")
    check_type(where, "splits", splits, ActualSplits, "pacing.analysis.ActualSplits or None",
               optional=True)  # fmt: skip
    check_type(where, "speed_channel", speed_channel, bool, "True or False")
    check_type(where, "clock_offset_s", clock_offset_s, (int, float), "a number of seconds")
    if not math.isfinite(clock_offset_s):
        raise ValueError(f"calibrate: clock_offset_s must be finite, got {clock_offset_s!r}")
    if fit is not None and (isinstance(fit, str) or not all(isinstance(f, str) for f in fit)):
        raise TypeError(f"calibrate: fit must be a sequence of names, got {fit!r}")
    if speed_channel and fit is not None and "clock_offset_s" in fit:
        raise ValueError(
            "calibrate: the clock offset cannot be fitted with the wheel channel (it moves the "
            "wheel's own start); give clock_offset_s and fit it from the splits alone"
        )
    check_dt(dt)
    check_type(where, "max_iterations", max_iterations, int, "a whole number of iterations")
    check_type(where, "power_noise", power_noise, (int, float), "a fraction or None",
               optional=True)  # fmt: skip


def _check_power_noise(power_noise: float | None) -> None:
    """Refuse a meter's relative noise outside [0, 0.5) (None: not stated)."""
    if power_noise is not None and not (0 <= power_noise < 0.5):
        raise ValueError(f"calibrate: power_noise must be in [0, 0.5), got {power_noise!r}")


def calibrate(
    problem: Problem,
    power: PowerProfile,
    splits: ActualSplits | None = None,
    *,
    speed_channel: bool = False,
    clock_offset_s: float = 0.0,
    fit: tuple[str, ...] | None = None,
    dt: float = CALIBRATION_DT_S,
    max_iterations: int = MAX_ITERATIONS,
    power_noise: float | None = None,
    wheel_scale: float = 1.0,
) -> CalibrationResult:
    """Fit the drag area (and rolling resistance, clock offset) to a timed session.

    Parameters
    ----------
    problem : Problem
        Rider, bike, air and velodrome of the session; its drag area and rolling resistance
        are the fit's start and the held values. Its event says how the session starts: a
        standing start from rest on the start line, or a flying start whose speed on the
        line is fitted.
    power : PowerProfile
        Power against file time, the effort window already cut.
    splits : pacing.analysis.ActualSplits, optional
        Timed race distances from the start line [m] and times on the timing clock [s].
    speed_channel : bool
        Also fit the wheel's own half-lap times from the profile's speed or distance channel
        (:func:`pacing.calibration.session.wheel_splits`).
    clock_offset_s : float
        Profile time at which the timing clock reads 0 [s] (the start); the fit's start if
        ``"clock_offset_s"`` is fitted.
    fit : sequence of str, optional
        Names of :data:`FITTABLE`; default the drag area, plus rolling resistance when the
        session holds two clearly different speeds (:data:`SPEED_SPREAD`).
    dt : float
        RK4 step [s].
    max_iterations : int
        Levenberg-Marquardt iterations before giving up.
    power_noise : float, optional
        The power meter's relative noise on each sample [-] (0.01-0.02 is typical); given,
        each value also gets ``std_total``, its standard error with that noise added (the
        residuals do not show all of it: docs/CALIBRATION.md), and that is the error the
        result reports (:attr:`~pacing.calibration.result.FittedValue.standard_error`). The
        meter's noise is known when it is stated here: its maker's stated accuracy serves
        (+/-1 % for SRM and Garmin Vector 3, +/-1.5 % for PowerTap, +/-2 % for Stages);
        None reports the statistical errors alone.
    wheel_scale : float
        Factor on the wheel's distance: the velodrome's lap over the wheel's
        (:attr:`pacing.calibration.laps.LapPresses.ratio`) makes the wheel the track's.

    Returns
    -------
    CalibrationResult

    Raises
    ------
    TypeError, ValueError
        For arguments of the wrong type or value, a profile that ends before the last
        timed distance, or too few intervals (:func:`pacing.calibration.check_count`).

    Warns
    -----
    RuntimeWarning
        Each of the result's warnings.
    """
    started = time.perf_counter()
    _check(problem, power, splits, speed_channel, clock_offset_s, fit, dt, max_iterations,
           power_noise)  # fmt: skip
    _check_power_noise(power_noise)
    found: list[str] = []
    wheel = _wheel(problem, power, clock_offset_s, wheel_scale, found) if speed_channel else None
    obs = observations(splits, wheel, kinds=("splits", "wheel"))
    names = _choose(fit, obs, problem, found)
    check_count(names, obs.observed_s.size)
    values = _start_values(problem, obs, clock_offset_s)

    columns = [DIRECTIONS.index(name) for name in names]
    full: dict[bytes, np.ndarray] = {}
    samples: dict = {}  # the power at the roll-outs' times, sampled once for the fit

    def evaluate(theta):
        try:
            here = {**values, **dict(zip(names, theta, strict=True))}
            r, jac, predicted = _evaluate(problem, power, obs, here, dt, samples)
        except PowerEndsEarly:  # a trial step too slow for the rider: the step is refused
            if np.array_equal(theta, theta0):
                raise
            return None
        full[theta.tobytes()] = jac
        return r, jac[:, columns], predicted

    theta0 = np.array([values[n] for n in names])
    residuals = _residuals(problem, power, obs, values, names, theta0, dt, samples)
    solution = levenberg_marquardt(evaluate, theta0, names, max_iterations, residuals)
    theta, r, jac = solution.theta, solution.residuals, solution.jacobian
    converged = _converged(solution, names, found)
    std, correlation = precision(r, jac)
    order = np.argsort(obs.end_time_s, kind="stable")
    diagnose(r, full[theta.tobytes()], obs, names, correlation, found, splits=splits is not None)
    for message in found:
        warnings.warn(message, RuntimeWarning, stacklevel=2)
    outcome = _Fit(
        names=tuple(names),
        start=values,
        solution=solution,
        std=std,
        std_jackknife=jackknife(r[order], jac[order])[1],
        std_total=std_with_power_noise(problem, power, obs, jac, std, power_noise),
        correlation=correlation,
        converged=converged,
        warnings=tuple(found),
        power_noise=power_noise,
    )
    return _result(problem, obs, outcome, started)


def _wheel(problem, power, offset, scale, found) -> ActualSplits:
    """The wheel's half laps (:func:`wheel_splits`), warning in ``found`` of a gap."""
    if not (math.isfinite(scale) and 0.5 < scale < 2):
        raise ValueError(f"calibrate: wheel_scale must be in (0.5, 2), got {scale!r}")
    wheel = wheel_splits(power, problem.velodrome.lap_length_m, offset, scale=scale)
    _wheel_gap(power, offset, wheel, found)
    return wheel


def _wheel_gap(power: PowerProfile, offset: float, wheel: ActualSplits, found: list[str]):
    """Warn if the wheel's channel ends at a gap before the file does."""
    raw = power.distance_m if power.distance_m is not None else power.speed_mps
    t = power.time_s
    values = bridge_gaps(t, np.asarray(raw, dtype=float))[0]
    gap = np.flatnonzero(np.isnan(values) & (t >= offset))
    if gap.size and not np.isnan(values[gap[0] :]).all():
        ends = np.flatnonzero(~np.isnan(values[gap[0] :]))[0]
        found.append(
            f"the wheel's channel has a gap of {ends} samples at {t[gap[0]]:.0f} s in the file "
            f"(more than {BRIDGE_SAMPLES} are not bridged): its half laps end there, "
            f"{wheel.distance_m.size} of them; cut the session into stretches (no window) to "
            f"use the rest"
        )


def _converged(solution: LeastSquares, names: Sequence[str], found: list[str]) -> bool:
    """Whether the solver converged inside the bounds; say so in ``found`` if not."""
    converged = solution.converged
    if not converged:
        found.append(f"the fit did not converge in {solution.iterations} iterations")
    theta = solution.theta
    stuck = [f"{n} = {v:g}" for n, v in zip(names, theta, strict=True) if v in BOUNDS[n]]
    if stuck:
        converged = False
        found.append(
            f"the fit did not converge: it stops at the end of the allowed range "
            f"({', '.join(stuck)}); the model cannot ride the timed intervals on this power "
            f"(check the splits, the window, the clock offset and the problem's event)"
        )
    return converged


@dataclass(frozen=True, eq=False)
class _Fit:
    """What :func:`calibrate`'s least squares found, before it is a :class:`CalibrationResult`."""

    names: tuple[str, ...]
    """The values fitted, in the order of the arrays."""
    start: dict[str, float]
    """Where every value started (the held ones stay there)."""
    solution: LeastSquares
    """Where Levenberg-Marquardt stopped: the values, residuals, predicted intervals."""
    std: np.ndarray
    """Standard errors from the residual variance."""
    std_jackknife: np.ndarray
    """Standard errors from the delete-a-group jackknife."""
    std_total: np.ndarray
    """Standard errors with the power meter's noise added (NaN if none was stated)."""
    correlation: np.ndarray
    """Correlation matrix of the fitted values."""
    converged: bool
    """Whether the solver converged inside the bounds."""
    warnings: tuple[str, ...]
    """What the fit and its checks found."""
    power_noise: float | None = None
    """The power meter's relative noise the fit was told (None: not stated)."""


def _result(problem: Problem, obs: Observations, fit: _Fit, started: float) -> CalibrationResult:
    """The result of a fit: fitted and held values, and the problem with them in place."""
    values = fit.start
    stds = (fit.std, fit.std_jackknife, fit.std_total)
    fitted = {
        n: FittedValue(n, float(v), float(s), values[n], float(j), float(t))
        for n, v, s, j, t in zip(fit.names, fit.solution.theta, *stds, strict=True)
    }
    held = {n: v for n, v in values.items() if n not in fitted}
    if problem.event.standing_start:
        held.pop("start_speed_mps")
    calibrated = problem
    for name, key in PROBLEM_KEYS.items():
        if name in fitted:
            calibrated = with_value(calibrated, key, fitted[name].value)
    if "cda_m2" in fitted:  # the fitted drag area is given from now on, whatever gave it
        calibrated = replace(calibrated, rider=problem.rider.with_drag_area(fitted["cda_m2"].value))
    notes = (
        f"{obs.observed_s.size} timed intervals ({', '.join(sorted(set(obs.sources)))}), "
        f"interval speeds span {100 * speed_spread(obs):.1f} %",
    )
    predicted = fit.solution.predicted
    doubts = implausible(fitted, fit.correlation, obs.observed_s, obs.observed_s - predicted)
    return CalibrationResult(
        implausible=doubts,
        parameters=fitted,
        held=held,
        correlation=fit.correlation,
        observations=obs,
        predicted_s=fit.solution.predicted,
        converged=fit.converged,
        iterations=fit.solution.iterations,
        warnings=fit.warnings + doubts,
        notes=notes,
        problem=calibrated,
        wall_s=time.perf_counter() - started,
        power_noise=fit.power_noise,
    )
