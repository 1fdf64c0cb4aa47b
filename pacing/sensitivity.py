"""Sensitivities of the finish time: seconds per equipment, rider and venue change.

Two questions, two methods, one model (:func:`pacing.model.build_model`):

simulation (:func:`simulation_sensitivities`)
    The same power profile is ridden again with one number changed: what is the change worth
    if the rider rides the same watts at the same times? The gradient is taken by
    algorithmic differentiation (CasADi, reverse mode) through the RK4 rollout of
    :mod:`pacing.simulate` and through its finish crossing. The crossing is the root of the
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
    :attr:`pacing.optimize.Collocation.smoothing` (a few ms); its dependence on ``p`` is
    part of the envelope derivative. It matters only for the geometry, whose effects are a
    few ms per step anyway (``benchmarks/README.md``).

Each gradient is also given per practical step (0.01 m^2 of CdA, 1 kg, 1 degC, 10 hPa, ...,
:data:`QUANTITIES`) and with a sentence saying which way a user would move it.

When the problem has no measured air pressure the pressure comes from the altitude by
eq. 14, and the report gives the venue altitude instead of the pressure, by the chain rule
through :func:`pacing.atmosphere.pressure_from_altitude`. When the rider has no CdA (eq. 15's
frontal area from height and mass), the rider-mass row includes the frontal area's growth
with mass, through :func:`pacing.physics.frontal_area`. Both derivatives are CasADi's, of
those functions themselves.
"""

from __future__ import annotations

import enum
import time
import warnings
from dataclasses import dataclass, replace
from functools import cache

import casadi as ca
import numpy as np

from pacing import atmosphere, physics
from pacing.integrate import (
    CHUNK_S,
    RECORD_NAMES,
    compiled_or_vm,
    hermite,
    hermite_crossing,
    record_function,
    roll_out,
    step_function,
    time_limit_s,
)
from pacing.model import PARAMETER_NAMES, parameter_vector
from pacing.optimize import Collocation, PacingOptimizer
from pacing.problem import Problem
from pacing.profile import PowerProfile, power_source
from pacing.ride import reached_text
from pacing.simulate import simulate

__all__ = [
    "GRADIENT_DT_S",
    "QUANTITIES",
    "Method",
    "Quantity",
    "Sensitivity",
    "SensitivityReport",
    "optimum_sensitivities",
    "simulation_sensitivities",
]


GRADIENT_DT_S = 0.01
"""RK4 step of the simulation that is differentiated [s]. Finer than the simulator's default
(0.05 s, which is accurate to microseconds for the finish time itself): the discrete finish
time has small kinks where a step crosses a region boundary, and at 0.05 s they put the
geometry gradients 2 % off central finite differences, at 0.01 s 0.3 %."""


class Method(enum.StrEnum):
    """How the sensitivities were found (the report's ``method``)."""

    SIMULATION = "simulation"
    """The same power profile replayed: AD through the forward simulation."""
    OPTIMUM = "optimum"
    """The rider re-paces for every change: envelope theorem on the optimiser's NLP."""


@dataclass(frozen=True)
class Quantity:
    """A number a user can change, and the practical step it is quoted per."""

    parameter: str
    """Name: a model parameter (:data:`pacing.model.PARAMETER_NAMES`) or ``altitude_m``."""
    label: str
    """What a reader calls it."""
    unit: str
    """Unit of the value [SI, or degC, deg, % as the model takes them]."""
    step: float
    """Practical step, in ``unit``."""
    step_text: str
    """The step as a reader says it, e.g. ``"10 hPa"`` for 1000 Pa."""


