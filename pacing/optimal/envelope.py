"""A long race's middle as blocks of laps, each stated by its middle lap.

Through the middle of a long race the ride changes slowly from one lap to the next (the
default rider's 50 km: lap times from 16.05 to 16.20 s over 130 laps as W' is spent, then
the same lap at CP to the last few). A distance phase's mesh cannot be coarser than one
interval per track piece (the curvature's slope jumps at every boundary), so on the full
mesh the NLP grows with the race's length. Here the phase is stated instead as

- its first :data:`OPEN_LAPS` laps and its last :data:`CLOSE_LAPS` or so on the full mesh
  (the start's and the finish's fast changes), and between them
- blocks of at most ``block_laps`` laps, each stated by one lap, its middle one: a phase of
  one lap whose states change by ``Delta`` over it. The block's ``K`` laps change the
  states by ``K Delta``, and its first lap starts ``(K - 1)/2`` laps' change before the
  middle lap does (the midpoint rule on the slowly changing lap: exact where the change
  per lap is constant, its error falls with the square of the block's length).

The statement's own conditions and objective see the phase as it was (its start, its
finish), so every event built from a distance phase can be stated this way
(:func:`enveloped`); :func:`unrolled` gives the ride lap by lap. Measured against the full
mesh (benchmarks/README.md, "A mesh that follows the race, built"): blocks of 12 laps put
the 20, 50 and 100 km and the 30 km at altitude within 0.25 ms of it and the hour within
4 mm, from a sixth to a ninth of its intervals; a single block over the whole middle of the
50 km was 60 ms slower.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import casadi as ca
import numpy as np

from pacing.optimal.collocation import BLOCK_LAPS
from pacing.optimal.ocp import Constraint, OptimalControlProblem, Phase, PhaseEnds, RepeatedLap
from pacing.optimal.transcription import PhaseTrajectory, Transcription
from pacing.ride import Split

__all__ = [
    "CLOSE_LAPS",
    "OPEN_LAPS",
    "block_laps",
    "block_splits",
    "blocks",
    "enveloped",
    "lap_changes",
    "unrolled",
]

OPEN_LAPS = 6
"""Laps at the start of an enveloped phase on the full mesh (the start settles in 4-5)."""
CLOSE_LAPS = 8
"""Laps at least at the end of an enveloped phase on the full mesh (the finish's effort)."""


def blocks(laps: int, block_laps: int) -> list[int]:
    """``laps`` laps shared out into the fewest blocks of at most ``block_laps``, evenly."""
    count = -(-laps // block_laps)
    return [laps // count + (1 if j < laps % count else 0) for j in range(count)]


def enveloped(
    statement: OptimalControlProblem, name: str, block_laps: int = BLOCK_LAPS
) -> OptimalControlProblem:
    """``statement`` with its distance phase ``name``'s middle laps in blocks (the module's).

    The phase keeps its name for its first :data:`OPEN_LAPS` laps (where the splits start);
    the blocks are phases ``name_block1``, ``name_block2``, ... and the rest ``name_end``. The
    statement's conditions, objective and performance see ``name`` as the whole phase; a
    condition added to the returned statement sees ``name`` as its first laps only (state
    it before). A phase with fewer than two laps to put in blocks is left as it is.
    """
    phase = statement.phase(name)
    lap = statement.problem.velodrome.lap_length_m
    if phase.domain != "distance" or phase.end is None:
        raise ValueError(f"enveloped: phase {name!r} is not a distance phase with a fixed end")
    first = lap * max(OPEN_LAPS, math.ceil(phase.start / lap) + 1)
    middle = math.floor((phase.end - first) / lap) - CLOSE_LAPS
    if middle < 2:
        return statement
    whole_phase = replace(phase, mesh_span=phase.mesh_span or (phase.start, phase.end))
    phases, repeated, at = [replace(whole_phase, end=first)], [], first
    for j, laps in enumerate(blocks(middle, block_laps), start=1):
        block = RepeatedLap(f"{name}_block{j}", laps, at)
        phases.append(_block_phase(whole_phase, block, lap))
        repeated.append(block)
        at += laps * lap
    phases.append(replace(whole_phase, name=f"{name}_end", start=at))
    index = statement.phases.index(phase)
    whole = _whole(name, f"{name}_end")
    return replace(
        statement,
        phases=(*statement.phases[:index], *phases, *statement.phases[index + 1 :]),
        boundary=(
            *(_seen_whole(c, whole) for c in statement.boundary),
            *_junctions(name, repeated, phase.w_prime_state),
        ),
        objective=_seen(statement.objective, whole),
        performance=None if statement.performance is None else _seen(statement.performance, whole),
        repeated=(*statement.repeated, *repeated),
        smoothed_joins=(*statement.smoothed_joins, *_joins(phases, repeated, phase.smoothing)),
    )


def _joins(phases: list[Phase], repeated: list[RepeatedLap], eps: float) -> list:
    """The penalty on the pedal force's change across every join the phase now has.

    Between each part and the next, as on the whole phase; and each block's lap joined to
    itself, once for each of the block's ``laps - 1`` joins between its laps.
    """
    names = [ph.name for ph in phases]
    out = [(a, b, eps) for a, b in itertools.pairwise(names)]
    return out + [(r.phase, r.phase, (r.laps - 1) * eps) for r in repeated]


def _block_phase(phase: Phase, block: RepeatedLap, lap: float) -> Phase:
    """The lap that states ``block``: its guess the middle lap's, its smoothing ``laps``-fold.

    The guess is read ``centre`` laps on, half a lap out of step with the track for a block
    of an even count: measured, the nearest whole lap instead took more iterations (the
    50 km 43 against 33, the 100 km 40 against 35), for the same optimum.
    """
    guess, shift = phase.guess, block.centre * lap

    def middle(sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return guess(np.asarray(sigma, dtype=float) + shift)

    return replace(
        phase,
        name=block.phase,
        start=block.first_m,
        end=block.first_m + lap,
        smoothing=block.laps * phase.smoothing,
        guess=middle,
    )


Ends = Mapping[str, PhaseEnds]


def _whole(name: str, last: str) -> Callable[[Ends], Ends]:
    """The ends with ``name`` seen as the whole phase: its start, and the end of ``last``."""

    def seen(ends: Ends) -> Ends:
        first, end = ends[name], ends[last]
        return {**ends, name: PhaseEnds(first.x0, end.xf, first.start, end.end)}

    return seen


def _seen(function: Callable[[Ends, Any], Any], whole: Callable[[Ends], Ends]):
    return lambda ends, q: function(whole(ends), q)


def _seen_whole(constraint: Constraint, whole: Callable[[Ends], Ends]) -> Constraint:
    return replace(constraint, expression=_seen(constraint.expression, whole))


def _junctions(name: str, repeated: Sequence[RepeatedLap], w_prime: int) -> list[Constraint]:
    """Each block's lap where the block's start and its change put it; W' >= 0 between."""

    def start_of(j: int) -> Callable[[Ends], Any]:  # the state where block j begins
        def at(ends: Ends):
            x = ends[name].xf
            for block in repeated[:j]:
                lap = ends[block.phase]
                x = x + block.laps * (lap.xf - lap.x0)
            return x

        return at

    out = []
    for j, block in enumerate(repeated):
        begins = start_of(j)

        def placed(ends, q, block=block, begins=begins):
            lap = ends[block.phase]
            return lap.x0 - begins(ends) - block.centre * (lap.xf - lap.x0)

        out.append(Constraint(f"{block.phase}.placed", placed))
        if j:  # W' where block j begins: at a block's ends the balance is extrapolated
            out.append(Constraint(f"{block.phase}.w_prime", _state(begins, w_prime), 0.0, ca.inf))
    ends_at = start_of(len(repeated))
    out.append(Constraint(f"{name}_end_link", lambda e, q: e[f"{name}_end"].x0 - ends_at(e)))
    return out


def _state(begins: Callable[[Ends], Any], index: int) -> Callable[[Ends, Any], Any]:
    return lambda ends, q: begins(ends)[index]


def unrolled(
    statement: OptimalControlProblem,
    trajectories: list[PhaseTrajectory],
    changes: Mapping[str, np.ndarray],
) -> list[PhaseTrajectory]:
    """``trajectories`` with each block's lap as the block's laps (:func:`block_laps`)."""
    laps = block_laps(statement, trajectories, changes)
    out: list[PhaseTrajectory] = []
    for traj in trajectories:
        out.extend(laps.get(traj.phase.name, [traj]))
    return out


def block_laps(
    statement: OptimalControlProblem,
    trajectories: list[PhaseTrajectory],
    changes: Mapping[str, np.ndarray],
) -> dict[str, list[PhaseTrajectory]]:
    """Each block's laps, one trajectory a lap, from the trajectory of its stated lap.

    ``changes`` holds each block phase's change of its states over its lap (its last knot's
    minus its first, :func:`lap_changes`). Through a block the ride changes linearly with
    the lap: the change over a lap, the lap's shape (its states from its start) and its
    control each move from one lap to the next by what they change towards the
    neighbouring blocks' stated laps per lap between them, the smaller of the two where
    they agree and nothing where they do not (:func:`_minmod`; one block: by nothing). The
    block's stated lap is the one at its centre, and its laps together change the states as
    much as the statement says (the changes' linear parts sum to nothing over the block),
    so the first lap starts where the block starts and the last ends where it ends.
    """
    repeated = {r.phase: r for r in statement.repeated}
    found = [(repeated[t.phase.name], t) for t in trajectories if t.phase.name in repeated]
    lap = statement.problem.velodrome.lap_length_m
    rows = [
        (np.asarray(changes[b.phase], dtype=float)[:, None], t.states - t.states[:, :1],
         np.asarray(t.control, dtype=float))
        for b, t in found
    ]  # fmt: skip
    centres = [b.first_m / lap + b.centre for b, _ in found]
    out = {}
    for j, (block, traj) in enumerate(found):
        sides = [_slopes(rows[j], rows[k], centres[j] - centres[k])
                 for k in (j - 1, j + 1) if 0 <= k < len(found)]  # fmt: skip
        if sides:
            slopes = [_minmod(*pair) for pair in zip(*sides, strict=True)]
        else:
            slopes = [0.0 * part for part in rows[j]]
        out[block.phase] = _laps(block, traj, rows[j], slopes, lap)
    return out


def _slopes(here, there, laps: float) -> list[np.ndarray]:
    """Each of a block's rows' change per lap from a block ``laps`` laps before (< 0: after)."""
    return [(a - b) / laps for a, b in zip(here, there, strict=True)]


def _minmod(*slopes: np.ndarray) -> np.ndarray:
    """The smallest of ``slopes`` where they agree in sign, else 0 (one slope: itself).

    A block next to a kink (W' running out between its neighbours) would otherwise take the
    neighbours' whole difference as its slope and carry its laps past both (W' below zero).
    """
    if len(slopes) == 1:
        return slopes[0]
    low, high = slopes
    return np.where(low * high > 0, np.sign(low) * np.minimum(np.abs(low), np.abs(high)), 0.0)


def _laps(block: RepeatedLap, traj: PhaseTrajectory, row, slopes, lap: float) -> list:
    """The laps of ``block``: its lap's change, shape and control, and their slopes per lap."""
    (change, shape, control), (d_change, d_shape, d_control) = row, slopes
    c = block.centre
    begins = traj.states[:, :1] - c * change  # where the block begins
    out = []
    for i in range(block.laps):
        start = begins + i * change + (i * (i - 1) / 2 - c * i) * d_change
        out.append(
            PhaseTrajectory(
                traj.phase, traj.sigma + i * lap, start + shape + (i - c) * d_shape,
                control + (i - c) * d_control,
            )
        )  # fmt: skip
    return out


def lap_changes(
    statement: OptimalControlProblem, transcription: Transcription, x: np.ndarray
) -> dict[str, np.ndarray]:
    """Each block phase's change of its states over its lap in the NLP's solution ``x``."""
    repeated = statement.repeated
    if not repeated:
        return {}
    parts = transcription.unpack(x)
    return {r.phase: parts[f"{r.phase}.X"][:, -1] - parts[f"{r.phase}.X"][:, 0] for r in repeated}


def block_splits(
    laps: list[PhaseTrajectory], stated: PhaseTrajectory, knots: np.ndarray, marks, lap: float
) -> list[Split]:
    """The half-lap splits of a block's ``laps`` (:func:`block_laps` of its nodes).

    ``stated`` is the block's lap at its nodes, ``knots`` its mesh's knots [m] and ``marks``
    its half-lap marks as ``(knot index, whole lap)``: lap ``k``'s are a lap ``k`` further on.
    """
    at = np.searchsorted(stated.sigma, knots)  # the knots among the nodes
    out = []
    for k, one in enumerate(laps):
        times = one.phase.ride_values(one.sigma, one.states)["time_s"]
        out += [Split(float(knots[i] + k * lap), float(times[at[i]]), f) for i, f in marks]
    return out
