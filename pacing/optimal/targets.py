"""Plans for a target: the schedule that rides it, and the CP or W' it takes.

A coach asks "what does 4:15 take?". Given an event's statement (a
:data:`pacing.optimal.ocp.StatementBuilder` whose objective is the performance: the finish time of a
race over a distance, minus the distance of a time-limited event), :func:`plan_for_target`
answers with three optimal-control solves beside the optimum itself, each the base
statement with the target as a boundary condition, ``performance <= target``:

- the *target plan*: the rider's own CP and W', keeping the largest W' margin all the
  way: of the plans that reach the target, the one whose lowest W' balance along the ride
  (the margin, :attr:`TargetPlan.margin_j`) is as high as it can be, a max-min stated with
  the margin as a decision variable below every W' balance
  (:func:`pacing.optimal.margin.with_margin`); and with no coasting: after a standing
  start the power never drops below a floor (by default CP, or the required CP where that
  is lower: :func:`default_floor`). The
  W' left at the line is then the margin, not W' won back while easing off;
- the *required CP*: CP a decision variable (a free parameter,
  :attr:`pacing.optimal.ocp.OptimalControlProblem.free_parameters`), minimised with the rider's W';
- the *required W'*: W' free, minimised at the rider's CP.

A target the optimum does not reach is *out of reach*: :class:`TargetOutOfReach` carries
the optimum. A reachable target never needs more than the rider has, so the free CP lies in
``[MIN_CP_W, rider.cp_w]`` and the free W' in ``[MIN_W_PRIME_J, rider.w_prime_j]`` (the
statement's W' bounds, set from the rider's W', then hold).

Each objective is weighed in the base objective's unit (seconds, or metres), by the
optimum's own exchange rate (the envelope theorem: ``dT*/dp = -lam_p``), so the statement's
smoothing penalty weighs in every answer as it does in the optimum.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial
from typing import Any, Literal

import numpy as np

from pacing.model.dynamics import PARAMETER_NAMES
from pacing.optimal.collocation import Collocation
from pacing.optimal.margin import MARGIN, with_margin
from pacing.optimal.ocp import W_SCALE, Constraint, OptimalControlProblem, StatementBuilder
from pacing.optimal.optimizer import IpoptSettings, OptimalPacing, PacingOptimizer
from pacing.problem import Problem, check_problem, check_single_rider, with_value

__all__ = [
    "FLOOR_SHARE",
    "MIN_CP_W",
    "MIN_W_PRIME_J",
    "TargetOutOfReach",
    "TargetPlan",
    "default_floor",
    "plan_for_target",
    "targeted",
]

MIN_CP_W = 50.0
"""Lowest CP a required-CP answer may take [W] (``rider.cp_w``'s own lower limit)."""
MIN_W_PRIME_J = 1000.0
"""Lowest W' a required-W' answer may take [J] (``rider.w_prime_j``'s own lower limit)."""
FLOOR_SHARE = 1.0
"""The target plan's power floor as a share of CP, where the target needs more than that
(:func:`default_floor`): CP itself.

CP is the boundary between the heavy and the severe domain (Poole et al. 2016, "Critical
power: an important fatigue threshold in exercise physiology", Med. Sci. Sports Exerc.
48(11), 2320-2334): below it W' is rebuilt (Skiba et al. 2015), above it spent. A plan that
drops below CP before the line rebuilds W' it does not need (its lowest balance is already
behind it: coasting to the line), or rebuilds W' it spends again later at a higher speed,
which costs more W' for the same time (drag grows with the cube of the speed); the floor
rules out the first and the max-min never wants the second. The max-min plan rides at CP
once its balance is down to the margin (the default 4:15: the last lap and a half at
460 W); a floor near it keeps that stretch well posed (measured on the default 4:15: 32
IPOPT iterations with the floor at CP, 78 at the required CP, 440.5 W, started from the
required-CP ride, and 258 with no floor). A target slower than riding CP after the start
would be beaten, not met, so the default floor is the target's required CP where that is
lower (:func:`default_floor`)."""

BEATEN_BY = (0.01, 1.0)
"""How far a target plan may beat its target before a note says so [s for a time, m for a
distance]: ten times the 1 ms the plan's finish meets its bound to."""

Goal = Literal["margin", "cp", "w_prime"]
"""What a target statement optimises: the lowest W' balance along the ride, the margin
(maximised, with the power floor), or the free CP or W' (minimised)."""
FREE = {"cp": "cp_w", "w_prime": "w_prime_j"}
"""The model parameter each goal frees."""


class TargetOutOfReach(Exception):
    """The target is beyond the optimum: not even the optimal pacing rides it.

    Not a ValueError: the target is a valid question whose answer is "no" (the command
    exits 1, not 2). ``optimum`` is the optimal ride, ``target`` the target asked for.
    """

    def __init__(self, message: str, optimum: OptimalPacing, target: float):
        super().__init__(message)
        self.optimum = optimum
        self.target = target


@dataclass(frozen=True, eq=False)
class TargetPlan:
    """The answers for one target (:func:`plan_for_target`)."""

    kind: Literal["time", "distance"]
    """What the target is: a finish time [s] or a distance [m] (time-limited event)."""
    target: float
    """The target [s or m]."""
    floor_w: float
    """The target plan's power floor [W]: the plan never rides below it after a standing
    start."""
    optimum: OptimalPacing
    """The optimal ride of the base statement (the best the rider can do)."""
    plan: OptimalPacing
    """The target plan: rides the target with the lowest W' balance as high as it can be,
    never below the floor."""
    cp_plan: OptimalPacing
    """The ride at the lowest CP that rides the target with the rider's W'."""
    w_prime_plan: OptimalPacing
    """The ride with the least W' that rides the target at the rider's CP."""

    @property
    def w_prime_left_j(self) -> float:
        """W' balance at the finish of the target plan [J]."""
        return float(self.plan.nodes["w_prime_balance_j"][-1])

    @property
    def margin_j(self) -> float:
        """The target plan's W' margin: its lowest W' balance along the ride [J].

        At the collocation points and knots, where the statement holds every balance above
        the margin: the margin the plan was solved for.
        """
        return float(np.min(self.plan.nodes["w_prime_balance_j"]))

    @property
    def required_cp_w(self) -> float:
        """The lowest CP that rides the target with the rider's W' [W]."""
        return float(self.cp_plan.problem.rider.cp_w)

    @property
    def required_w_prime_j(self) -> float:
        """The least W' that rides the target at the rider's CP [J]."""
        return float(self.w_prime_plan.problem.rider.w_prime_j)

    @property
    def optimum_performance(self) -> float:
        """The optimum's finish time [s] (or distance [m] for a time-limited event)."""
        return _performance(self.kind, self.optimum)

    @property
    def rides(self) -> dict[str, OptimalPacing]:
        """Every solve by answer: ``optimum``, ``plan``, ``required_cp``, ``required_w_prime``."""
        return {
            "optimum": self.optimum,
            "plan": self.plan,
            "required_cp": self.cp_plan,
            "required_w_prime": self.w_prime_plan,
        }

    def notes(self) -> tuple[str, ...]:
        """What to know of the answers, one sentence each.

        A required value on its lower bound: the target does not need even that much; a
        plan that beats the target by more than :data:`BEATEN_BY` (a floor above what the
        target needs, given by the caller): it rides the floor and finishes early.
        """
        found = []
        ahead = _performance(self.kind, self.plan) - self.target
        if (ahead < -BEATEN_BY[0]) if self.kind == "time" else (ahead > BEATEN_BY[1]):
            found.append(
                f"the floor {self.floor_w:.0f} W beats the target: the plan rides it and "
                f"ends at {_performance(self.kind, self.plan):.3f} "
                f"{'s' if self.kind == 'time' else 'm'}; lower the floor for the target's plan"
            )
        if self.required_cp_w <= MIN_CP_W * (1 + 1e-6):
            found.append(f"required CP at its lower bound {MIN_CP_W:g} W: W' alone rides it")
        if self.required_w_prime_j <= MIN_W_PRIME_J * (1 + 1e-6):
            found.append(f"required W' at its lower bound {MIN_W_PRIME_J:g} J: CP alone rides it")
        return tuple(found)

    @property
    def success(self) -> bool:
        """True if every solve converged."""
        return all(ride.success for ride in self.rides.values())

    def to_dict(self) -> dict[str, Any]:
        """The JSON ``"target"`` block: the plan's finish, margin, floor and the two answers.

        ``time_s`` and ``distance_m`` are the target plan's finish; ``optimum_time_s`` /
        ``optimum_distance_m`` the optimum's; ``solve_s`` each solve's wall time [s].
        """
        return {
            "kind": self.kind,
            "target": self.target,
            "time_s": self.plan.finish_time_s,
            "distance_m": self.plan.finish_distance_m,
            "w_prime_left_j": self.w_prime_left_j,
            "w_prime_margin_j": self.margin_j,
            "power_floor_w": self.floor_w,
            "required_cp_w": self.required_cp_w,
            "required_w_prime_j": self.required_w_prime_j,
            "optimum_time_s": self.optimum.finish_time_s,
            "optimum_distance_m": self.optimum.finish_distance_m,
            "success": self.success,
            "notes": list(self.notes()),
            "solve_s": {name: ride.solver.solve_s for name, ride in self.rides.items()},
        }


def _performance(kind: str, ride: OptimalPacing) -> float:
    return ride.timed_s if kind == "time" else ride.finish_distance_m


def _exchange_rates(optimum: OptimalPacing) -> dict[str, float]:
    """|d objective* / d p| of the optimum for CP and W' (envelope theorem, ``-lam_p``).

    A rate that comes out zero (a failed solve) is taken as 1 per unit.
    """
    lam = optimum.raw.get("lam_p")
    rates = {}
    for name in ("cp_w", "w_prime_j"):
        rate = abs(float(lam[PARAMETER_NAMES.index(name)])) if lam is not None else 0.0
        rates[name] = rate if rate > 0 and math.isfinite(rate) else 1.0
    return rates


def _goal_objective(goal: Goal, rates: dict[str, float]):
    """The objective of a target statement, in the base objective's unit."""
    if goal == "margin":
        rate = rates["w_prime_j"] * W_SCALE  # the margin is in kJ
        return lambda ends, q: -rate * q[MARGIN]
    name = FREE[goal]
    return lambda ends, q: rates[name] * q[name]


def targeted(
    base: StatementBuilder,
    limit: float,
    goal: Goal,
    rates: dict[str, float] | None = None,
    floor_w: float | None = None,
) -> StatementBuilder:
    """The statement builder of ``base`` held to ``base's objective <= limit``, for ``goal``.

    Parameters
    ----------
    base : callable
        The event's statement builder; its objective is the performance (finish time [s],
        or minus the distance [m]).
    limit : float
        The bound on the base objective: the target time [s], or minus the target distance.
    goal : {"margin", "cp", "w_prime"}
        What to optimise (:data:`Goal`): ``"margin"`` the lowest W' balance along the ride,
        with the power never below ``floor_w`` after a standing start
        (:func:`pacing.optimal.margin.with_margin`); ``"cp"`` and ``"w_prime"`` free that
        parameter in ``[MIN_CP_W, rider.cp_w]`` or ``[MIN_W_PRIME_J, rider.w_prime_j]``.
    rates : dict, optional
        Units of the base objective per W of CP and per J of W' that weigh the objective
        (default 1).
    floor_w : float, optional
        The power floor of ``"margin"`` [W]; default :func:`default_floor` of the rider.
    """
    rates = rates or {"cp_w": 1.0, "w_prime_j": 1.0}

    def build(problem: Problem, method: Collocation) -> OptimalControlProblem:
        statement = base(problem, method)
        statement = replace(  # its guess misses the target: IPOPT's own start (not measured)
            statement,
            boundary=(*statement.boundary, _target_bound(statement, limit)),
            feasible_guess=False,
        )
        if goal == "margin":
            floor = default_floor(problem) if floor_w is None else floor_w
            return replace(with_margin(statement, floor), objective=_goal_objective(goal, rates))
        own = problem.rider.cp_w if goal == "cp" else problem.rider.w_prime_j
        low = MIN_CP_W if goal == "cp" else MIN_W_PRIME_J
        return replace(
            statement,
            objective=_goal_objective(goal, rates),
            free_parameters={FREE[goal]: (low, own, own)},
        )

    return build


def default_floor(problem: Problem, required_cp_w: float | None = None) -> float:
    """The target plan's default power floor [W]: CP, or the required CP where lower.

    Riding the required CP after the start, with no W' spent, is slower than the target (the
    required-CP plan needs the whole W' besides), so this floor never makes the plan beat a
    slow target; a floor at CP would (a 4:40 for the default rider finished in 4:31.95).
    """
    own = FLOOR_SHARE * problem.rider.cp_w  # CP itself
    return own if required_cp_w is None else min(own, required_cp_w)


def _target_bound(statement: OptimalControlProblem, limit: float) -> Constraint:
    """``performance <= limit``: the time, or minus the distance, within the target.

    The performance is the statement's own (:attr:`OptimalControlProblem.performance`), or
    its objective when it states none (a race's finish time).
    """
    if statement.performance is None:
        return Constraint("target", statement.objective, -math.inf, limit)
    sign = 1.0 if statement.result == "time" else -1.0
    performance = statement.performance
    return Constraint("target", lambda e, q: sign * performance(e, q), -math.inf, limit)


def _event_kind(statement: OptimalControlProblem) -> Literal["time", "distance"]:
    """What a target of the statement's event is: a time, or a distance."""
    return statement.result


def _check_floor(floor_w: object) -> float:
    if isinstance(floor_w, bool) or not isinstance(floor_w, int | float):
        raise ValueError(f"plan_for_target: floor_w must be a number of W, got {floor_w!r}")
    if not 0 <= floor_w < math.inf:
        raise ValueError(f"plan_for_target: floor_w must be >= 0 W and finite, got {floor_w!r}")
    return float(floor_w)


def _check_target(kind_asked: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"plan_for_target: {kind_asked} must be a finite number, got {value!r}")
    if value <= 0:
        raise ValueError(f"plan_for_target: {kind_asked} must be > 0, got {value!r}")
    return float(value)


def plan_for_target(
    problem: Problem,
    time_s: float | None = None,
    distance_m: float | None = None,
    *,
    method: Collocation | None = None,
    statement: StatementBuilder | None = None,
    solver: IpoptSettings | None = None,
    optimizer: PacingOptimizer | None = None,
    floor_w: float | None = None,
) -> TargetPlan:
    """The target plan, the required CP and the required W' for a target.

    Parameters
    ----------
    problem : Problem
        Rider, bike, venue and event.
    time_s : float, optional
        Target finish time [s] of a race over a distance.
    distance_m : float, optional
        Target distance [m] of a time-limited event (the hour). Give exactly one of the two.
    method, statement, solver
        As for :class:`pacing.optimal.optimizer.PacingOptimizer` (``statement`` None: its
        default); the statement's objective is the performance.
    optimizer : PacingOptimizer, optional
        An optimiser already built for ``problem``'s event (its statement is then used),
        to reuse for the optimum.
    floor_w : float, optional
        The target plan's power floor [W], >= 0: the plan never rides below it after a
        standing start's phase; default :func:`default_floor`: CP, or the required CP where
        that is lower (so the required CP is solved first).

    Returns
    -------
    TargetPlan

    Raises
    ------
    TargetOutOfReach
        If the optimum is slower than ``time_s`` (or shorter than ``distance_m``).
    ValueError
        For a target that is not a positive number, both or neither given, or a target of
        the wrong kind for the event (a distance for a race over a distance, say).
    """
    check_problem("plan_for_target", problem)
    check_single_rider("plan_for_target", problem)
    if (time_s is None) == (distance_m is None):
        raise ValueError("plan_for_target: give exactly one of time_s and distance_m")
    asked = "time_s" if time_s is not None else "distance_m"
    value = _check_target(asked, time_s if time_s is not None else distance_m)
    if optimizer is None:
        optimizer = PacingOptimizer(problem, method, statement=statement, solver=solver)
    kind = _event_kind(optimizer.state(problem))
    if (kind == "time") != (asked == "time_s"):
        event = "a race over a distance" if kind == "time" else "a time-limited event"
        wanted = "time_s" if kind == "time" else "distance_m"
        raise ValueError(f"plan_for_target: {asked} is not a target of {event}; give {wanted}")
    optimum = optimizer.solve(problem)
    _check_reach(kind, value, optimum)
    limit = value if kind == "time" else -value
    rates = _exchange_rates(optimum)
    base = _laid_for(problem, optimizer, kind, value)
    floor = None if floor_w is None else _check_floor(floor_w)
    # the required CP first: it sets the default floor. On another mesh than the optimum's
    # (a time-limited event laid for the target) it starts from the statement's own guess,
    # and the other answers from it.
    laid = base is not optimizer
    answers = {"cp": _solve_goal(problem, base, limit, "cp", rates, None if laid else optimum)}
    if floor is None:
        floor = default_floor(problem, float(answers["cp"].problem.rider.cp_w))
    # the margin plan from the required-CP ride, which rides the target already (measured on
    # the default 4:15: 78 iterations against 109 from the optimum); the required W' from the
    # optimum, with its multipliers, on the optimum's mesh
    answers["margin"] = _solve_goal(problem, base, limit, "margin", rates, answers["cp"], floor)
    start = answers["cp"] if laid else optimum
    answers["w_prime"] = _solve_goal(problem, base, limit, "w_prime", rates, start)
    return TargetPlan(
        kind=kind,
        target=value,
        floor_w=floor,
        optimum=optimum,
        plan=answers["margin"],
        cp_plan=answers["cp"],
        w_prime_plan=answers["w_prime"],
    )


def _laid_for(
    problem: Problem, optimizer: PacingOptimizer, kind: str, value: float
) -> PacingOptimizer:
    """The optimiser whose statement the answers extend.

    A time-limited statement lays its mesh for the distance it expects at the gun; one that
    takes ``reach_m`` (:func:`pacing.optimal.events.time_limited`) is laid for the target instead,
    so that the answers may ride less far than the optimum.
    """
    builder: Callable[..., OptimalControlProblem] = optimizer.builder
    if kind != "distance" or "reach_m" not in inspect.signature(builder).parameters:
        return optimizer
    laid = partial(builder, reach_m=value)
    return PacingOptimizer(
        problem, optimizer.method, statement=laid, solver=optimizer.settings, track=optimizer.track
    )


def _check_reach(kind: str, value: float, optimum: OptimalPacing) -> None:
    """Raise :class:`TargetOutOfReach` if the (converged) optimum does not reach ``value``."""
    from pacing.ride import clock

    if not optimum.success:
        return  # the answers will say the solve failed
    best = _performance(kind, optimum)
    if kind == "time" and value < best:
        raise TargetOutOfReach(
            f"target {clock(value)} ({value:.3f} s) is out of reach: the optimum finishes "
            f"in {clock(best)} ({best:.3f} s)",
            optimum,
            value,
        )
    if kind == "distance" and value > best:
        raise TargetOutOfReach(
            f"target {value:.1f} m is out of reach: the optimum covers {best:.1f} m",
            optimum,
            value,
        )


def _solve_goal(
    problem: Problem,
    base: PacingOptimizer,
    limit: float,
    goal: Goal,
    rates: dict[str, float],
    start: OptimalPacing | None,
    floor_w: float | None = None,
) -> OptimalPacing:
    """One answer: the target statement for ``goal`` solved from ``start``'s trajectory.

    ``start`` is the optimum, or the required-CP ride (the margin plan; on a mesh laid for
    the target, the required W'), or None: the statement's own guess. ``floor_w`` is the
    margin plan's floor (None: the rider's CP). A free parameter's value is put back into
    the result's problem, so the ride reports (and replays with) the CP or W' it was solved
    for.
    """
    statement: Callable = targeted(base.builder, limit, goal, rates, floor_w)
    optimizer = PacingOptimizer(
        problem, base.method, statement=statement, solver=base.settings, track=base.track
    )
    # From the optimum's trajectory; with its multipliers for a required CP or W' (measured
    # 14-100 iterations against 23-317 without), without them for the margin plan: its path
    # rows interleave two more per collocation point, so the optimum's multipliers would not
    # line up (measured 32 iterations on the default 4:15 from the trajectory alone).
    ride = optimizer.solve(start=start, warm_start=goal != "margin")
    if goal in FREE:
        name = FREE[goal]
        found = float(ride.raw["parameters"][PARAMETER_NAMES.index(name)])
        lower, upper, _ = optimizer.statement.free_parameters[name]
        found = min(max(found, lower), upper)  # IPOPT may stop a hair outside its bounds
        ride = replace(ride, problem=with_value(problem, f"rider.{name}", found))
    return ride
