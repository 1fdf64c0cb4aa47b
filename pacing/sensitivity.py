"""Sensitivities of the finish time: seconds per equipment, rider and venue change.

Two questions, two methods, one model (:func:`pacing.model.dynamics.build_model`):

simulation (:func:`simulation_sensitivities`)
    The same power profile is ridden again with one number changed: what is the change worth
    if the rider rides the same watts at the same times? The gradient is taken by
    algorithmic differentiation (CasADi, reverse mode) through the RK4 rollout of
    :mod:`pacing.simulation` and through its finish crossing. The crossing is the root of the
    cubic Hermite interpolant ``H(tau)`` of distance in the last step, so by the implicit
    function theorem ``dT/dp = -(dH/dp) / (dH/dt)`` there, with ``dH/dp`` collecting the
    step's end distances and end wheel speeds (the Hermite slopes), each a function of ``p``
    through every earlier step. With 22 parameters and one scalar, reverse mode (one backward
    sweep, a vector-Jacobian product per step) is the cheaper choice: after common-
    subexpression elimination a step is 579 CasADi instructions, its vector-Jacobian product
    1,685, and a step that carries the 2 x 22 sensitivity ``S' = (dF/dx) S + dF/dp``
    forward 3,881. The forward pass reverse mode needs is the simulation itself, which is
    run anyway for the finish time and warnings, and whose states (2 x 25,000 numbers for a
    pursuit) are reused; the gradient then costs about 1.2 simulations (benchmarks/).
optimum (:func:`optimum_sensitivities`)
    The rider re-paces optimally for the change: what is the change worth then? By the
    envelope theorem the derivative of the optimal objective is the partial derivative of the
    Lagrangian with respect to the parameter at the solution, which CasADi's ``nlpsol``
    returns with the solution as ``lam_p``; its sign convention is ``lam_p = -dL/dp`` (the
    multiplier of the constraint ``p = p0``), so ``dT*/dp = -lam_p`` (checked against
    re-optimisation in the tests). The geometry enters the NLP through the knot positions,
    which are expressions of ``p``, so the bend radius, transition length and bankings are
    covered too. The objective is the finish time plus the small smoothing penalty of
    :attr:`pacing.optimal.optimizer.Collocation.smoothing` (a few ms); its dependence on ``p`` is
    part of the envelope derivative. It matters only for the geometry, whose effects are a
    few ms per step anyway (``benchmarks/README.md``).

Each gradient is also given per realistic step, the change a user can make, with its source
(a helmet's 0.01 m^2 of CdA, a tyre's 0.0005 of mu_R, a lubricant's 0.01 of chain-drive
efficiency, 5 W of CP from training, 1 degC, 10 hPa, ...: :data:`pacing.steps.QUANTITIES`),
and with a sentence saying which way a user would move it; the numbers a race cannot change
(the venue's track, model constants, the rider's body) are reported apart, unranked.

When the problem has no measured air pressure the pressure comes from the altitude (by the
standard atmosphere, or eq. 14 with ``environment.pressure_model = "lukes-2012-eq14"``), and
the report gives the venue altitude instead of the pressure, by the chain rule through
:func:`pacing.model.atmosphere.pressure_at_altitude`. When the rider has no CdA (eq. 15's
frontal area from height and mass), the rider-mass row includes the frontal area's growth
with mass, through :func:`pacing.model.physics.frontal_area`. Both derivatives are CasADi's, of
those functions themselves.
"""

from __future__ import annotations

import time
import warnings

import casadi as ca
import numpy as np

