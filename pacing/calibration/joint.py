"""A session's stretches fitted jointly: one drag area, each stretch its own start speed.

:func:`calibrate_stretches` fits the stretches of steady riding that
:func:`pacing.calibration.stretches.find_stretches` kept, each timed by the wheel's own
half laps from its start (its clock offset: the wheel channel fixes it), with the drag area
(and rolling resistance) shared and a start speed for each stretch. Each stretch's
roll-out rides the file's power past the stretch's end if the model is slower than the
rider, so a trial step never ends the ride early. Beside the pooled value every stretch
gets the drag area its own intervals ask for (one Gauss-Newton step from the pooled fit);
neighbours that differ by more than :data:`STEP_T` standard errors and :data:`STEP_LIMIT_M2`
are a warning: a change of position or kit mid-session.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import replace
from itertools import pairwise

import numpy as np

from pacing.calibration.checks import check_count, diagnose, jackknife
from pacing.calibration.design import std_with_power_noise
from pacing.calibration.fit import (
    MAX_ITERATIONS,
    _check_power_noise,
    _choose,
    _converged,
    _evaluate,
    _Fit,
    _result,
)
from pacing.calibration.least_squares import levenberg_marquardt, precision
from pacing.calibration.result import CalibrationResult, StretchFit
from pacing.calibration.session import (
    CALIBRATION_DT_S,
    DIRECTIONS,
    Observations,
    PowerEndsEarly,
    observations,
    wheel_splits,
)
from pacing.calibration.stretches import Stretch, wheel_speed
from pacing.problem import Problem, check_problem, check_single_rider
from pacing.profile import PowerProfile

__all__ = ["STEP_LIMIT_M2", "STEP_T", "calibrate_stretches"]

STEP_T = 4.0
"""Difference of neighbouring stretches' drag areas, in combined standard errors, beyond
which the fit warns of a step (with :data:`STEP_LIMIT_M2`)."""

STEP_LIMIT_M2 = 0.005
"""Least difference of neighbouring stretches' drag areas that is a step [m^2]: more than
twice the smallest change on-bike aero sensors detect on a track (0.002 m^2, Kordi et al.
2021), so that a well-timed session's tiny errors do not warn of changes nobody made."""

_SPEED = DIRECTIONS.index("start_speed_mps")


def _session(power, lap, stretches, scale, notes) -> tuple[list[Stretch], list[Observations]]:
    """The stretches with enough half laps, and their wheel intervals."""
    kept, timed = [], []
    for stretch in stretches:
        wheel = wheel_splits(power, lap, stretch.start_s, end_s=stretch.end_s, scale=scale)
        if wheel.distance_m.size < 3:
            notes.append(f"stretch {stretch.start_s:.0f}-{stretch.end_s:.0f} s left out: "
                         f"{wheel.distance_m.size} half laps")  # fmt: skip
            continue
        kept.append(stretch)
        timed.append(observations(wheel, kinds=("wheel",)))
    if not kept:
        raise ValueError(f"{power.source}: no stretch of steady riding holds 3 half laps")
    return kept, timed


def _joined(timed: Sequence[Observations], stretches: Sequence[Stretch]) -> Observations:
    """One set of intervals: distances along the stretches end to end, profile times."""
    targets, start, end, observed, ends, sources = [], [], [], [], [], []
    distance, count = 0.0, 0
    for k, (obs, stretch) in enumerate(zip(timed, stretches, strict=True)):
        targets.append(distance + np.concatenate([[0.0], obs.targets_m]))
        start.append(np.where(obs.start < 0, count, obs.start + count + 1))
        end.append(obs.end + count + 1)
        observed.append(obs.observed_s)
        ends.append(obs.end_time_s + stretch.start_s)
        sources += [f"wheel {k + 1}"] * obs.observed_s.size
        distance += float(obs.targets_m[-1])
        count += obs.targets_m.size + 1
    return Observations(
        np.concatenate(targets), np.concatenate(start), np.concatenate(end),
        np.concatenate(observed), np.concatenate(ends), tuple(sources),
    )  # fmt: skip


