"""The plans near a plan, and the regular plans a search starts from.

A :class:`pacing.problem.TurnPlan` is an order, the turns' lengths in segments and a pull-off.
The moves here change one of them a little: a change moved by a segment
(:func:`change_moves`), a segment given from one turn to another (:func:`transfer_moves`),
a turn split in two or two turns merged (:func:`end_moves`, :func:`split_merge_moves`),
the pull-off moved (:func:`pull_off_moves`) and one rider's regular turn length changed
(:func:`shape_moves`). The regular plans are :func:`periodic_plan`'s.
"""

from __future__ import annotations

import itertools

from pacing.problem import Problem, TurnPlan
from pacing.team.segments import _team_of

__all__ = [
    "LONGEST_TURN",
    "change_moves",
    "combined",
    "end_moves",
    "periodic_plan",
    "plan_shape",
    "pull_off_moves",
    "shape_moves",
    "split_merge_moves",
    "transfer_moves",
]

LONGEST_TURN = 6
"""Longest turn of a regular plan [segments]: three laps on a 250 m track, the longest of
the 1-to-3-lap turns the search starts from (the built-in squad's best plan has turns of
1.5 to 3 laps, docs/TEAM.md)."""


NEAR_TURNS = 4
"""Most turns between a split and a merge of :func:`split_merge_moves`: a rotation of four."""


def change_moves(plan: TurnPlan) -> list[tuple[int, int, TurnPlan]]:
    """Every plan with one change moved by one segment: ``(change, step, plan)``."""
    out = []
    for j in range(len(plan.turns) - 1):
        for step in (-1, 1):  # -1: turn j gives its last segment to j + 1; 1: takes one
            moved = _given(plan, j if step < 0 else j + 1, j + 1 if step < 0 else j)
            if moved is not None:
                out.append((j, step, moved))
    return out


def _given(plan: TurnPlan, giver: int, taker: int) -> TurnPlan | None:
    """``plan`` with turn ``giver``'s segment given to turn ``taker``; None if it has one."""
    if plan.turns[giver] == 1:
        return None
    turns = list(plan.turns)
    turns[giver] -= 1
    turns[taker] += 1
    return TurnPlan(plan.order, tuple(turns), plan.pull_off)


def transfer_moves(plan: TurnPlan) -> list[TurnPlan]:
    """Every plan with one segment given from one turn to another.

    The changes between the two turns move by one segment each; between neighbouring turns
    that is one change moved (:func:`change_moves`). A long turn can so move along the race
    without its neighbours changing.
    """
    pairs = itertools.permutations(range(len(plan.turns)), 2)
    return [q for q in (_given(plan, g, t) for g, t in pairs) if q is not None]


def combined(plan: TurnPlan, chosen: dict[int, int]) -> TurnPlan | None:
    """``plan`` with every change ``j`` moved by ``chosen[j]``; None if a turn vanishes."""
    turns = list(plan.turns)
    for j, step in chosen.items():
        turns[j] += step
        turns[j + 1] -= step
    if min(turns) < 1:
        return None
    return TurnPlan(plan.order, tuple(turns), plan.pull_off)


def _split(plan: TurnPlan, k: int, first: int) -> TurnPlan:
    """``plan`` with turn ``k`` split into ``first`` segments and the rest (the next rider's).

    A pull-off at or before turn ``k`` stays where it was; a later one moves with its turn.
    """
    turns = (*plan.turns[:k], first, plan.turns[k] - first, *plan.turns[k + 1 :])
    off = plan.pull_off
    return TurnPlan(plan.order, turns, off if off is None or off <= k else off + 1)


def _merged(plan: TurnPlan, k: int) -> TurnPlan | None:
    """``plan`` with turns ``k`` and ``k + 1`` one turn of ``k``'s leader; None if invalid.

    A pull-off after turn ``k + 1`` moves with its turn, one after turn ``k`` is then after
    the merged turn.
    """
    turns = (*plan.turns[:k], plan.turns[k] + plan.turns[k + 1], *plan.turns[k + 2 :])
    off = plan.pull_off
    if off is not None and off > k:
        off -= 1
    if off is not None and off >= len(turns) - 1:
        return None
    return TurnPlan(plan.order, turns, off)


def end_moves(plan: TurnPlan) -> list[TurnPlan]:
    """The last turn split in two, and the last two merged.

    A split or a merge changes who leads every later turn, so alone they are made at the
    end of the race.
    """
    n = len(plan.turns)
    out = [_split(plan, n - 1, a) for a in range(1, plan.turns[-1])]
    return out + [q for q in [_merged(plan, n - 2)] if q is not None and n > 1]