from pacing._arguments import check_type
from pacing.changes import Method, SensitivityReport, rows_from_gradient
from pacing.integrate import (
    CHUNK_S,
    RECORD_NAMES,
    compiled_or_vm,
    crossing_function,
    function_tag,
    hermite_crossing,
    record_function,
    roll_out,
    step_function,
)
from pacing.model.dynamics import PARAMETER_NAMES, parameter_vector
from pacing.optimal.events import statement_for
from pacing.optimal.ocp import PhaseEnds
from pacing.optimal.optimizer import Collocation, PacingOptimizer
from pacing.optimal.optimum import OptimalPacing
from pacing.postprocess import ride_limits
from pacing.problem import Problem, check_problem, check_single_rider
from pacing.profile import PowerProfile, power_source
from pacing.ride import UnfinishedRide
from pacing.simulation import LEAN_NEWTON_ITERATIONS as SIMULATOR_LEAN
from pacing.simulation import simulate
from pacing.team.result import TeamPacing
from pacing.team.sensitivity import team_sensitivity_report

__all__ = [
    "GRADIENT_DT_S",
    "SensitivityReport",
    "optimum_report",
    "optimum_sensitivities",
    "simulation_sensitivities",
]


GRADIENT_DT_S = 0.01
"""RK4 step of the simulation that is differentiated [s]. Finer than the simulator's default
(0.05 s, which is accurate to microseconds for the finish time itself): the discrete finish
time has small kinks where a step crosses a region boundary, and at 0.05 s they put the
geometry gradients 2 % off central finite differences, at 0.01 s 0.3 %."""


# --------------------------------------------------------------------------------------------
# Through the simulation


_SWEEPS: dict[tuple[float, int], list] = {}


def _adjoint_functions(dt: float, steps: int) -> tuple[ca.Function, ca.Function]:
    """One adjoint step, and a backward sweep over ``steps`` steps.

    The step ``x_next = F(x, power, p)`` of :func:`pacing.simulation.step_function` has the
    adjoint ``lam -> (dF/dx)^T lam`` and accumulates ``grad += (dF/dp)^T lam``. The sweep
    takes its steps' states and powers in backward order; ``live = 0`` pads a short chunk
    (the adjoint passes through unchanged).

    The sweep runs in the CasADi VM on its first use in a process (about 150 ms for a
    pursuit, less than compiling it) and is JIT-compiled with gcc for the second (0.4 s
    once, then about 35 ms a pursuit); without a working compiler it stays in the VM.
    """
    key = (dt, steps)
    if key in _SWEEPS:
        cached = _SWEEPS[key]
        if not cached[2]:
            cached[1], cached[2] = _compiled(cached[1], dt, steps), True
        return cached[0], cached[1]
    n = len(PARAMETER_NAMES)
    x, power, p = ca.SX.sym("x", 2), ca.SX.sym("power", 3), ca.SX.sym("p", n)
    lam, grad, live = ca.SX.sym("lam", 2), ca.SX.sym("grad", n), ca.SX.sym("live")
    x_next = step_function(dt, lean_iterations=SIMULATOR_LEAN)(x, power, p)[0]
    vjp = ca.jtimes(x_next, ca.vertcat(x, p), lam, True)
    one = ca.Function(
        "adjoint_step", [lam, grad, x, power, p], [vjp[:2], grad + vjp[2:]], {"cse": True}
    )
    masked = ca.Function(
        "adjoint_step_masked",
        [lam, grad, x, power, live, p],
        [live * vjp[:2] + (1 - live) * lam, grad + live * vjp[2:]],
        {"cse": True},
    )
    accumulate = masked.mapaccum("adjoint_accumulate", steps, [0, 1], [0, 1])
    lam0, grad0 = ca.MX.sym("lam", 2), ca.MX.sym("grad", n)
    xs, ps = ca.MX.sym("x", 2, steps), ca.MX.sym("power", 3, steps)
    lives, pp = ca.MX.sym("live", 1, steps), ca.MX.sym("p", n)
    lam_out, grad_out = accumulate(lam0, grad0, xs, ps, lives, pp)
    sweep = ca.Function(
        "adjoint_sweep_vm",
        [lam0, grad0, xs, ps, lives, pp],
        [lam_out[:, -1], grad_out[:, -1]],
        ["lam", "grad", "x", "power", "live", "p"],
        ["lam_out", "grad_out"],
    )
    _SWEEPS[key] = [one, sweep, False]
    return one, sweep