QUANTITIES: tuple[Quantity, ...] = (
    Quantity("cda_m2", "drag area CdA", "m^2", 0.01, "0.01 m^2"),
    Quantity("rider_mass_kg", "rider mass", "kg", 1.0, "1 kg"),
    Quantity("bike_mass_kg", "bike mass", "kg", 1.0, "1 kg"),
    Quantity("rolling_resistance", "rolling resistance mu_R", "-", 0.0005, "0.0005"),
    Quantity("scrub_per_deg", "scrub constant mu_S", "1/deg", 0.001, "0.001 /deg"),
    Quantity("eta_stiffness", "frame-stiffness efficiency", "-", 0.01, "0.01 (1 point)"),
    Quantity("eta_bearings", "bearing efficiency", "-", 0.01, "0.01 (1 point)"),
    Quantity("eta_drivetrain", "drivetrain efficiency", "-", 0.01, "0.01 (1 point)"),
    Quantity("com_height_m", "centre-of-mass height", "m", 0.05, "0.05 m"),
    Quantity("temperature_c", "air temperature", "degC", 1.0, "1 degC"),
    Quantity("pressure_pa", "air pressure (measured)", "Pa", 1000.0, "10 hPa"),
    Quantity("altitude_m", "venue altitude (air pressure by eq. 14)", "m", 100.0, "100 m"),
    Quantity("relative_humidity_pct", "relative humidity", "%", 10.0, "10 %"),
    Quantity("cp_w", "critical power CP", "W", 10.0, "10 W"),
    Quantity("w_prime_j", "W'", "J", 1000.0, "1 kJ"),
    Quantity("peak_power_w", "peak pedalling power", "W", 50.0, "50 W"),
    Quantity("optimal_cadence_rpm", "optimal cadence", "rpm", 5.0, "5 rpm"),
    Quantity("development_m", "gear (development)", "m", 0.1, "0.1 m"),
    Quantity("bend_radius_m", "bend radius", "m", 1.0, "1 m"),
    Quantity("transition_length_m", "transition length", "m", 1.0, "1 m"),
    Quantity("straight_banking_deg", "straight banking", "deg", 1.0, "1 deg"),
    Quantity("bend_banking_deg", "bend banking", "deg", 1.0, "1 deg"),
)
"""Every number reported, with its practical step. The lap length is left out: at a fixed
event distance another lap length is another race (and another optimiser mesh). Only one of
``pressure_pa`` and ``altitude_m`` is reported for a problem, the one in force."""

_QUANTITY = {q.parameter: q for q in QUANTITIES}

NO_EFFECT_ON_REPLAY = ("cp_w", "w_prime_j")
"""Parameters that cannot change a replayed profile's finish: W' balance does not feed back
into the forward simulation."""


# --------------------------------------------------------------------------------------------
# Result objects


def _seconds(value: float) -> str:
    return f"{value:.3g} s"


@dataclass(frozen=True)
class Sensitivity:
    """The finish time's derivative with respect to one parameter, and what a step is worth."""

    parameter: str
    """Name (see :data:`QUANTITIES`)."""
    label: str
    """What a reader calls it (says which of pressure and altitude is in force)."""
    unit: str
    """Unit of ``value``."""
    value: float
    """The parameter's value in the problem [unit]."""
    dT_dp: float
    """Derivative of the finish time [s per unit]."""
    step: float
    """Practical step [unit], e.g. 0.01 m^2 of CdA or 1000 Pa."""
    step_unit: str
    """Unit of ``step``: the parameter's own, so that ``seconds_per_step = dT_dp * step``."""
    seconds_per_step: float
    """Change of finish time for one step *up* [s]; negative means faster."""

    @property
    def step_text(self) -> str:
        """The step as a reader says it: ``"10 hPa"`` for 1000 Pa."""
        known = _QUANTITY.get(self.parameter)
        if known is not None and known.step == self.step:
            return known.step_text
        return (
            f"{self.step:g}" if self.step_unit in ("", "-") else f"{self.step:g} {self.step_unit}"
        )

    def sentence(self, method: str = Method.OPTIMUM) -> str:
        """One sentence for a user: which way to move the parameter and what it saves."""
        if self.seconds_per_step == 0:
            label = self.label[:1].upper() + self.label[1:]
            if method == Method.SIMULATION and self.parameter in NO_EFFECT_ON_REPLAY:
                return (
                    f"{label} does not change a replayed power profile's time "
                    "(only its W' balance)."
                )
            return f"{label} has no effect on the finish time."
        way = "Lowering" if self.seconds_per_step > 0 else "Raising"
        return (
            f"{way} {self.label} by {self.step_text} saves {_seconds(abs(self.seconds_per_step))}."
        )