def _each(r, jac, rows, column, cda) -> tuple[float, float]:
    """The drag area one stretch's rows ask for, and its standard error."""
    design = jac[rows][:, [0, column]]
    delta = np.linalg.lstsq(design, r[rows], rcond=None)[0]
    std = precision(r[rows] - design @ delta, design)[0]
    return float(cda + delta[0]), float(std[0])


def _stretch_fits(kept, r, jac, rows, theta, shared) -> list[StretchFit]:
    """Each stretch's start speed and own drag area (NaN if the drag area is held)."""
    fits = []
    for k, stretch in enumerate(kept):
        cda, cda_std = (_each(r, jac, rows[k], len(shared) + k, theta[0])
                        if "cda_m2" in shared else (math.nan, math.nan))  # fmt: skip
        fits.append(StretchFit(stretch, float(theta[len(shared) + k]), cda, cda_std,
                               rows[k].size, float(np.sqrt(np.mean(r[rows[k]] ** 2)))))  # fmt: skip
    return fits


def _steps(fits: Sequence[StretchFit], found: list[str]) -> None:
    """Warn of a step in the drag area between neighbouring stretches."""
    for a, b in pairwise(fits):
        change = b.cda_m2 - a.cda_m2
        error = math.hypot(a.cda_std, b.cda_std)
        if abs(change) > max(STEP_LIMIT_M2, STEP_T * error):
            found.append(
                f"the drag area steps from {a.cda_m2:.4f} m^2 ({a.stretch.start_s:.0f}-"
                f"{a.stretch.end_s:.0f} s) to {b.cda_m2:.4f} m^2 ({b.stretch.start_s:.0f}-"
                f"{b.stretch.end_s:.0f} s), {abs(change) / max(error, 1e-12):.0f} standard "
                f"errors: a change of position or kit mid-session? The pooled value mixes "
                f"them; fit each part with --window"
            )


