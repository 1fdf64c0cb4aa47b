"""The calibration's solver: Levenberg-Marquardt on the interval residuals, and its precision.

:func:`levenberg_marquardt` minimises the squared residuals with Marquardt's scaling
(``J^T J + lambda diag(J^T J)``): Gauss-Newton steps when they reduce the squared residuals,
damped when they do not, each parameter kept inside its :data:`BOUNDS`. :func:`precision`
gives the standard errors ``sqrt(diag(s^2 (J^T J)^-1))``, ``s^2 = sum(r^2) / (n - m)``, and
the correlation matrix (:mod:`pacing.calibration.fit` says what they assume).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "BOUNDS",
    "COST_TOLERANCE",
    "SCALES",
    "STEP_TOLERANCE",
    "LeastSquares",
    "levenberg_marquardt",
    "precision",
]

STEP_TOLERANCE = 0.05
"""The fit has converged when a step moves every value by less than this fraction of its
standard error (or a millionth of its :data:`SCALES`, for a session without noise), or
lowers the squared residuals by less than :data:`COST_TOLERANCE` of themselves. Finer
steps chase the model's own jitter: the discrete ride is piecewise smooth (RK4 stages
cross the clothoid's corners as a parameter moves), which leaves the squared residuals
uneven at about 1e-7 of themselves near the minimum, and the last steps to a twentieth of
the standard error move each value by 0.005-0.03 of it. A twentieth, not a hundredth
(measured, benchmarks/README.md, "A twentieth of the standard error"): a one-hour session's
fit takes 6 tangent roll-outs instead of 8, and its values move by at most 0.018 of their
standard errors (the four real sessions of the tests: the drag area by at most 0.008)."""

COST_TOLERANCE = 1e-9
"""Relative decrease of the squared residuals below which a step has converged."""

BOUNDS: dict[str, tuple[float, float]] = {
    "cda_m2": (0.05, 1.0),
    "rolling_resistance": (0.0, 0.05),
    "start_speed_mps": (1.0, 30.0),
    "clock_offset_s": (-3600.0, 86400.0),
}
"""Where each parameter may go during the fit (the problem's own ranges)."""

SCALES: dict[str, float] = {
    "cda_m2": 0.01,
    "rolling_resistance": 0.001,
    "start_speed_mps": 0.1,
    "clock_offset_s": 0.1,
}
"""Typical size of each parameter's change, for the convergence test (a step below a
millionth of it is converged)."""

Evaluation = tuple[np.ndarray, np.ndarray, np.ndarray]
"""What the model gives at some values: residuals, their Jacobian, the predicted intervals."""


@dataclass(frozen=True, eq=False)
class LeastSquares:
    """Where :func:`levenberg_marquardt` stopped."""

    theta: np.ndarray
    """The values, in the order of the names fitted."""
    residuals: np.ndarray
    """Observed minus predicted interval times there [s]."""
    jacobian: np.ndarray
    """The residuals' Jacobian with respect to ``theta``."""
    predicted: np.ndarray
    """The model's interval times there [s]."""
    iterations: int
    """Iterations taken."""
    converged: bool
    """Whether a step met the tolerances (:data:`STEP_TOLERANCE`, :data:`COST_TOLERANCE`)."""


def _step(r: np.ndarray, jac: np.ndarray, damping: float) -> np.ndarray:
    """A Levenberg-Marquardt step: ``(J^T J + damping diag(J^T J)) delta = J^T r``."""
    normal = jac.T @ jac
    scale = np.maximum(np.diag(normal), 1e-30)
    return np.linalg.lstsq(normal + damping * np.diag(scale), jac.T @ r, rcond=None)[0]


def levenberg_marquardt(
    evaluate: Callable[[np.ndarray], Evaluation | None],
    theta: np.ndarray,
    fit: Sequence[str],
    max_iterations: int,
    residuals: Callable[[np.ndarray], np.ndarray | None] | None = None,
) -> LeastSquares:
    """Minimise the squared residuals that ``evaluate`` gives, from ``theta``.

    Parameters
    ----------
    evaluate : callable
        ``theta -> (residuals, jacobian, predicted)``, or None where the model cannot be
        evaluated (a trial step the model cannot ride): that step is refused like one that
        raises the squared residuals.
    theta : numpy.ndarray
        Start values, in the order of ``fit``.
    fit : sequence of str
        Names of the values (keys of :data:`BOUNDS` and :data:`SCALES`).
    max_iterations : int
        Iterations before giving up.
    residuals : callable, optional
        ``theta -> residuals`` (or None, as ``evaluate``), the same residuals to the bit
        without the Jacobian, cheaper. After a refused step the next trial is tried with it
        first, and evaluated in full only if it is taken: near the minimum the damping may
        rise through several refused steps in a row, none of whose Jacobians is used. The
        steps taken, and so the result, are the same with it or without.
    """
    low = np.array([BOUNDS[n][0] for n in fit])
    high = np.array([BOUNDS[n][1] for n in fit])
    tiny = 1e-6 * np.array([SCALES[n] for n in fit])
    first = evaluate(theta)
    if first is None:
        raise ValueError(
            "calibrate: the model cannot ride the session at the start values (the power ends "
            "before the last timed distance): check the problem's drag area and mass, the "
            "splits and the clock offset"
        )
    r, jac, predicted = first
    cost, damping, refused = float(r @ r), 1e-3, False
    for iteration in range(1, max_iterations + 1):
        delta = _step(r, jac, damping)
        trial = np.clip(theta + delta, low, high)
        cost_new, evaluated = _tried(evaluate, residuals if refused else None, trial, cost)
        if evaluated is not None and cost_new <= cost:
            r_new, jac_new, predicted_new = evaluated
            moved = np.abs(trial - theta)
            theta, r, jac, predicted = trial, r_new, jac_new, predicted_new
            small = np.all(moved <= np.maximum(STEP_TOLERANCE * precision(r, jac)[0], tiny))
            if small or cost - cost_new <= COST_TOLERANCE * cost:
                return LeastSquares(theta, r, jac, predicted, iteration, True)
            cost, damping, refused = cost_new, max(damping / 10, 1e-9), False
        else:
            damping, refused = damping * 10, True
            if damping > 1e12:
                break
    return LeastSquares(theta, r, jac, predicted, max_iterations, False)


def _tried(evaluate, residuals, trial: np.ndarray, cost: float) -> tuple[float, Evaluation | None]:
    """The squared residuals at ``trial`` and, unless it is refused, its evaluation.

    With ``residuals`` these come from it first, and ``evaluate`` is called only for a step
    that lowers the squared residuals below ``cost`` (and so is taken).
    """
    if residuals is not None:
        r = residuals(trial)
        if r is None:
            return math.inf, None
        cost_new = float(r @ r)
        if not cost_new <= cost:
            return cost_new, None
    evaluated = evaluate(trial)
    if evaluated is None:
        return math.inf, None
    return float(evaluated[0] @ evaluated[0]), evaluated


def precision(r: np.ndarray, jac: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Standard errors and correlation matrix from the Jacobian and the residual variance."""
    n, m = jac.shape
    covariance = np.linalg.pinv(jac.T @ jac)
    variance = float(r @ r) / (n - m) if n > m else math.nan
    std = np.sqrt(np.maximum(np.diag(covariance), 0.0) * variance)
    scale = np.sqrt(np.maximum(np.diag(covariance), 1e-300))
    return std, covariance / np.outer(scale, scale)
