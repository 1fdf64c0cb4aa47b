"""What a report computes: the optimum and its replay check, or the replay of a power file.

:func:`analyse` runs the optimiser or the simulator (and the sensitivities, if asked) and
returns an :class:`Analysis`: the results a report shows, with what was left out and why.
The checks are small functions: :func:`replay_optimum` rides an optimum's power through the
simulator, :func:`agreement` measures how well the two agree, :func:`predicted_times` and
:func:`split_comparison_rows` set a prediction against ridden :class:`ActualSplits` (as in
Lukes et al. 2012, Figure 8).

Nothing here reads or writes files or draws: :mod:`pacing.io.splits` reads ridden splits,
:mod:`pacing.report` renders an :class:`Analysis` and writes the site.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from pacing.optimization import Collocation, OptimalPacing
    from pacing.problem import Problem
    from pacing.ride import Ride
    from pacing.sensitivity import SensitivityReport
    from pacing.simulation import SimulationResult

__all__ = [
    "REPLAY_HOLD_S",
    "ActualSplits",
    "Analysis",
    "agreement",
    "analyse",
    "predicted_times",
    "replay_optimum",
    "split_comparison_rows",
]

REPLAY_HOLD_S = 60.0
"""The optimum's last power is held this long after its finish when it is replayed, so the
replay can finish even if it is slower [s]."""


# --------------------------------------------------------------------------------------------
# Ridden splits


@dataclass(frozen=True, eq=False)
class ActualSplits:
    """Split times that were ridden: race distance and time from the start, one per split."""

    distance_m: np.ndarray
    """Race distance of each split [m], increasing."""
    time_s: np.ndarray
    """Time from the start at each split [s], increasing."""
    source: str = ""
    """Where the times came from (a file name)."""

    def __post_init__(self):
        d = np.array(self.distance_m, dtype=float)
        t = np.array(self.time_s, dtype=float)
        if d.ndim != 1 or d.shape != t.shape or d.size < 1:
            raise ValueError(
                f"actual splits need equal-length distance_m and time_s, got {d.shape} and "
                f"{t.shape}"
            )
        if not (np.all(np.isfinite(d)) and np.all(np.isfinite(t))):
            raise ValueError("actual splits must be finite numbers")
        if d[0] <= 0 or np.any(np.diff(d) <= 0) or t[0] <= 0 or np.any(np.diff(t) <= 0):
            raise ValueError("actual splits' distances and times must be positive and increase")
        d.setflags(write=False)
        t.setflags(write=False)
        object.__setattr__(self, "distance_m", d)
        object.__setattr__(self, "time_s", t)


def predicted_times(ride: Ride, distances: Any) -> np.ndarray:
    """Predicted time [s] at each race distance [m]; NaN beyond the distance reached.

    Exact at the ride's own splits and finish; elsewhere interpolated linearly in the series
    (its samples are metres apart, so the error is well below a millisecond).

    Parameters
    ----------
    ride : Ride
        The prediction.
    distances : array_like
        Race distances [m].
    """
    distances = np.asarray(distances, dtype=float)
    d = np.asarray(ride.series["distance_m"], dtype=float)
    t = np.asarray(ride.series["time_s"], dtype=float)
    keep = np.append(np.diff(d) > 0, True)
    out = np.interp(distances, d[keep], t[keep], right=np.nan)
    for split in ride.splits:
        out[np.abs(distances - split.distance_m) < 1e-6] = split.time_s
    if ride.finish_time_s is not None:
        out[np.abs(distances - ride.distance_m) < 1e-6] = ride.finish_time_s
    return out


def split_comparison_rows(result: Ride, actual: ActualSplits) -> list[dict[str, float]]:
    """Predicted against ridden time at each ridden split.

    Returns rows ``{"distance_m", "actual_s", "predicted_s", "difference_s",
    "interval_difference_s"}``; differences are predicted minus actual [s] (positive: the
    model is slower), the interval difference is over the stretch since the previous split.
    """
    predicted = predicted_times(result, actual.distance_m)
    rows, previous = [], 0.0
    for d, a, p in zip(actual.distance_m, actual.time_s, predicted, strict=True):
        diff = float(p - a)
        rows.append(
            {
                "distance_m": float(d),
                "actual_s": float(a),
                "predicted_s": float(p),
                "difference_s": diff,
                "interval_difference_s": diff - previous,
            }
        )
        previous = diff if math.isfinite(diff) else previous
    return rows


SPLIT_TOLERANCE = 0.03
"""Relative difference of predicted and ridden time at a split beyond which they part [-]."""


def split_divergence(rows: list[dict[str, float]]) -> str | None:
    """A warning when predicted and ridden splits part by more than :data:`SPLIT_TOLERANCE`.

    ``rows`` are :func:`split_comparison_rows`; the worst split (by relative difference) is
    named. None when every split agrees within the tolerance.
    """
    finite = [r for r in rows if math.isfinite(r["difference_s"]) and r["actual_s"] > 0]
    if not finite:
        return None
    worst = max(finite, key=lambda r: abs(r["difference_s"]) / r["actual_s"])
    share = worst["difference_s"] / worst["actual_s"]
    if abs(share) <= SPLIT_TOLERANCE:
        return None
    return (
        f"predicted and ridden splits part by {worst['difference_s']:+.2f} s "
        f"({100 * share:+.1f} %) at {worst['distance_m']:g} m, more than "
        f"{100 * SPLIT_TOLERANCE:g} %: check the window of the power file (--window), the "
        f"problem (CdA, air, gear, track) and the splits file"
    )


# --------------------------------------------------------------------------------------------
# The optimum replayed


def replay_optimum(optimum: OptimalPacing, **simulate_options: Any) -> SimulationResult:
    """Ride an optimum's power against time through :func:`pacing.simulation.simulate`.

    The last power is held for :data:`REPLAY_HOLD_S` after the optimum's finish, so a replay
    that is a little slower still finishes. A time-limited event (the hour) is replayed to
    the distance its optimum reaches at the gun, so the replay's time there is the check.
    ``simulate_options`` go to ``simulate``.
    """
    from dataclasses import replace

    from pacing.profile import PowerProfile
    from pacing.simulation import simulate

    t, p = optimum.power_against_time()
    t = np.append(np.asarray(t, dtype=float), t[-1] + REPLAY_HOLD_S)
    p = np.append(np.asarray(p, dtype=float), p[-1])
    profile = PowerProfile.from_points(t, p, source="optimal pacing")
    problem = optimum.problem
    if problem.event.time_limited:
        event = replace(problem.event, duration_s=None, distance_m=optimum.finish_distance_m)
        problem = replace(problem, event=event)
    return simulate(problem, profile, **simulate_options)


def agreement(optimum: Ride, replay: Ride) -> dict[str, float]:
    """How well a replay of the optimum agrees with it.

    Returns ``optimum_s`` and ``replay_s`` (finish times [s], NaN if the replay does not
    finish), ``difference_s`` (replay minus optimum) and ``max_split_difference_s`` (the
    largest difference at the optimum's splits) [s].
    """
    distance = np.array([s.distance_m for s in optimum.splits])
    reference = np.array([s.time_s for s in optimum.splits])
    diff = predicted_times(replay, distance) - reference
    finished = replay.finish_time_s is not None
    return {
        "optimum_s": optimum.finish_time_s,
        "replay_s": replay.finish_time_s if finished else math.nan,
        "difference_s": replay.finish_time_s - optimum.finish_time_s if finished else math.nan,
        "max_split_difference_s": float(np.nanmax(np.abs(diff))) if diff.size else math.nan,
    }


# --------------------------------------------------------------------------------------------
# Everything a report needs


@dataclass(frozen=True, eq=False)
class Analysis:
    """The results a report shows, and what was left out of it."""

    result: Ride
    """The ride reported: the optimum, or the replay of a power file."""
    replay: SimulationResult | None = None
    """With an optimum: its replay through the simulator (:func:`replay_optimum`)."""
    actual: ActualSplits | None = None
    """Ridden splits to compare with the prediction."""
    sensitivity: SensitivityReport | None = None
    """The ranking of parameters, if asked for and computed."""
    notes: tuple[str, ...] = ()
    """What the analysis left out and why, in sentences."""

    @property
    def problem(self) -> Problem:
        """The race: the problem the reported ride rode."""
        return self.result.problem

    def agreement(self) -> dict[str, float] | None:
        """:func:`agreement` of the optimum and its replay; None without a replay."""
        return None if self.replay is None else agreement(self.result, self.replay)

    def split_rows(self) -> list[dict[str, float]] | None:
        """:func:`split_comparison_rows` for the ridden splits; None without them."""
        if self.actual is None:
            return None
        return split_comparison_rows(self.result, self.actual)


def _replay_sensitivities(problem, power, result, continue_with_generic) -> tuple[Any, list]:
    """The sensitivities of a replayed power file, or why they are left out."""
    from pacing.sensitivity import simulation_sensitivities

    if continue_with_generic and power.end_s < (result.time_reached_s or 0):
        return None, [
            "sensitivities left out: the power file ends before the finish (they are taken "
            "for the file's own power only)"
        ]
    if not result.finished:
        return None, ["sensitivities left out: the ride does not finish"]
    return simulation_sensitivities(problem, power), []


def _team(problem: Problem, power: Any, sensitivity: bool, method, plan) -> tuple:
    """A team pursuit's best plan (or ``plan``), its replay and (if asked) its sensitivities."""
    if power is not None:
        raise ValueError(
            f"problem {problem.name!r} is a team pursuit: its report is of a turn plan's "
            "optimum, not of a power file"
        )
    from pacing.team_optimization import optimize_team_plan
    from pacing.team_search import optimize_team
    from pacing.team_sensitivity import team_sensitivity_report
    from pacing.team_simulation import replay_optimum as replay_team

    if plan is None:
        result = optimize_team(problem, method).best
    else:
        result = optimize_team_plan(problem, plan, method)
    return result, replay_team(result), team_sensitivity_report(result) if sensitivity else None


def analyse(
    problem: Problem,
    *,
    power: Any = None,
    actual: ActualSplits | None = None,
    sensitivity: bool = False,
    method: Collocation | None = None,
    continue_with_generic: bool = False,
    turns: Any = None,
) -> Analysis:
    """Compute what a report needs.

    Without ``power``, the optimum (:class:`pacing.optimization.PacingOptimizer`) and its replay
    through the simulator as a check; with ``power`` (a power profile), the replay of that
    profile. For a team pursuit (``problem.team``), the best plan
    (:func:`pacing.team_search.optimize_team`) and its replay.

    Parameters
    ----------
    problem : Problem
        The race.
    power : PowerProfile, optional
        A measured power profile to replay instead of optimising.
    actual : ActualSplits, optional
        Ridden splits to compare with the prediction.
    sensitivity : bool
        Add the ranking of parameters (:mod:`pacing.sensitivity`): of the optimum
        (re-pacing for every change) or of the replayed profile (the same watts).
    method : pacing.optimization.Collocation, optional
        Discretisation for the optimum.
    continue_with_generic : bool
        With ``power``: ride on with the generic profile if the profile ends early.
    turns : pacing.team.TurnPlan, optional
        A team pursuit's plan to report (default: the best the search finds).
    """
    ranking, notes, replay = None, [], None
    if problem.team is not None:
        result, replay, ranking = _team(problem, power, sensitivity, method, turns)
    elif power is None:
        from pacing.optimization import PacingOptimizer

        optimizer = PacingOptimizer(problem, method)
        result = optimizer.solve()
        replay = replay_optimum(result)
        if sensitivity:
            from pacing.sensitivity import optimum_sensitivities

            ranking = optimum_sensitivities(problem, optimizer)
    else:
        from pacing.simulation import simulate

        result = simulate(problem, power, continue_with_generic=continue_with_generic)
        if sensitivity:
            ranking, notes = _replay_sensitivities(problem, power, result, continue_with_generic)
    if actual is not None:
        parted = split_divergence(split_comparison_rows(result, actual))
        if parted is not None:
            warnings.warn(parted, RuntimeWarning, stacklevel=2)
    return Analysis(result, replay, actual, ranking, tuple(notes))