_METHOD_TEXT = {
    Method.SIMULATION: (
        "the same power profile replayed for every change;",
        "reverse-mode AD through the RK4 simulation and its Hermite finish crossing",
    ),
    Method.OPTIMUM: (
        "the rider re-paces for every change;",
        "envelope theorem: dT*/dp = -lam_p, the multipliers of the optimiser's NLP",
    ),
}


@dataclass(frozen=True)
class SensitivityReport:
    """Sensitivities of one finish time to every parameter a user can change."""

    rows: tuple[Sensitivity, ...]
    """One row per parameter, in :data:`QUANTITIES` order (or ranked, see :meth:`sorted`)."""
    finish_time_s: float
    """The finish time differentiated [s]."""
    method: str
    """``"simulation"`` or ``"optimum"`` (a :class:`Method`)."""
    wall_s: float
    """Wall time of the gradient on top of the simulation or solve [s]. For the optimum the
    multipliers come with the solve (CasADi evaluates the Lagrangian's gradient once after
    IPOPT converges, inside ``baseline_wall_s``), so this is only reading them out."""
    baseline_wall_s: float
    """Wall time of the one simulation or solve the gradient is taken at [s]."""

    def sorted(self) -> SensitivityReport:
        """The report with rows ranked by ``|seconds_per_step|``, largest first."""
        rows = sorted(self.rows, key=lambda r: abs(r.seconds_per_step), reverse=True)
        return replace(self, rows=tuple(rows))

    def row(self, parameter: str) -> Sensitivity:
        """The row of ``parameter``; KeyError if the report has none."""
        for r in self.rows:
            if r.parameter == parameter:
                return r
        raise KeyError(f"no sensitivity for {parameter!r} in this report")

    def to_dict(self) -> dict:
        """JSON-ready data: finish time, method, timings and one entry per row, in row order."""
        return {
            "finish_time_s": self.finish_time_s,
            "method": str(self.method),
            "wall_s": self.wall_s,
            "baseline_wall_s": self.baseline_wall_s,
            "sensitivities": [
                {
                    "parameter": r.parameter,
                    "label": r.label,
                    "unit": r.unit,
                    "value": r.value,
                    "dT_dp": r.dT_dp,
                    "step": r.step,
                    "step_unit": r.step_unit,
                    "seconds_per_step": r.seconds_per_step,
                }
                for r in self.rows
            ],
        }

    def table(self) -> str:
        """A printable table ranked by effect, with a sentence of interpretation per row."""
        method = Method(self.method)
        baseline = "simulation" if method == Method.SIMULATION else "solve"
        lines = [
            f"Finish-time sensitivities ({method}): finish {self.finish_time_s:.3f} s",
            *(f"  {text}" for text in _METHOD_TEXT[method]),
            f"  gradient {1000 * self.wall_s:.1f} ms after a {1000 * self.baseline_wall_s:.0f} ms "
            f"{baseline}. Effect: seconds for one step up (+ slower, - faster).",
            "",
            f"  {'#':>2}  {'parameter':<40}{'value':>16}{'dT/dp':>22}{'step':>17}{'effect':>11}",
        ]
        for rank, r in enumerate(self.sorted().rows, start=1):
            lines.append(
                f"  {rank:>2}  {r.label:<40}{_with_unit(f'{r.value:.6g}', r.unit):>16}"
                f"{_with_unit(f'{r.dT_dp:+.4g}', _per(r.unit)):>22}"
                f"{'+' + r.step_text:>17}{_effect(r.seconds_per_step):>11}"
            )
            lines.append(f"      {r.sentence(method)}")
        return "\n".join(lines)


def _effect(seconds: float) -> str:
    return "0 s" if seconds == 0 else f"{seconds:+.3g} s"


def _with_unit(number: str, unit: str) -> str:
    return number if unit in ("", "-") else f"{number} {unit}"


