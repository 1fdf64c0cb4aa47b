"""The optimal-control statement of an event, apart from any transcription.

An :class:`OptimalControlProblem` says *what* is optimised: its phases (:class:`Phase`), each
in time or in distance, with states and a control and their bounds, the dynamics (from the
one :func:`~pacing.model.dynamics.build_model`), path constraints, the conditions at and
between the phases' ends (:class:`Constraint` on :class:`PhaseEnds`), the objective and an
initial guess. It knows nothing of collocation:
:class:`pacing.optimal.transcription.Transcription` turns any such statement into an NLP, and
:mod:`pacing.optimal.optimizer` solves it.

A statement builder (:data:`StatementBuilder`) is a callable
``(problem, method) -> OptimalControlProblem``; ``method`` is the discretisation it will be
transcribed with (a :class:`pacing.optimal.collocation.Collocation`), from which a statement
may take what it ties to the mesh (its smoothing weight; a long time phase its interval
count). :func:`pacing.optimal.rider.pursuit` states a pursuit this way;
:mod:`pacing.optimal.events` and :mod:`pacing.team.statement` state the other events from
the same pieces.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import casadi as ca
import numpy as np

from pacing.model.dynamics import PARAMETER_NAMES, parameter_vector
from pacing.optimal.collocation import Collocation
from pacing.problem import Problem

__all__ = [
    "W_SCALE",
    "Constraint",
    "OptimalControlProblem",
    "Phase",
    "PhaseEnds",
    "RepeatedLap",
    "StatementBuilder",
]

W_SCALE = 1000.0
"""W' balance is carried in kJ inside the NLP, so all states are of order 1-100."""


@dataclass(frozen=True)
class PhaseEnds:
    """What the boundary conditions and the objective see of one phase.

    In a transcription these are symbols (CasADi expressions); ``start`` and ``end`` are the
    phase's independent variable (time [s] or distance [m]) at its ends.
    """

    x0: Any
    """States at the phase's start."""
    xf: Any
    """States at the phase's end."""
    start: Any
    """Independent variable at the start."""
    end: Any
    """Independent variable at the end (a decision variable when the end is free)."""


Ends = Mapping[str, PhaseEnds]
"""Phase name -> :class:`PhaseEnds`."""
Parameters = Mapping[str, Any]
"""Model parameter name (:data:`pacing.model.dynamics.PARAMETER_NAMES`) -> value or symbol."""


@dataclass(frozen=True)
class Constraint:
    """A boundary or linkage condition ``lower <= expression(ends, p) <= upper``."""

    name: str
    expression: Callable[[Ends, Parameters], Any]
    """The constrained quantity, built from the phases' ends and the parameters."""
    lower: float = 0.0
    upper: float = 0.0


