"""From a roll-out to a ride: the end sample, splits, series, clipping and W' balance.

The post-processing of :func:`pacing.simulation.simulate`, for either procedure's
:class:`pacing.integrate.Grid` (RK4 or the paper's).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable, Mapping
from typing import TypedDict

import numpy as np

from pacing.integrate import REC, Grid, crossings, hermite, record_at, time_limit_s
from pacing.model import energy
from pacing.model.energy import TauModel, WPrimeBalance
from pacing.problem import Event, Problem, Rider
from pacing.profile import PowerSource
from pacing.ride import Split, WPrimeMinimum, reached_text

__all__ = [
    "MAX_SPEED_MPS",
    "SERIES_NAMES",
    "EndSample",
    "at_the_gun",
    "check_finite",
    "clipping",
    "end_of_ride",
    "hold_note",
    "ride_limits",
    "sample",
    "series_of",
    "splits_of",
    "unfinished_message",
    "w_prime_balances",
    "w_prime_minimum",
]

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
"""Names of :attr:`SimulationResult.series`, in order: :data:`pacing.ride.SERIES_NAMES` and
the requested power, the normal force, the integral model's W' balance and the region."""

_CLIP_TOLERANCE_W = 1e-6
"""Requested minus applied power above which power counts as clipped [W]."""


class EndSample(TypedDict):
    """The state where a ride ends (its finish, or where the power or the time runs out)."""

    k: int
    """Index of the step the end falls in (grid points ``0..k`` come before it)."""
    t: float
    """Time [s]."""
    s: float
    """Race distance on the wheel path [m]."""
    v: float
    """Centre-of-mass speed [m/s]."""
    requested: float
    """Requested power [W]."""
    rec: np.ndarray
    """The record there (:data:`pacing.integrate.RECORD_NAMES`, each in its unit)."""


def series_of(
    problem: Problem, grid: Grid, end: EndSample, tau_model: TauModel, tau_s: float | None
) -> tuple[dict[str, np.ndarray], WPrimeBalance, WPrimeBalance, list[str]]:
    """The series up to the end sample (read-only), both W' balances and their notes.

    ``tau_model`` and ``tau_s`` (the integral model's recovery time constant [s], None to
    derive it) go to :func:`w_prime_balances`.
    """
    n = end["k"] + 1  # grid points before the end sample
    rec = np.hstack([grid.rec[:, :n], end["rec"][:, None]])
    rec.setflags(write=False)  # its rows become series: read-only views, not copies
    t = np.append(grid.t[:n], end["t"])
    s = np.append(grid.s[:n], end["s"])
    series = {
        "time_s": t,
        "distance_m": s,
        "power_w": rec[REC["power_w"]],
        "power_requested_w": np.append(grid.requested[:n], end["requested"]),
        "power_limit_w": rec[REC["power_limit_w"]],
        "speed_com_mps": np.append(grid.v[:n], end["v"]),
        "speed_wheel_mps": rec[REC["v_wheel_mps"]],
        "lean_deg": 90.0 - np.degrees(rec[REC["alpha_rad"]]),
        "camber_deg": rec[REC["camber_deg"]],
        "rolling_force_n": rec[REC["rolling_n"]],
        "drag_force_n": rec[REC["drag_n"]],
        "normal_force_n": rec[REC["normal_n"]],
        "slip_ratio": rec[REC["slip_ratio"]],
        "cadence_rpm": rec[REC["cadence_rpm"]],
    }
    # Every record at once (lean_deg is finite where alpha is), then the series of its own.
    if not (
        _all_finite(rec, t, s, series["power_requested_w"])
        and np.max(series["speed_com_mps"]) <= MAX_SPEED_MPS
    ):
        check_finite(series)
    at_venue = dataclasses.replace(problem.rider, cp_w=problem.cp_at_venue_w)  # altitude's CP
    differential, integral, notes = w_prime_balances(
        t, series["power_w"], at_venue, tau_model, tau_s
    )
    series["w_prime_balance_j"] = differential.balance_j
    series["w_prime_balance_integral_j"] = integral.balance_j
    if not _all_finite(differential.balance_j, integral.balance_j):
        check_finite({name: series[name] for name in _CHECKED_AFTER_W_PRIME})
    series["region"] = problem.velodrome.region(s).astype(int)
    return {name: _read_only(series[name]) for name in SERIES_NAMES}, differential, integral, notes


def _all_finite(*arrays: np.ndarray) -> bool:
    """Whether every value of the arrays is finite (their sums are).

    A sum is finite when every term is, and may overflow when they are: :func:`check_finite`
    then looks closer, as it does itself.
    """
    return all(math.isfinite(np.sum(values)) for values in arrays)


_CHECKED_AFTER_W_PRIME = (
    "time_s",
    "power_requested_w",
    "speed_com_mps",
    "w_prime_balance_j",
    "w_prime_balance_integral_j",
)
"""The series :func:`check_finite` looks at again once the W' balances are added: those two
and the ones its message quotes (the others were checked before)."""

MAX_SPEED_MPS = 100.0
"""Highest speed a simulation may reach [m/s] (360 km/h, some four times the fastest track
cycling): beyond it the model's numbers mean nothing, and the requested power is absurd."""