def _compiled(sweep: ca.Function, dt: float, steps: int) -> ca.Function:
    """``sweep`` compiled (:func:`pacing.integrate.compiled_or_vm`), or itself if it cannot be."""
    args = [ca.MX.sym(sweep.name_in(i), sweep.sparsity_in(i)) for i in range(sweep.n_in())]
    named = ca.Function(
        f"adjoint_sweep_{function_tag(dt, steps)}",
        args,
        sweep(*args),
        sweep.name_in(),
        sweep.name_out(),
    )
    return compiled_or_vm(named)[0]


def _states_of(result, dt: float) -> np.ndarray | None:
    """States ``[s, v]`` at the steps ``t_0 .. t_k`` of a finished simulation, or None.

    :attr:`pacing.simulation.SimulationResult.series` holds every step and then the finish
    sample, which lies in step ``k``; None if the series is not laid out like that.
    """
    series = result.series
    t = np.asarray(series["time_s"], dtype=float)
    n = t.size - 1
    if n < 1 or not np.allclose(t[:-1], dt * np.arange(n), rtol=0.0, atol=1e-9 * dt):
        return None
    return np.vstack([series["distance_m"][:-1], series["speed_com_mps"][:-1]])


def _rollout_states(problem: Problem, power_at, dt: float, pv: np.ndarray) -> np.ndarray:
    """States ``[s, v]`` at every step until the finish (or the gun), as simulate rolls out."""
    distance, stop = ride_limits(problem)
    x0 = [0.0, problem.event.start_speed_mps]
    grid, _ = roll_out(
        x0, power_at, pv, dt, distance_m=distance, stop_s=stop, lean_iterations=SIMULATOR_LEAN
    )
    if grid.s[-1] < distance:  # a time-limited event's roll-out always reaches the gun
        raise UnfinishedRide(grid.s[-1], distance, "no finish time to differentiate")
    return np.vstack([grid.s, grid.v])


def _end_step(problem: Problem, states: np.ndarray, dt: float) -> tuple[int, float | None]:
    """The step ``k`` the finish (or the gun) falls in, and for the gun its fraction ``tau``.

    A finish is crossed in step ``k`` (``s_k < D <= s_k+1``); the gun at ``T`` in the step
    simulate puts it in (``t_k < T <= t_k+1``), at ``tau = T / dt - k``.
    """
    gun = problem.event.duration_s
    if gun is not None:
        k = max(int(np.searchsorted(dt * np.arange(states.shape[1] + 1), gun, "left")) - 1, 0)
        return k, gun / dt - k
    distance = problem.event.require_distance("simulation_sensitivities")
    k = int(np.searchsorted(states[0], distance, side="left")) - 1  # s_k < D <= s_k+1
    if k < 0:
        raise ValueError("the ride starts beyond the finish")
    return k, None