@dataclass(frozen=True, kw_only=True)
class Phase:
    """One phase of an event: where it runs, what it carries and how it may move.

    The states ``x`` obey ``dx/dsigma = rate(x, u, track, p)``, where ``sigma`` is time
    (``domain="time"``) or race distance on the wheel path (``domain="distance"``) and
    ``track = [curvature, banking]`` at the race distance: the independent variable in
    distance, the state ``distance_state`` in time.
    """

    name: str
    domain: Literal["time", "distance"]
    states: tuple[str, ...]
    """State names with their units (``"speed_mps"``, ``"w_prime_balance_kj"``)."""
    control: str
    rate: ca.Function
    """``(x, u, track, p) -> (dx/dsigma, path)``; ``path`` is held within the path bounds."""
    path_lower: tuple[float, ...]
    path_upper: tuple[float, ...]
    state_lower: tuple[float, ...]
    state_upper: tuple[float, ...]
    control_lower: float
    control_upper: float
    start: float
    """Independent variable at the start [s or m]."""
    end: float | None
    """Independent variable at the end [s or m]; None for a free end within ``end_bounds``.
    A distance-domain phase has a fixed end (its mesh follows the track)."""
    end_bounds: tuple[float, float] = (-math.inf, math.inf)
    end_guess: float | None = None
    """Initial guess of a free end."""
    time_state: int | None = None
    """Index of the time state; None: time is the independent variable."""
    distance_state: int | None = None
    """Index of the distance state; None: distance is the independent variable."""
    speed_state: int = 1
    w_prime_state: int = 2
    """Index of the W' balance state (in kJ, :data:`W_SCALE`)."""
    smoothing: float = 0.0
    """Weight ``eps`` of the penalty ``eps * integral (du/dsigma)^2 dsigma`` [s per unit^2]."""
    grading: float = 1.0
    """Ratio of the last to the first interval of a time-domain phase (finer where the
    solution changes fastest, at the start)."""
    intervals: int | None = None
    """Collocation intervals of a time-domain phase; None: the method's default
    (``Collocation.time_intervals``). A distance-domain phase's mesh follows the track
    (``Collocation.intervals``), so it has none of its own."""
    guess: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
    """``sigma -> (states (n_x, k), control (k,))``: the initial guess at any points; for a
    free end it is called with points over ``[start, end_guess]``."""
    mesh_span: tuple[float, float] | None = None
    """Distances [m] over which a distance phase's mesh shares out the method's intervals:
    the whole race when the phase is a part of it (:mod:`pacing.optimal.envelope`), so that
    each part is as fine as the whole; None: the phase's own start and end."""

    def __post_init__(self):
        if self.domain == "distance" and self.end is None:
            raise ValueError(f"phase {self.name!r}: a distance-domain phase needs a fixed end")
        if (self.domain == "time") == (self.distance_state is None):
            raise ValueError(
                f"phase {self.name!r}: a time-domain phase carries the distance as a state, "
                "a distance-domain phase does not"
            )
        n = self.intervals
        if n is not None and (
            self.domain != "time" or not isinstance(n, int) or isinstance(n, bool) or n < 1
        ):
            raise ValueError(
                f"phase {self.name!r}: intervals must be None or, in a time-domain phase, an "
                f"integer >= 1, got {n!r}"
            )

    def ride_values(self, sigma: np.ndarray, x: np.ndarray) -> dict[str, np.ndarray]:
        """Time [s], distance [m], speed [m/s] and W' balance [J] at points of the phase."""
        time_s = sigma if self.time_state is None else x[self.time_state]
        dist = sigma if self.distance_state is None else x[self.distance_state]
        return {
            "time_s": np.asarray(time_s, dtype=float),
            "distance_m": np.asarray(dist, dtype=float),
            "speed_com_mps": x[self.speed_state],
            "w_prime_balance_j": x[self.w_prime_state] * W_SCALE,
        }


@dataclass(frozen=True)
class RepeatedLap:
    """A phase of one lap that stands for ``laps`` laps from race distance ``first_m``.

    The phase itself runs over the block's first lap (``first_m`` to ``first_m`` plus a
    lap: the track is the same every lap); its states are the block's middle lap's, the
    lap ``(laps - 1)/2`` laps after the first.
    """

    phase: str
    laps: int
    first_m: float

    @property
    def centre(self) -> float:
        """Laps from the block's first lap to the lap the phase states [-]."""
        return (self.laps - 1) / 2