def _per(unit: str) -> str:
    """The unit of dT/dp: ``s/kg``, ``s`` for a dimensionless parameter, ``s deg`` per 1/deg."""
    if unit in ("", "-"):
        return "s"
    if unit.startswith("1/"):
        return f"s {unit[2:]}"
    return f"s/{unit}"


# --------------------------------------------------------------------------------------------
# From the model's gradient to the rows


@cache
def _pressure_slope() -> ca.Function:
    """``h -> dP/dh`` [Pa/m]: CasADi's derivative of eq. 14 (``pressure_from_altitude``)."""
    altitude = ca.SX.sym("h")
    pressure = atmosphere.pressure_from_altitude(altitude)
    return ca.Function("pressure_slope", [altitude], [ca.gradient(pressure, altitude)])


@cache
def _cda_slope() -> ca.Function:
    """``(H, m, C_D) -> dCdA/dm`` [m^2/kg]: CasADi's, of ``C_D physics.frontal_area(H, m)``."""
    height, mass, cd = ca.SX.sym("H"), ca.SX.sym("m"), ca.SX.sym("C_D")
    cda = cd * physics.frontal_area(height, mass)
    return ca.Function("cda_slope", [height, mass, cd], [ca.gradient(cda, mass)])


def _rows(problem: Problem, gradient: np.ndarray) -> tuple[Sensitivity, ...]:
    """Rows from ``dT/dp`` over :data:`pacing.model.PARAMETER_NAMES`, with the chain rules."""
    grad = dict(zip(PARAMETER_NAMES, np.asarray(gradient, dtype=float), strict=True))
    values = problem.parameters()
    rider, env = problem.rider, problem.environment
    labels = {}
    if rider.cda_m2 is None:
        # eq. 15: CdA = C_D A(H, m) grows with the rider's mass.
        d_cda_d_mass = _cda_slope()(rider.height_m, rider.mass_kg, rider.drag_coefficient)
        grad["rider_mass_kg"] += grad["cda_m2"] * float(d_cda_d_mass)
        labels["rider_mass_kg"] = "rider mass (and eq. 15's frontal area)"
        labels["cda_m2"] = "drag area CdA (C_D x eq. 15's area)"
    if env.pressure_pa is None:
        # eq. 14: the pressure follows the altitude.
        grad["altitude_m"] = grad["pressure_pa"] * float(_pressure_slope()(env.altitude_m))
        values = {**values, "altitude_m": env.altitude_m}
        skip = "pressure_pa"
    else:
        skip = "altitude_m"
    rows = []
    for q in QUANTITIES:
        if q.parameter == skip:
            continue
        slope = float(grad[q.parameter])
        rows.append(
            Sensitivity(
                parameter=q.parameter,
                label=labels.get(q.parameter, q.label),
                unit=q.unit,
                value=float(values[q.parameter]),
                dT_dp=slope,
                step=q.step,
                step_unit=q.unit,
                seconds_per_step=slope * q.step,
            )
        )
    return tuple(rows)


# --------------------------------------------------------------------------------------------
# Through the simulation


@cache
def _crossing_function(dt: float) -> ca.Function:
    """``(tau, x_k, x_k1, P_k, P_k1, p) -> (H, dH/dtau, dH/dx_k, dH/dx_k1, dH/dp)``.

    ``H`` is the Hermite interpolant of distance over the step ``[t_k, t_k + dt]`` through
    ``s_k`` and ``s_k1`` with the wheel speeds there as slopes, as :mod:`pacing.simulate`
    places the finish.
    """
    record = record_function()
    wheel = RECORD_NAMES.index("v_wheel_mps")
    tau = ca.SX.sym("tau")
    xk, xk1 = ca.SX.sym("x_k", 2), ca.SX.sym("x_k1", 2)
    pk, pk1 = ca.SX.sym("P_k"), ca.SX.sym("P_k1")
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    mk = record(xk, pk, p)[wheel]
    mk1 = record(xk1, pk1, p)[wheel]
    h, _ = hermite(tau, dt, xk[0], xk1[0], mk, mk1)
    return ca.Function(
        "finish_crossing",
        [tau, xk, xk1, pk, pk1, p],
        [h, ca.gradient(h, tau), ca.gradient(h, xk), ca.gradient(h, xk1), ca.gradient(h, p)],
    )


