"""A squad's solved ride as the ride of the same squad listed in another order.

The search solves a squad in a canonical order of its riders (:func:`pacing.team.search.
canonical_squad`); the ride it returns is that of the squad as listed. Both are the same NLP
with the riders' entries of its parameters permuted, so the canonical optimum, its variables
and multipliers permuted alike, is the listed squad's optimum to round-off: started from it,
IPOPT converges in a few iterations where a cold solve takes 35-100 (benchmarks/README.md,
"The listed squad started from the search's ride").
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import casadi as ca
import numpy as np

from pacing.problem import Problem, TurnPlan
from pacing.team.optimizer import TeamOptimizer
from pacing.team.result import TeamPacing

__all__ = ["as_listed", "inverse", "permuted_start", "renamed"]

PROBES = 2
"""Random points at which the constraints are evaluated to match their rows."""


def as_listed(
    optimizer: TeamOptimizer, problem: Problem, best: TeamPacing, order: tuple[int, ...]
) -> TeamPacing:
    """``best``, the canonical squad's, as the ride of ``problem``: its riders in their order.

    Rider ``k`` of ``best``'s squad is rider ``order[k]`` of ``problem``'s. Solved again from
    ``best`` permuted (:func:`permuted_start`: a few iterations) where the warm start builds
    nothing slow, else from the statement's guess; if neither converges and ``best`` did, or
    ``problem``'s riders need another NLP (their limits' fatigue in another order), the
    canonical squad's ride stands (its names are the same).
    """
    try:
        optimizer.check_compatible(problem)
    except ValueError:  # another NLP (the riders' fatigue in another order): no re-solve
        return best
    plan = renamed(best.plan, order)
    warm = best.success and optimizer.warm_start_ready
    start = permuted_start(optimizer, best, problem, plan, order) if warm else None
    again = None
    if start is not None:
        again = optimizer.solve(problem, plan=plan, start=start, warm_start=True)
    if again is None or not again.success:
        again = optimizer.solve(problem, plan=plan)
    return again if again.success or not best.success else best


def inverse(order: tuple[int, ...]) -> tuple[int, ...]:
    """The permutation that undoes ``order``."""
    out = [0] * len(order)
    for k, i in enumerate(order):
        out[i] = k
    return tuple(out)


def renamed(plan: TurnPlan, order: tuple[int, ...]) -> TurnPlan:
    """``plan`` with rider ``k`` renamed ``order[k]``."""
    return TurnPlan(tuple(order[k] for k in plan.order), plan.turns, plan.pull_off)


def permuted_start(
    optimizer: TeamOptimizer,
    ride: TeamPacing,
    problem: Problem,
    plan: TurnPlan,
    order: Sequence[int],
) -> TeamPacing | None:
    """``ride`` as a warm start for ``problem`` riding ``plan``; None if the rows do not match.

    Rider ``k`` of ``ride``'s squad is rider ``order[k]`` of ``problem``'s, and ``plan`` is
    ``ride.plan`` with its riders so renamed. The variables are permuted by their blocks (each
    phase's W' balances, the last of its states); the constraints' rows by their values at
    :data:`PROBES` random points, the same numbers from the same operations in another row.
    """
    transcription = optimizer.transcription
    riders = len(order)

    def variables(vector) -> np.ndarray:
        blocks = transcription.unpack(vector)
        for name, values in blocks.items():
            if name.endswith((".X", ".XC")):
                moved = values.copy()
                first = values.shape[0] - riders  # the W' balances are the last states
                for k, i in enumerate(order):
                    moved[first + i] = values[first + k]
                blocks[name] = moved
        return transcription.pack(blocks)

    rows = _row_order(optimizer, ride, variables, optimizer.layout.vector(problem, plan))
    if rows is None:
        return None
    lam_g = np.asarray(ride.raw["lam_g"], dtype=float).ravel()[rows]
    raw = {**ride.raw, "x": variables(ride.raw["x"]), "lam_x": variables(ride.raw["lam_x"])}
    return dataclasses.replace(ride, raw={**raw, "lam_g": lam_g})


def _row_order(optimizer: TeamOptimizer, ride: TeamPacing, variables, listed: np.ndarray):
    """For each constraint row of the listed squad, the canonical row it is; None if none."""
    nlp = optimizer.transcription.nlp
    g = ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])
    rng = np.random.default_rng(0)
    canonical, moved = [], []
    for _ in range(PROBES):
        x = rng.uniform(0.5, 1.5, nlp["x"].numel())
        canonical.append(np.asarray(g(x, ride.raw["parameters"])).ravel())
        moved.append(np.asarray(g(variables(x), listed)).ravel())
    by_canonical, by_moved = np.lexsort(canonical[::-1]), np.lexsort(moved[::-1])
    pairs = zip(canonical, moved, strict=True)
    same = all(np.array_equal(a[by_canonical], b[by_moved]) for a, b in pairs)
    if not same:
        return None
    rows = np.empty_like(by_canonical)
    rows[by_moved] = by_canonical
    return rows