@dataclass(frozen=True, kw_only=True)
class OptimalControlProblem:
    """An event as an optimal-control problem: phases in ride order, conditions, objective."""

    problem: Problem
    """The race the statement was made for (its velodrome lays a distance phase's mesh)."""
    phases: tuple[Phase, ...]
    boundary: tuple[Constraint, ...]
    objective: Callable[[Ends, Parameters], Any]
    """Mayer term (the finish time, say); the phases' smoothing penalties are added to it."""
    track: ca.Function
    """``(s, p) -> [curvature, banking]`` at race distance ``s``."""
    splits_phase: str
    """The phase whose half-lap splits are reported: at its knots for a distance-domain phase
    (its mesh has one on every half-lap mark), else interpolated along its trajectory."""
    start_phase_m: float = 0.0
    """Length of a standing start's time-domain phase [m]; 0 without one."""
    timed_from_m: float = 0.0
    """Race distance where the timing starts [m]: 0, or the end of a flying start's run-up."""
    result: Literal["time", "distance"] = "time"
    """What the event's result is: a time (a race over a distance) or a distance (a
    time-limited event)."""
    feasible_guess: bool = False
    """Whether the initial guess is a ride that obeys the dynamics and every limit (a long
    event's rolled-out ride): a cold solve then starts near it
    (:data:`pacing.optimal.warm.FEASIBLE_GUESS_OPTIONS`)."""
    performance: Callable[[Ends, Parameters], Any] | None = None
    """The event's result as an expression of the ends: the timed time [s] or the distance
    at the gun [m]; None when it is the objective itself (a race's finish time). A target
    (:mod:`pacing.optimal.targets`) holds it to the target."""
    free_parameters: Mapping[str, tuple[float, float, float]] = field(default_factory=dict)
    """Model parameters (:data:`pacing.model.dynamics.PARAMETER_NAMES`) that are decision variables,
    ``name -> (lower, upper, guess)`` in the parameter's unit: the transcription puts them in
    place of the problem's values everywhere (dynamics, bounds, boundary conditions and
    objective see the variable), so a statement can ask for the CP or W' that a target
    needs (:mod:`pacing.optimal.targets`). State bounds computed from the problem's value must hold
    over the whole range (state a W' range with the problem's ``w_prime_j`` at its top)."""

    parameter_names: tuple[str, ...] = PARAMETER_NAMES
    """Names of the statement's parameter vector ``p``: the model's
    (:data:`pacing.model.dynamics.PARAMETER_NAMES`), or a statement's own that starts with them (the
    problem's, whose track geometry lays the distance mesh) and goes on with its own (a team
    pursuit's riders and plan, :mod:`pacing.team.statement`)."""
    parameter_values: tuple[float, ...] | None = None
    """Values of a statement's own parameter vector, by :attr:`parameter_names`; None for
    the model's, from :attr:`problem`."""
    smoothed_joins: tuple[tuple[str, str, float], ...] = ()
    """Where the smoothing penalty runs on across a join of two distance phases ``(a, b,
    eps)``: ``eps (u_b - u_a)^2 / gap`` between ``a``'s last collocation point and ``b``'s
    first, as within a phase (``a`` may be ``b``: a lap that stands for many, joined to
    itself; ``eps`` then counts its joins)."""
    repeated: tuple[RepeatedLap, ...] = ()
    """Phases of one lap that each stand for a block of laps (a long race's middle,
    :func:`pacing.optimal.envelope.enveloped`); the ride reads them lap by lap
    (:func:`pacing.optimal.envelope.unrolled`)."""

    def __post_init__(self):
        names, n = self.parameter_names, len(PARAMETER_NAMES)
        if tuple(names[:n]) != PARAMETER_NAMES or len(set(names)) != len(names):
            raise ValueError(
                "parameter_names must start with pacing.model.dynamics.PARAMETER_NAMES and name "
                "each "
                "parameter once"
            )
        if (self.parameter_values is None) != (len(names) == n) or (
            self.parameter_values is not None and len(self.parameter_values) != len(names)
        ):
            raise ValueError(
                f"parameter_values must give the {len(names)} values of parameter_names "
                "(None for the model's own)"
            )
        for name, bounds in self.free_parameters.items():
            if name not in names:
                raise ValueError(
                    f"free parameter {name!r} is not a model parameter (known: {', '.join(names)})"
                )
            lower, upper, guess = bounds
            if not lower <= guess <= upper:
                raise ValueError(
                    f"free parameter {name!r}: the guess {guess!r} must lie in "
                    f"[{lower!r}, {upper!r}]"
                )

    @property
    def parameters(self) -> np.ndarray:
        """The parameter vector: :attr:`problem`'s model parameters, or the statement's own."""
        if self.parameter_values is not None:
            return np.array(self.parameter_values, dtype=float)
        return parameter_vector(self.problem.parameters())

    def phase(self, name: str) -> Phase:
        """The phase called ``name``."""
        return next(p for p in self.phases if p.name == name)


StatementBuilder = Callable[[Problem, Collocation], OptimalControlProblem]
"""``(problem, method) -> OptimalControlProblem``: how an optimiser states its event
(:func:`pacing.optimal.rider.pursuit`, or a :func:`functools.partial` of it with its options)."""