def check_finite(series: Mapping[str, np.ndarray]) -> None:
    """ValueError naming the first series that is not finite, where, and the power there.

    A centre-of-mass speed over :data:`MAX_SPEED_MPS` counts as not finite.
    """
    speed = np.asarray(series["speed_com_mps"])
    # A sum is finite when every term is (and may overflow when they are: then look closer).
    if np.max(speed) <= MAX_SPEED_MPS and all(
        math.isfinite(np.sum(values)) for values in series.values()
    ):
        return
    for name, values in series.items():
        bad = ~np.isfinite(values)
        if name == "speed_com_mps":
            bad |= speed > MAX_SPEED_MPS
        if bad.any():
            i = int(np.argmax(bad))
            what = "is not finite" if not np.isfinite(values[i]) else f"exceeds {MAX_SPEED_MPS:g}"
            raise ValueError(
                f"the simulation's {name} {what} ({values[i]:.6g}) at t = "
                f"{series['time_s'][i]:.3f} s, where {series['power_requested_w'][i]:.6g} W is "
                f"asked for: the power is beyond anything the model can ride"
            )


def w_prime_balances(
    t: np.ndarray, applied: np.ndarray, rider: Rider, tau_model: TauModel, tau_s: float | None
) -> tuple[WPrimeBalance, WPrimeBalance, list[str]]:
    """W' balance of the applied power by both models, and notes on how tau was found.

    ``t`` is time [s] and ``applied`` the power [W] at each sample; ``rider`` gives CP [W]
    and W' [J]; the integral model's tau [s] is ``tau_s``, or found by ``tau_model`` when
    None.

    The W' models' own caveats (e.g. an undefined D_CP for a ride that never recovers, as in
    most pursuits) describe the analysis, not the ride: they become notes, not warnings.
    """
    notes: list[str] = []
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


# --------------------------------------------------------------------------------------------
# The end of the ride and the crossings


def sample(
    grid: Grid, k: int, tau: float, pv: np.ndarray, power_at: Callable[[np.ndarray], np.ndarray]
) -> EndSample:
    """State and record at ``t_k + tau dt`` (Hermite for RK4, linear for the paper).

    ``tau`` is the fraction of step ``k`` [-], ``pv`` the parameter vector
    (:func:`pacing.model.dynamics.parameter_vector`, each entry in its unit) and ``power_at`` the
    requested power [W] at a time [s].
    """
    h = grid.t[k + 1] - grid.t[k]
    t = grid.t[k] + tau * h
    requested = float(power_at(t))
    if grid.hermite:
        vw, acc = grid.rec[REC["v_wheel_mps"]], grid.rec[REC["accel_mps2"]]
        s, _ = hermite(tau, h, grid.s[k], grid.s[k + 1], vw[k], vw[k + 1])
        v, _ = hermite(tau, h, grid.v[k], grid.v[k + 1], acc[k], acc[k + 1])
        v = max(float(v), 0.0)
        rec = record_at(np.array([s, v]), requested, pv, grid.lean_iterations)
    else:
        s = grid.s[k] + tau * (grid.s[k + 1] - grid.s[k])
        v = grid.v[k] + tau * (grid.v[k + 1] - grid.v[k])
        rec = grid.rec[:, k] + tau * (grid.rec[:, k + 1] - grid.rec[:, k])
        rec[REC["v_wheel_mps"]] = grid.rec[REC["v_wheel_mps"], k]  # the step's wheel speed
    return EndSample(k=k, t=float(t), s=float(s), v=float(v), requested=requested, rec=rec)


