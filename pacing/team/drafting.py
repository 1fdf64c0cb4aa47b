"""Drafting factors against measured power: the riders' steady power in each position.

Broker, Kyle & Burke (1999) measured the crank power of a national squad in each position
of the line at 60 km/h (:data:`pacing.problem.BROKER_POWER_RATIOS`). :func:`steady_powers`
gives the model's for a squad and a set of factors (each rider in each position at a
steady speed round the track, the lap-mean crank power), and :func:`factors_from_ratios`
the factors that reproduce given ratios: how the ``"broker-1999"`` model's followers
(:data:`pacing.problem.BROKER_FACTORS`) were derived.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from pacing.problem import BROKER_POWER_RATIOS, Problem, TurnPlan
from pacing.team.segments import _team_of
from pacing.team.statement import _track_function, team_layout, team_quantities

__all__ = ["BROKER_SPEED_MPS", "factors_from_ratios", "steady_powers"]

BROKER_SPEED_MPS = 60 / 3.6
"""The speed of Broker et al.'s measurements [m/s]."""


def steady_powers(
    problem: Problem, speed_mps: float = BROKER_SPEED_MPS, points: int = 400
) -> np.ndarray:
    """Lap-mean crank power of each rider in each position at a steady speed [W].

    Parameters
    ----------
    problem : Problem
        The squad (:attr:`Problem.team`, its drafting factors), the air and the track.
    speed_mps : float
        Centre-of-mass speed, held round the lap [m/s].
    points : int
        Points along the lap the mean is taken over (evenly spaced in distance; at a
        steady speed the time-mean).

    Returns
    -------
    numpy.ndarray
        ``(riders, positions)``: row i is rider i, column j position j (0 = leader).
    """
    layout = team_layout(problem)
    n, lap = layout.riders, problem.velodrome.lap_length_m
    s = (np.arange(points) + 0.5) * lap / points + lap  # the second lap: no segment edge
    out = np.zeros((n, n))
    for shift in range(n):  # rider (shift + j) % n in position j
        order = tuple((shift + j) % n for j in range(n))
        plan = TurnPlan(order, (layout.segments,))
        pvec = layout.vector(problem, plan)
        tracks = np.asarray(_track_function(layout)(s[None, :], pvec))
        w = np.full((n, points), 1.0)
        power = np.asarray(
            team_quantities(layout)(
                np.full((1, points), speed_mps), w, np.zeros((1, points)), tracks, pvec
            )[1]
        )
        for j, i in enumerate(order):
            out[i, j] = power[i].mean()
    return out


def factors_from_ratios(
    problem: Problem,
    ratios=BROKER_POWER_RATIOS,
    leader: float = 0.96,
    speed_mps: float = BROKER_SPEED_MPS,
) -> tuple[float, ...]:
    """Drag-area factors whose squad-mean power ratios at ``speed_mps`` are ``ratios``.

    The power is affine in the factor (drag times factor plus rolling and scrub), so two
    evaluations of :func:`steady_powers` give each rider's aerodynamic and other parts; the
    factor of position j solves ``mean(f_j D + R) = r_j mean(f_1 D + R)``.
    """
    squad = _team_of(problem)
    n = len(squad.riders)
    powers = []
    for f in (1.0, 0.5):
        flat = replace(squad.drafting, factors=(f,) * n, leader=None, mass_scaling=0.0)
        team = replace(squad, drafting=flat)
        powers.append(steady_powers(replace(problem, team=team), speed_mps)[:, 0].mean())
    aero = (powers[0] - powers[1]) / 0.5
    other = powers[0] - aero
    lead = leader * aero + other
    return (leader, *(float((r * lead - other) / aero) for r in ratios[1:n]))