def _simulation_gradient(
    problem: Problem, power_at, dt: float, states: np.ndarray | None = None
) -> tuple[float, np.ndarray]:
    """The result and its gradient over the model parameters, by reverse-mode AD.

    The finish time [s] of a race over a distance, or the distance at the gun [m] of a
    time-limited event (the Hermite interpolant at the gun's place in its step, as simulate
    places it). ``states`` are ``[s, v]`` at the steps from the start to (at least) the step
    in which the end falls (:func:`_states_of`); None rolls the ride out again.
    """
    pv = parameter_vector(problem.parameters())
    if states is None:
        states = _rollout_states(problem, power_at, dt, pv)
    k, gun_tau = _end_step(problem, states, dt)
    t = dt * np.arange(k + 1)
    power = np.vstack([power_at(t), power_at(t + dt / 2), power_at(t + dt)])  # steps 0 .. k
    xk = states[:, k]
    xk1 = (
        states[:, k + 1]
        if states.shape[1] > k + 1
        else step_function(dt, lean_iterations=SIMULATOR_LEAN)(xk, power[:, k], pv)[0]
        .full()
        .ravel()
    )
    pk, pk1 = float(power_at(k * dt)), float(power_at((k + 1) * dt))
    if gun_tau is None:  # the crossing where simulate places it, then its derivatives there
        distance = problem.event.require_distance("simulation_sensitivities")
        if not xk[0] < distance <= xk1[0]:
            raise ValueError(f"the states given do not cross {distance:g} m in step {k}")
        wheel = RECORD_NAMES.index("v_wheel_mps")
        record = record_function(SIMULATOR_LEAN)
        mk, mk1 = (float(record(x, pw, pv)[wheel]) for x, pw in ((xk, pk), (xk1, pk1)))
        tau = float(hermite_crossing(distance, dt, xk[0], xk1[0], mk, mk1))
    else:
        tau = gun_tau
    h, slope, dh_xk, dh_xk1, dh_p = (
        np.asarray(v).ravel()
        for v in crossing_function(dt, SIMULATOR_LEAN)(tau, xk, xk1, pk, pk1, pv)
    )
    if gun_tau is None:
        # Implicit function theorem: H(tau, z) = D gives dT/dz = -dt (dH/dz) / (dH/dtau).
        value, seed = (k + tau) * dt, -dt / float(slope[0])
    else:  # the distance at the gun is H itself
        value, seed = float(h[0]), 1.0
    grad = _backward(k, seed, (dh_xk, dh_xk1, dh_p), states, power, pv, dt)
    return value, grad + 0.0  # + 0.0: no negative zeros in the report


def _backward(k, seed, dh, states, power, pv, dt) -> np.ndarray:
    """The gradient over ``p`` of ``seed`` times the end step's ``H``, by the adjoint sweep.

    ``dh`` is ``H``'s gradient over ``x_k``, ``x_k+1`` and ``p``; it is carried back through
    step ``k`` (which also seeds ``x_k`` directly), then steps ``k-1 .. 0``.
    """
    dh_xk, dh_xk1, dh_p = dh
    steps = max(1, round(CHUNK_S / dt))
    one, sweep = _adjoint_functions(dt, steps)
    lam, grad = one(seed * dh_xk1, seed * dh_p, states[:, k], power[:, k], pv)
    lam = np.asarray(lam).ravel() + seed * dh_xk
    grad = np.asarray(grad).ravel()
    order = np.arange(k - 1, -1, -1)
    for start in range(0, order.size, steps):
        idx = order[start : start + steps]
        live = np.ones(steps)
        if idx.size < steps:  # pad with a real state, so that the masked adjoint stays finite
            live[idx.size :] = 0.0
            idx = np.concatenate([idx, np.full(steps - idx.size, idx[-1])])
        lam, grad = sweep(lam, grad, states[:, idx], power[:, idx], live, pv)
        lam, grad = np.asarray(lam).ravel(), np.asarray(grad).ravel()
    return grad


ON_LIMIT_TOLERANCE = 3e-3
"""Relative distance from the pedalling limit within which requested power counts as on it."""
ON_LIMIT_WARN_S = 1.0
"""Time on the pedalling limit above which :func:`simulation_sensitivities` warns [s]."""


def _warn_if_on_limit(result) -> None:
    """Warn if the requested power rides on the pedalling limit (a kink of the finish time).

    The applied power is ``min(requested, limit)``; where a profile follows the limit itself
    (an optimum replayed, say) each step sits on the kink, and the derivative with respect to
    anything that moves the limit or the speed there depends on the side each step falls.
    """
    series = result.series
    requested = np.asarray(series["power_requested_w"])
    limit = np.asarray(series["power_limit_w"])
    on = np.abs(requested - limit) <= ON_LIMIT_TOLERANCE * limit
    seconds = float(np.sum(np.diff(series["time_s"])[on[:-1]]))
    if seconds > ON_LIMIT_WARN_S:
        warnings.warn(
            f"the power rides on the pedalling limit for {seconds:.1f} s (within "
            f"{100 * ON_LIMIT_TOLERANCE:g} %): the finish time has a kink there, so the "
            "sensitivities to peak power, optimal cadence and gear (and, through the speed, "
            "to mass and efficiencies) are one-sided",
            RuntimeWarning,
            stacklevel=3,
        )


