"""What the coach holds: every change of a team's ride with each rider's W', and the pull-off.

A team ride (a :class:`pacing.team.result.TeamPacing` or a
:class:`pacing.team.simulation.TeamSimulation`: both have ``turns``, ``riders`` and
``series``) is read at the end of each turn. :func:`changes` gives, for every change, who
swings off and who takes over, where and when, and what each rider has left of their W'
(in joules and as a share of their own W'); :func:`pull_off` the rider who leaves the race.
The printed sheet (:mod:`pacing.report.sheet`), the report and ``pacing optimize`` show them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from pacing.ride import clock

__all__ = ["Change", "PullOff", "changes", "pull_off", "pull_off_sentence"]


@dataclass(frozen=True)
class Change:
    """One change: the end of turn :attr:`turn`, where its leader swings up and off."""

    turn: int
    """The turn that ends here, from 1."""
    leaving: str
    """The leader who swings off (to the back of the line, or out of the race)."""
    taking_over: str
    """The rider who leads the next turn."""
    at_m: float
    """Race distance of the change [m] (a bend exit)."""
    at_lap: float
    """The same in laps from the start."""
    at_s: float
    """The clock at the change [s]."""
    w_prime_j: Mapping[str, float]
    """Each rider's W' balance at the change [J], by name, in the team's order."""
    w_prime_share: Mapping[str, float]
    """The same as a share of the rider's own W' (1 is full, 0 empty)."""
    pull_off: bool = False
    """True if the leaving rider leaves the race here."""


@dataclass(frozen=True)
class PullOff:
    """The rider who leaves the race, where and when, and what they leave unused."""

    rider: str
    after_turn: int
    """The turn they led last, from 1."""
    at_m: float
    """Race distance of the pull-off [m]."""
    at_lap: float
    """The same in laps from the start."""
    at_s: float
    """The clock at the pull-off [s]."""
    w_prime_left_j: float
    """Their W' balance when they pull off [J]."""
    w_prime_left_share: float
    """The same as a share of their W'."""


def _clock(ride, at_m: float) -> float:
    """The time [s] at race distance ``at_m`` [m] along the ride's series."""
    s = ride.series
    return float(np.interp(at_m, s["distance_m"], s["time_s"]))


def _balances(ride, at_m: float) -> tuple[dict[str, float], dict[str, float]]:
    """Each rider's W' balance at ``at_m`` [J] and as a share of their W'."""
    d = np.asarray(ride.series["distance_m"], dtype=float)
    joules = {
        r.name: float(np.interp(at_m, d, np.asarray(r.w_prime_balance_j, dtype=float)))
        for r in ride.riders
    }
    shares = {r.name: joules[r.name] / r.w_prime_j for r in ride.riders}
    return joules, shares


def changes(ride) -> tuple[Change, ...]:
    """Every change of ``ride``: the end of each turn but the last (which ends at the finish).

    Parameters
    ----------
    ride : TeamPacing or TeamSimulation
        A team's ride (its ``turns``, ``riders``, ``series`` and ``problem``).

    Returns
    -------
    tuple of Change
        In ride order; empty for a ride of one turn (or one that did not finish).
    """
    turns, lap = ride.turns, ride.problem.velodrome.lap_length_m
    off = getattr(ride, "plan", None)
    off_turn = None if off is None else off.pull_off
    out = []
    for k in range(len(turns) - 1):
        at_m = float(turns[k].to_m)
        joules, shares = _balances(ride, at_m)
        out.append(
            Change(
                turn=k + 1,
                leaving=turns[k].rider,
                taking_over=turns[k + 1].rider,
                at_m=at_m,
                at_lap=at_m / lap,
                at_s=float(turns[k].to_s) or _clock(ride, at_m),
                w_prime_j=joules,
                w_prime_share=shares,
                pull_off=k == off_turn,
            )
        )
    return tuple(out)


def pull_off(ride) -> PullOff | None:
    """The pull-off of ``ride``: who leaves, after which turn, where, when and with what.

    None when every rider finishes.
    """
    gone = next((r for r in ride.riders if not r.finishes), None)
    if gone is None or gone.pulled_off_at_m is None:
        return None
    at_m = float(gone.pulled_off_at_m)
    after = next(
        (k for k, t in enumerate(ride.turns, 1) if t.rider == gone.name and t.to_m >= at_m - 1e-6),
        len(ride.turns),
    )
    left, share = _balances(ride, at_m)
    return PullOff(
        rider=gone.name,
        after_turn=after,
        at_m=at_m,
        at_lap=at_m / ride.problem.velodrome.lap_length_m,
        at_s=_clock(ride, at_m),
        w_prime_left_j=left[gone.name],
        w_prime_left_share=share[gone.name],
    )


def pull_off_sentence(ride) -> str:
    """The pull-off in words: who, after which turn, at which lap and distance, what is left."""
    off = pull_off(ride)
    if off is None:
        return f"Nobody pulls off: all {len(ride.riders)} riders finish."
    return (
        f"{off.rider} pulls off after turn {off.after_turn}, at lap {off.at_lap:.2f} "
        f"({off.at_m:,.0f} m, {clock(off.at_s, 2)}), with {off.w_prime_left_j:,.0f} J "
        f"({100 * off.w_prime_left_share:.0f} %) of W' left."
    )