def end_of_ride(
    grid: Grid, problem: Problem, source: PowerSource, pv: np.ndarray
) -> tuple[EndSample, bool]:
    """The end sample (finish, or where the power or the time limit ends) and if finished.

    The finish counts if it falls before the power ends, or within ``source.hold_s`` [s]
    after; ``pv`` is the parameter vector, as for :func:`sample`. A time-limited event
    finishes at the gun (``event.duration_s``), within the step it falls in as a crossing
    does: :func:`at_the_gun`.
    """
    if problem.event.duration_s is not None:
        return at_the_gun(grid, problem.event.duration_s, source, pv)
    distance = problem.event.require_distance("simulate")
    limit = time_limit_s(distance)
    if grid.s[-1] >= distance:
        steps, fractions = crossings(grid, [distance])
        k, tau = int(steps[0]), float(fractions[0])
        if grid.t[k] + tau * (grid.t[k + 1] - grid.t[k]) <= min(
            source.stop_s + source.hold_s, limit
        ):
            end = sample(grid, k, tau, pv, source.power_at)
            end["s"] = float(distance)  # the crossing is solved to 1e-13 m
            return end, True
    return _stopped(grid, min(source.stop_s, limit, grid.t[-1]), source, pv), False


def at_the_gun(
    grid: Grid, duration: float, source: PowerSource, pv: np.ndarray
) -> tuple[EndSample, bool]:
    """The end sample of a time-limited event (``duration`` [s]) and if it finished.

    At the gun the state is interpolated within its step as a crossing is (the Hermite
    interpolant for RK4, :func:`sample`): the distance there is the distance at the gun. The
    power must last to the gun, or end within ``source.hold_s`` [s] of it; else the ride
    ends where the power does, unfinished.
    """
    if source.stop_s + source.hold_s >= duration and grid.t[-1] >= duration:
        end = _stopped(grid, duration, source, pv)
        end["t"] = float(duration)  # t_k + tau dt, to round-off
        return end, True
    return _stopped(grid, min(source.stop_s, grid.t[-1]), source, pv), False


def _stopped(grid: Grid, t_stop: float, source: PowerSource, pv: np.ndarray) -> EndSample:
    """The sample at time ``t_stop`` [s], in the step that holds it."""
    k = max(int(np.searchsorted(grid.t, t_stop, side="left")) - 1, 0)
    tau = float((t_stop - grid.t[k]) / (grid.t[k + 1] - grid.t[k]))
    return sample(grid, k, tau, pv, source.power_at)


def ride_limits(problem: Problem) -> tuple[float, float]:
    """How far [m] and how long [s] at most a simulation rides: to the finish, or the gun.

    A race over a distance stops at the distance or at :func:`pacing.integrate.time_limit_s`;
    a time-limited event at the gun (``event.duration_s``), whatever the distance.
    """
    event = problem.event
    if event.duration_s is not None:
        return math.inf, event.duration_s
    distance = event.require_distance("simulate")
    return distance, time_limit_s(distance)