_SWEEPS: dict[tuple[float, int], list] = {}


def _adjoint_functions(dt: float, steps: int) -> tuple[ca.Function, ca.Function]:
    """One adjoint step, and a backward sweep over ``steps`` steps.

    The step ``x_next = F(x, power, p)`` of :func:`pacing.simulate.step_function` has the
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
    x_next = step_function(dt)(x, power, p)[0]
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
    tag = f"{dt:.9g}".replace(".", "p").replace("-", "m")
    args = [ca.MX.sym(sweep.name_in(i), sweep.sparsity_in(i)) for i in range(sweep.n_in())]
    named = ca.Function(
        f"adjoint_sweep_{tag}_{steps}", args, sweep(*args), sweep.name_in(), sweep.name_out()
    )
    return compiled_or_vm(named)[0]


def _states_of(result, dt: float) -> np.ndarray | None:
    """States ``[s, v]`` at the steps ``t_0 .. t_k`` of a finished simulation, or None.

    :attr:`pacing.simulate.SimulationResult.series` holds every step and then the finish
    sample, which lies in step ``k``; None if the series is not laid out like that.
    """
    series = result.series
    t = np.asarray(series["time_s"], dtype=float)
    n = t.size - 1
    if n < 1 or not np.allclose(t[:-1], dt * np.arange(n), rtol=0.0, atol=1e-9 * dt):
        return None
    return np.vstack([series["distance_m"][:-1], series["speed_com_mps"][:-1]])


def _rollout_states(problem: Problem, power_at, dt: float, pv: np.ndarray) -> np.ndarray:
    """States ``[s, v]`` at every step until the distance is passed, as simulate rolls out."""
    distance = problem.event.distance_m
    x0 = [0.0, problem.event.start_speed_mps]
    grid, _ = roll_out(x0, power_at, pv, dt, distance_m=distance, stop_s=time_limit_s(distance))
    if grid.s[-1] < distance:
        raise ValueError(f"the ride does not reach {distance:g} m; no finish to differentiate")
    return np.vstack([grid.s, grid.v])


def _simulation_gradient(
    problem: Problem, power_at, dt: float, states: np.ndarray | None = None
) -> tuple[float, np.ndarray]:
    """Finish time and its gradient over the model parameters, by reverse-mode AD.

    ``states`` are ``[s, v]`` at the steps from the start to (at least) the step in which the
    finish falls (:func:`_states_of`); None rolls the ride out again.
    """
    pv = parameter_vector(problem.parameters())
    distance = problem.event.distance_m
    if states is None:
        states = _rollout_states(problem, power_at, dt, pv)
    k = int(np.searchsorted(states[0], distance, side="left")) - 1  # s_k < D <= s_k+1
    if k < 0:
        raise ValueError("the ride starts beyond the finish")
    n = k + 1
    t = dt * np.arange(n)
    power = np.vstack([power_at(t), power_at(t + dt / 2), power_at(t + dt)])  # steps 0 .. k
    xk = states[:, k]
    xk1 = (
        states[:, k + 1]
        if states.shape[1] > k + 1
        else step_function(dt)(xk, power[:, k], pv)[0].full().ravel()
    )
    if not xk[0] < distance <= xk1[0]:
        raise ValueError(f"the states given do not cross {distance:g} m in step {k}")

    # The crossing where simulate places it, then its derivatives there.
    pk, pk1 = float(power_at(k * dt)), float(power_at((k + 1) * dt))
    wheel = RECORD_NAMES.index("v_wheel_mps")
    record = record_function()
    mk, mk1 = (float(record(x, pw, pv)[wheel]) for x, pw in ((xk, pk), (xk1, pk1)))
    tau = float(hermite_crossing(distance, dt, xk[0], xk1[0], mk, mk1))
    crossing = _crossing_function(dt)
    _, slope, dh_xk, dh_xk1, dh_p = (
        np.asarray(v).ravel() for v in crossing(tau, xk, xk1, pk, pk1, pv)
    )
    finish = (k + tau) * dt
    # Implicit function theorem: H(tau, z) = D gives dT/dz = -dt (dH/dz) / (dH/dtau).
    seed = -dt / float(slope[0])

    # Backward: through step k (which also seeds x_k directly), then steps k-1 .. 0.
    steps = max(1, round(CHUNK_S / dt))
    one, sweep = _adjoint_functions(dt, steps)
    lam, grad = one(seed * dh_xk1, seed * dh_p, xk, power[:, k], pv)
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
    return finish, grad + 0.0  # + 0.0: no negative zeros in the report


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
        :func:`pacing.simulate.simulate`.

    Returns
    -------
    SensitivityReport
        ``method = "simulation"``; CP and W' have no effect here (W' balance does not feed
        back into the simulation), their rows are zero.

    Raises
    ------
    ValueError
        If ``power`` is not a PowerProfile, ``dt`` is out of range, or the ride does not
        reach the finish (simulate's warning says where it ended).

    Warns
    -----
    RuntimeWarning
        Those of :func:`pacing.simulate.simulate`, and if the requested power follows the
        pedalling limit for more than :data:`ON_LIMIT_WARN_S` (as a replayed optimum does in
        its start): the finish time has a kink there and some derivatives are one-sided.
    """
    power_at = power_source(problem, power, continue_with_generic).power_at
    result = simulate(problem, power, dt=dt, continue_with_generic=continue_with_generic)
    if not result.finished:
        raise ValueError(
            f"the ride ends after {reached_text(result.distance_reached_m, result.distance_m)}: "
            f"no finish time to differentiate"
        )
    _warn_if_on_limit(result)
    started = time.perf_counter()
    _, gradient = _simulation_gradient(
        problem, power_at, result.dt_s, _states_of(result, result.dt_s)
    )
    rows = _rows(problem, gradient)
    return SensitivityReport(
        rows=rows,
        finish_time_s=float(result.finish_time_s),
        method=Method.SIMULATION,
        wall_s=time.perf_counter() - started,
        baseline_wall_s=result.wall_time_s,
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
    optimizer : pacing.optimize.PacingOptimizer, optional
        A built optimiser to reuse (warm-started from its last solution); its event and lap
        length must match ``problem``'s. By default one is built.
    method : pacing.optimize.Collocation, optional
        Discretisation for a new optimiser; with ``optimizer`` it must be None or the
        optimiser's own.

    Returns
    -------
    SensitivityReport
        ``method = "optimum"``; ``dT_dp`` is the derivative of the optimiser's objective
        (finish time plus its smoothing penalty, a few ms), ``finish_time_s`` the finish time.

    Raises
    ------
    ValueError
        If ``optimizer`` and ``method`` disagree, or the problem needs another mesh.
    RuntimeError
        If IPOPT does not converge (its multipliers then mean nothing).
    """
    if optimizer is None:
        optimizer = PacingOptimizer(problem, method)
    elif method is not None and method != optimizer.method:
        raise ValueError(
            "method must be None or the optimiser's own Collocation when an optimizer is given"
        )
    result = optimizer.solve(problem)
    if not result.success:
        raise RuntimeError(
            f"the optimisation did not converge ({result.solver.status}): no sensitivities"
        )
    started = time.perf_counter()
    # lam_p is the multiplier of p = p0: lam_p = -dL/dp, so dT*/dp = +dL/dp = -lam_p.
    gradient = -np.asarray(result.raw["lam_p"], dtype=float).ravel()
    rows = _rows(problem, gradient)
    return SensitivityReport(
        rows=rows,
        finish_time_s=result.finish_time_s,
        method=Method.OPTIMUM,
        wall_s=time.perf_counter() - started,
        baseline_wall_s=result.solver.solve_s,
    )