def calibrate_stretches(
    problem: Problem,
    power: PowerProfile,
    stretches: Sequence[Stretch],
    *,
    fit: tuple[str, ...] | None = None,
    wheel_scale: float = 1.0,
    dt: float = CALIBRATION_DT_S,
    max_iterations: int = MAX_ITERATIONS,
    power_noise: float | None = None,
) -> CalibrationResult:
    """Fit the drag area (and rolling resistance) to a session's stretches jointly.

    Parameters
    ----------
    problem : Problem
        Rider, bike, air and velodrome; its event is not used (each stretch starts flying).
    power : PowerProfile
        The whole session with its wheel speed or distance channel.
    stretches : sequence of Stretch
        From :func:`pacing.calibration.stretches.find_stretches`.
    fit : tuple of str, optional
        ``cda_m2`` and/or ``rolling_resistance`` (the default as for
        :func:`pacing.calibration.fit.calibrate`).
    wheel_scale, dt, max_iterations, power_noise
        As for :func:`pacing.calibration.fit.calibrate` (the meter's noise enters every
        stretch's intervals, its start speeds fitted beside the shared values).

    Returns
    -------
    CalibrationResult
        With :attr:`CalibrationResult.stretches`: each stretch's start speed and own drag area.
    """
    started = time.perf_counter()
    check_problem("calibrate", problem)
    check_single_rider("calibrate", problem, "one rider's problem per session")
    if fit is not None and "clock_offset_s" in fit:
        raise ValueError("calibrate: the clock offset cannot be fitted with the wheel channel")
    _check_power_noise(power_noise)
    notes: list[str] = []
    kept, timed = _session(power, problem.velodrome.lap_length_m, stretches, wheel_scale, notes)
    joined = _joined(timed, kept)
    found: list[str] = []
    event = replace(problem.event, standing_start=True, start_speed_mps=0.0, run_up_m=0.0)
    standing = replace(problem, event=event)
    shared = [n for n in _choose(fit, joined, standing, found) if n != "start_speed_mps"]
    names = shared + ["start_speed_mps"] * len(kept)
    check_count(names, joined.observed_s.size)
    parameters = problem.parameters()
    v, _ = wheel_speed(power)
    known = ~np.isnan(v)
    speeds = np.interp([s.start_s for s in kept], power.time_s[known], v[known])
    theta0 = np.concatenate([[parameters[n] for n in shared], np.clip(speeds, 1.0, 30.0)])
    sizes = np.cumsum([o.observed_s.size for o in timed])
    rows = np.split(np.arange(joined.observed_s.size), sizes[:-1])
    solution, full = _solve(problem, power, kept, timed, shared, names, theta0, dt, max_iterations)
    theta, r, jac = solution.theta, solution.residuals, solution.jacobian
    converged = _converged(solution, names, found)
    std, correlation = precision(r, jac)
    diagnose(r, full, joined, names, correlation, found, splits=False, design=jac)
    fits = _stretch_fits(kept, r, jac, rows, theta, shared)
    _steps(fits, found)
    for message in found:
        warnings.warn(message, RuntimeWarning, stacklevel=2)
    m = len(shared)
    order = np.argsort(joined.end_time_s, kind="stable")
    outcome = _Fit(
        names=tuple(shared),
        start={**parameters, "clock_offset_s": kept[0].start_s, "start_speed_mps": theta0[m]},
        solution=replace(solution, theta=theta[:m]),
        std=std[:m],
        std_jackknife=jackknife(r[order], jac[order])[1][:m],
        std_total=std_with_power_noise(problem, power, joined, jac, std, power_noise)[:m],
        correlation=correlation[:m, :m],
        converged=converged,
        warnings=tuple(found),
        power_noise=power_noise,
    )
    result = _result(standing, joined, outcome, started)
    held = {n: x for n, x in result.held.items() if n in ("cda_m2", "rolling_resistance")}
    return replace(result, problem=replace(result.problem, event=problem.event), held=held,
                   stretches=tuple(fits), notes=result.notes + tuple(notes))  # fmt: skip


def _solve(problem, power, kept, timed, shared, names, theta0, dt, max_iterations):
    """Levenberg-Marquardt on the stretches together; and the Jacobian by every direction."""
    m, columns = len(shared), [DIRECTIONS.index(n) for n in shared]
    sizes = [o.observed_s.size for o in timed]
    full: dict[bytes, np.ndarray] = {}
    samples: dict = {}  # the power at the roll-outs' times, sampled once for the fit
    parameters = problem.parameters()

    def evaluate(theta):
        values = {"cda_m2": parameters["cda_m2"], "rolling_resistance": parameters[
            "rolling_resistance"], **dict(zip(shared, theta[:m], strict=True))}  # fmt: skip
        rs, jacs, preds, fulls = [], [], [], []
        for k, (stretch, obs) in enumerate(zip(kept, timed, strict=True)):
            here = {**values, "start_speed_mps": theta[m + k], "clock_offset_s": stretch.start_s}
            try:
                r, jac, predicted = _evaluate(problem, power, obs, here, dt, samples)
            except PowerEndsEarly:  # a trial step too slow even on the rest of the file
                if np.array_equal(theta, theta0):
                    raise
                return None
            block = np.zeros((sizes[k], len(theta)))
            block[:, :m] = jac[:, columns]
            block[:, m + k] = jac[:, _SPEED]
            rs.append(r)
            jacs.append(block)
            preds.append(predicted)
            fulls.append(jac)
        full[theta.tobytes()] = np.vstack(fulls)
        return np.concatenate(rs), np.vstack(jacs), np.concatenate(preds)

    solution = levenberg_marquardt(evaluate, theta0, names, max_iterations)
    return solution, full[solution.theta.tobytes()]