def hold_note(
    end: EndSample, source: PowerSource, finished: bool, time_limited: bool = False
) -> list[str]:
    """A note when the end came within the hold after the profile's last sample.

    The end is the finish, or the gun if ``time_limited``.
    """
    if not (finished and end["t"] > source.stop_s):
        return []
    held = end["t"] - source.stop_s
    until = "the gun" if time_limited else "the finish"
    return [
        f"the power profile ends {held:.3g} s before {until}: its last power, "
        f"{end['requested']:g} W, is held to {until} (at most {source.hold_s:.3g} s is held)"
    ]


def unfinished_message(end: EndSample, source: PowerSource, event: Event, paper: bool) -> str:
    """The warning for a ride that ends short: where, and why (power, speed, time limit).

    ``event`` is the problem's; ``paper`` says the paper's procedure rode it. A time-limited
    event ends short only where its power does: ``"power profile ends at 3000.0 s, 600.0 s
    before the gun (3600 s), after 46,812 m"``.
    """
    where = reached_text(end["s"], event.distance_m, decimals=0)
    if end["t"] >= source.stop_s - 1e-9:
        gun = event.duration_s
        before = "" if gun is None else f", {gun - end['t']:.1f} s before the gun ({gun:g} s),"
        return f"power profile ends at {end['t']:.1f} s{before} after {where}"
    if paper and not end["v"] > 0:
        return (
            f"paper procedure: speed fell to zero at {end['t']:.2f} s after {where} "
            f"(F_T = eta P / v cannot continue)"
        )
    return f"not finished after {end['t']:.0f} s (the time limit): {where}"


def splits_of(
    grid: Grid, lap_length: float, end: EndSample, finished: bool
) -> tuple[tuple[Split, ...], tuple[Split, ...]]:
    """Half-lap and lap splits, and kilometre splits, up to the distance reached.

    ``lap_length`` is the track's [m]; a finished ride's last split is at the end sample's
    time exactly.
    """
    reached = end["s"]

    def times(targets):
        if targets.size == 0:
            return targets
        k, tau = crossings(grid, targets)
        crossed = grid.t[k] + tau * (grid.t[k + 1] - grid.t[k])
        # the finish is the end sample's time exactly
        return np.where(finished & (np.abs(targets - reached) < 1e-9), end["t"], crossed)

    half = lap_length / 2
    targets = half * np.arange(1, math.floor(reached / half + 1e-9) + 1)
    km = 1000.0 * np.arange(1, math.floor(reached / 1000.0 + 1e-9) + 1)
    # Both in one vectorised solve; Python floats from tolist(): the same doubles, without
    # a float() per value.
    found = times(np.concatenate([targets, km])).tolist()
    pairs = zip(targets.tolist(), found[: targets.size], strict=True)
    splits = tuple(Split(d, ts, i % 2 == 1) for i, (d, ts) in enumerate(pairs))
    kilometres = tuple(
        Split(d, ts, abs(d / lap_length - round(d / lap_length)) < 1e-9)
        for d, ts in zip(km.tolist(), found[targets.size :], strict=True)
    )
    return splits, kilometres


def clipping(series: Mapping[str, np.ndarray], dt: float) -> tuple[float, float, list[str]]:
    """Time [s] and energy [J] the pedalling limit cut from the requested power, and a note.

    ``series`` holds ``time_s``, ``power_requested_w`` and ``power_w``; ``dt`` is the step [s].
    """
    t, requested, applied = series["time_s"], series["power_requested_w"], series["power_w"]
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


def _read_only(values: np.ndarray) -> np.ndarray:
    """``values`` made read-only in place: :func:`series_of` builds every series afresh."""
    values.setflags(write=False)
    return values


def w_prime_minimum(balance: WPrimeBalance, distance: np.ndarray) -> WPrimeMinimum:
    """The lowest point of a W' balance, with the race distance ``distance`` [m] there."""
    i = balance.index_of_minimum
    return WPrimeMinimum(
        balance_j=balance.minimum_j,
        time_s=balance.time_of_minimum_s,
        distance_m=float(distance[i]),
        fraction_used=balance.fraction_used,
        model=balance.model,
        tau_s=balance.tau_s,
    )