def simulation_sensitivities(
    problem: Problem,
    power: PowerProfile | None = None,
    *,
    dt: float = GRADIENT_DT_S,
    continue_with_generic: bool = False,
) -> SensitivityReport:
    """Sensitivities of a replayed power profile's finish time (the same watts ridden again).

    Parameters
    ----------
    problem : Problem
        Rider, bike, air, track and event.
    power : PowerProfile, optional
        Measured power against time; None rides the problem's generic profile. The profile
        must reach the finish.
    dt : float
        RK4 step [s] of the differentiated simulation (:data:`GRADIENT_DT_S`).
    continue_with_generic : bool
        Ride on with the problem's generic profile after a file ends, as in
        :func:`pacing.simulation.simulate`.

    Returns
    -------
    SensitivityReport
        ``method = "simulation"``; CP and W' have no effect here (W' balance does not feed
        back into the simulation), their rows are zero.

    Raises
    ------
    TypeError
        If ``problem`` is not a Problem or ``power`` not a profile (also a ValueError).
    ValueError
        If ``dt`` is out of range.
    pacing.ride.UnfinishedRide
        If the ride does not reach the finish (simulate's warning says where it ended).

    Warns
    -----
    RuntimeWarning
        Those of :func:`pacing.simulation.simulate`, and if the requested power follows the
        pedalling limit for more than :data:`ON_LIMIT_WARN_S` (as a replayed optimum does in
        its start): the finish time has a kink there and some derivatives are one-sided.
    """
    where = "simulation_sensitivities"
    check_problem(where, problem)
    check_single_rider(where, problem, "pacing.sensitivities of a team optimum")
    power_at = power_source(problem, power, continue_with_generic, where=where).power_at
    result = simulate(problem, power, dt=dt, continue_with_generic=continue_with_generic)
    finish = result.finish_time_s
    if finish is None:  # not finished
        what = "distance at the gun" if problem.event.time_limited else "finish time"
        raise UnfinishedRide(
            result.distance_reached_m, result.distance_m, f"no {what} to differentiate"
        )
    _warn_if_on_limit(result)
    started = time.perf_counter()
    _, gradient = _simulation_gradient(
        problem, power_at, result.dt_s, _states_of(result, result.dt_s)
    )
    rows = rows_from_gradient(problem, gradient)
    return SensitivityReport(
        rows=rows,
        finish_time_s=float(finish),
        method=Method.SIMULATION,
        wall_s=time.perf_counter() - started,
        baseline_wall_s=result.wall_time_s,
        finish_distance_m=result.finish_distance_m if problem.event.time_limited else None,
    )


# --------------------------------------------------------------------------------------------
# At the optimum


def optimum_sensitivities(
    problem: Problem,
    optimizer: PacingOptimizer | None = None,
    method: Collocation | None = None,
) -> SensitivityReport:
    """Sensitivities of the optimal finish time (the rider re-paces for every change).

    Parameters
    ----------
    problem : Problem
        The race.
    optimizer : pacing.optimal.optimizer.PacingOptimizer, optional
        A built optimiser to reuse (warm-started from its last solution); its event and lap
        length must match ``problem``'s. By default one is built.
    method : pacing.optimal.optimizer.Collocation, optional
        Discretisation for a new optimiser; with ``optimizer`` it must be None or the
        optimiser's own.

    Returns
    -------
    SensitivityReport
        ``method = "optimum"``; ``dT_dp`` is the derivative of the optimiser's objective
        (finish time plus its smoothing penalty, a few ms), ``finish_time_s`` the finish time.

    Raises
    ------
    TypeError
        If ``problem`` or ``optimizer`` has the wrong type.
    ValueError
        If ``optimizer`` and ``method`` disagree, or the problem needs another mesh.
    RuntimeError
        If IPOPT does not converge (its multipliers then mean nothing).
    """
    check_problem("optimum_sensitivities", problem)
    check_single_rider("optimum_sensitivities", problem, "pacing.sensitivities")
    check_type("optimum_sensitivities", "optimizer", optimizer, PacingOptimizer,
               "a pacing.PacingOptimizer or None", optional=True)  # fmt: skip
    if optimizer is None:
        optimizer = PacingOptimizer(problem, method)
    elif method is not None and method != optimizer.method:
        raise ValueError(
            "method must be None or the optimiser's own Collocation when an optimizer is given"
        )
    return optimum_report(optimizer.solve(problem))