def split_merge_moves(plan: TurnPlan) -> list[TurnPlan]:
    """A turn split in two and two turns merged within a rotation (:data:`NEAR_TURNS`).

    Only the leaders of the turns between the two change.
    """
    out = []
    for k in range(len(plan.turns) - 1):
        once = _merged(plan, k)
        if once is None:
            continue
        for j in range(len(once.turns)):
            if 1 < abs(j - k) <= NEAR_TURNS:  # the merged turn's neighbours: a transfer
                out += [_split(once, j, a) for a in range(1, once.turns[j])]
    return out


def pull_off_moves(plan: TurnPlan, may_pull_off: bool) -> list[TurnPlan]:
    """The pull-off after every other turn, and none (or none, if ``may_pull_off`` is False)."""
    out = [TurnPlan(plan.order, plan.turns, None)] if plan.pull_off is not None else []
    if may_pull_off:
        out += [TurnPlan(plan.order, plan.turns, k) for k in range(len(plan.turns) - 1)
                if k != plan.pull_off]  # fmt: skip
    return out


def periodic_plan(
    order: tuple[int, ...],
    first: int,
    lengths: tuple[int, ...],
    segments: int,
    pull_off: tuple[int, int] | None = None,
) -> TurnPlan:
    """The regular plan of a squad: each rider's turns of one length.

    Rider ``i`` leads ``lengths[i]`` segments a turn, the starter ``first`` in the first
    turn; the last turn ends at the finish (``segments`` in all). ``pull_off = (rider, at)``:
    that rider pulls off at the end of their turn that ends nearest ``at`` segments from the
    start (nobody if that turn would end the race).
    """
    if first < 1 or len(lengths) != len(order) or min(lengths) < 1:
        raise ValueError(
            f"a regular plan needs a first turn and one length per rider of at least one "
            f"segment, got first {first!r} and lengths {lengths!r} for {len(order)} riders"
        )
    turns: list[int] = []
    line, off = list(order), None
    while sum(turns) < segments:
        leader = line[0]
        turns.append(min(first if not turns else lengths[leader], segments - sum(turns)))
        end = sum(turns)
        if off is None and pull_off is not None and leader == pull_off[0] and end < segments:
            later = end + sum(lengths[r] for r in line)  # the end of their next turn
            if later >= segments or abs(end - pull_off[1]) <= abs(later - pull_off[1]):
                off = len(turns) - 1
                line.pop(0)
                continue
        line.append(line.pop(0))
    return TurnPlan(tuple(order), tuple(turns), off)


def plan_shape(plan: TurnPlan) -> tuple[int, tuple[int, ...]]:
    """``(first, lengths)`` of the regular plan nearest ``plan``.

    Its first turn, and each rider's commonest length of the turns between the first and the
    last (2 segments, a lap, for a rider with none).
    """
    leaders, riders = plan.leaders(), len(plan.order)
    lengths = []
    for rider in range(riders):
        own = [t for k, (t, r) in enumerate(zip(plan.turns, leaders, strict=True))
               if r == rider and 0 < k < len(plan.turns) - 1]  # fmt: skip
        lengths.append(max(set(own), key=own.count) if own else 2)
    return plan.turns[0], tuple(lengths)


def shape_moves(plan: TurnPlan, segments: int) -> list[TurnPlan]:
    """The regular plans one segment from ``plan``'s shape.

    In the first turn or one rider's length; the same rider pulls off nearest the same
    distance.
    """
    first, lengths = plan_shape(plan)
    at = None
    if plan.pull_off is not None:
        at = (plan.leaders()[plan.pull_off], sum(plan.turns[: plan.pull_off + 1]))
    out = []
    for step in (-1, 1):
        if 1 <= first + step <= LONGEST_TURN + 1:
            out.append(periodic_plan(plan.order, first + step, lengths, segments, at))
        for i in range(len(lengths)):
            if 1 <= lengths[i] + step <= LONGEST_TURN:
                moved = (*lengths[:i], lengths[i] + step, *lengths[i + 1 :])
                out.append(periodic_plan(plan.order, first, moved, segments, at))
    return [q for q in out if q.pull_off is not None or plan.pull_off is None]


def _distinct_orders(problem: Problem, order: tuple[int, ...]) -> list[tuple[int, ...]]:
    """``order`` and every other order of the riders that is another race.

    Orders that only swap riders of the same values (four copies of one rider, say) are the
    same race, and are left out. Listed by position from ``order``, so a permuted squad's
    list holds the same riders in the same places.
    """
    riders = _team_of(problem).riders
    same = [next(j for j, o in enumerate(riders) if (o.rider, o.bike) == (r.rider, r.bike))
            for r in riders]  # fmt: skip
    seen, out = set(), []
    for places in itertools.permutations(range(len(order))):
        moved = tuple(order[k] for k in places)
        key = tuple(same[i] for i in moved)
        if key not in seen:
            seen.add(key)
            out.append(moved)
    return out