def optimum_report(optimum: OptimalPacing) -> SensitivityReport:
    """The sensitivities of a solved optimum, read from its multipliers (no new solve).

    One rider's as :func:`optimum_sensitivities` gives them; a squad's
    (a :class:`pacing.team.result.TeamPacing`) by
    :func:`pacing.team.sensitivity.team_sensitivity_report`.

    Raises
    ------
    TypeError
        If ``optimum`` is not an :class:`pacing.optimal.optimum.OptimalPacing`.
    RuntimeError
        If the solve did not converge (its multipliers then mean nothing).
    """
    check_type("optimum_report", "optimum", optimum, OptimalPacing,
               "a pacing.OptimalPacing (from pacing.optimize)")  # fmt: skip
    if isinstance(optimum, TeamPacing):
        return team_sensitivity_report(optimum)
    if not optimum.success:
        raise RuntimeError(
            f"the optimisation did not converge ({optimum.solver.status}): no sensitivities"
        )
    started = time.perf_counter()
    # lam_p is the multiplier of p = p0: lam_p = -dL/dp, so dT*/dp = +dL/dp = -lam_p.
    gradient = -np.asarray(optimum.raw["lam_p"], dtype=float).ravel()
    limited = optimum.problem.event.time_limited
    if limited:  # the objective is a fixed multiple of the distance at the gun
        gradient = gradient / _objective_per_metre(optimum.problem)
    rows = rows_from_gradient(optimum.problem, gradient)
    return SensitivityReport(
        rows=rows,
        finish_time_s=optimum.finish_time_s,
        method=Method.OPTIMUM,
        wall_s=time.perf_counter() - started,
        baseline_wall_s=optimum.solver.solve_s,
        finish_distance_m=optimum.finish_distance_m if limited else None,
    )


def _objective_per_metre(problem: Problem) -> float:
    """How much a time-limited event's objective changes per metre at the gun [1/m].

    :func:`pacing.optimal.events.time_limited` minimises minus the distance at the gun over
    the steady ride's mean speed (a fixed number of the statement): the objective's
    derivative over its ``performance`` (the distance at the gun), read from the statement
    itself by differentiating both at symbolic phase ends. ValueError if the objective is
    not a multiple of the distance.
    """
    statement = statement_for(problem)(problem, Collocation())
    ends, symbols = {}, []
    for phase in statement.phases:
        n = len(phase.states)
        parts = [ca.SX.sym(f"{phase.name}.{w}", size) for w, size in
                 (("x0", n), ("xf", n), ("start", 1), ("end", 1))]  # fmt: skip
        ends[phase.name] = PhaseEnds(*parts)
        symbols.extend(parts)
    if statement.performance is None:
        raise ValueError("the time-limited statement states no distance at the gun")
    q = problem.parameters()
    z = ca.vertcat(*symbols)
    gradients = [ca.gradient(f(ends, q), z) for f in (statement.objective, statement.performance)]
    slopes = ca.Function("slopes", [z], gradients)
    objective, distance = (np.asarray(v).ravel() for v in slopes(np.zeros(z.shape[0])))
    scale = float(objective @ distance / (distance @ distance))
    if not np.allclose(objective, scale * distance, rtol=0.0, atol=1e-12 * abs(scale)):
        raise ValueError("the time-limited statement's objective is not a multiple of its distance")
    return scale
