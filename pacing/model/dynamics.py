"""The CasADi dynamics of a rider on a velodrome, built once from the physics functions.

Every rider, bike, venue and track number is a symbolic parameter (see :data:`PARAMETERS`),
so one compiled model serves every problem, and derivatives with respect to any parameter
come from algorithmic differentiation.

The control is the pedal force ``F = P / v`` [N] (crank power over centre-of-mass speed) rather
than the power itself: the transmitted force ``eta F`` and the power ``F v`` are then both
regular at rest, so a standing start needs no fudge speed. The pedalling limit is a bound on
that force, finite at zero cadence (see :func:`pedal_limits`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from pacing._backend import Numeric
from pacing.model import atmosphere, energy, physics, velodrome
from pacing.model.pedalling import pedal_power_limit, pedal_torque_limit

PARAMETERS: tuple[tuple[str, str], ...] = (
    ("rider_mass_kg", "kg"),
    ("bike_mass_kg", "kg"),
    ("cda_m2", "m^2"),
    ("com_height_m", "m"),
    ("rolling_resistance", "-"),
    ("scrub_per_deg", "1/deg"),
    ("eta_stiffness", "-"),
    ("eta_bearings", "-"),
    ("eta_drivetrain", "-"),
    ("temperature_c", "degC"),
    ("pressure_pa", "Pa"),
    ("relative_humidity_pct", "%"),
    ("cp_w", "W"),
    ("w_prime_j", "J"),
    ("peak_power_w", "W"),
    ("optimal_cadence_rpm", "rpm"),
    ("development_m", "m"),
    ("lap_length_m", "m"),
    ("bend_radius_m", "m"),
    ("transition_length_m", "m"),
    ("straight_banking_deg", "deg"),
    ("bend_banking_deg", "deg"),
)
"""Names and units of the model's parameters, in the order of the parameter vector ``p``."""

PARAMETER_NAMES: tuple[str, ...] = tuple(name for name, _ in PARAMETERS)

AUX_NAMES: tuple[str, ...] = (
    "power_w",
    "alpha_rad",
    "camber_deg",
    "drag_n",
    "rolling_n",
    "normal_n",
    "slip_ratio",
    "cadence_rpm",
    "power_limit_w",
    "force_limit_n",
    "wheel_ratio",
    "scrub",
)
"""Names of the ``aux`` output of :attr:`Model.dynamics`, in order."""

CAMBER_SMOOTHING_DEG = 0.05
"""Smoothing of the camber's absolute value where lean crosses banking [deg] (see
:func:`pacing.model.physics.camber_angle_deg`); it keeps the dynamics differentiable."""

W_PRIME_SMOOTHING_W = 2.0
"""Width of the smooth switch between W' expenditure and recovery at CP [W]."""


def parameter_vector(values: dict[str, float]) -> np.ndarray:
    """The parameter vector ``p`` from a name -> value mapping (e.g. ``Problem.parameters()``)."""
    missing = [n for n in PARAMETER_NAMES if n not in values]
    if missing:
        raise ValueError(f"missing model parameters: {', '.join(missing)}")
    return np.array([float(values[n]) for n in PARAMETER_NAMES])


def _named(p) -> dict[str, ca.SX]:
    return {name: p[i] for i, name in enumerate(PARAMETER_NAMES)}


def track_at(distance: Numeric, p: Numeric) -> tuple[Numeric, Numeric]:
    """Curvature [1/m] and banking [rad] of the wheel path at a race distance (symbolic in p).

    Parameters
    ----------
    distance : float, array or casadi.SX
        Race distance on the wheel path [m] (wraps over laps).
    p : casadi.SX or array
        The parameter vector (:data:`PARAMETER_NAMES`, each in its own unit; the track's
        lengths in [m], its banking in [deg]).
    """
    q = _named(p)
    kappa = velodrome.curvature(
        distance, q["lap_length_m"], q["bend_radius_m"], q["transition_length_m"]
    )
    beta = velodrome.banking(
        distance,
        q["lap_length_m"],
        q["bend_radius_m"],
        q["transition_length_m"],
        q["straight_banking_deg"] * (math.pi / 180),
        q["bend_banking_deg"] * (math.pi / 180),
    )
    return kappa, beta


def w_prime_rate(
    power: Numeric,
    balance: Numeric,
    cp: Numeric,
    w_prime: Numeric,
    smoothing: float = W_PRIME_SMOOTHING_W,
) -> Numeric:
    """Rate of change of W' balance [W], smoothed at CP: :func:`pacing.model.energy.w_prime_rate`.

    The differential model of Skiba et al. (2015) with ``pos(d)`` smoothed by
    ``eps = smoothing`` [W] (error at most ``eps/2`` W), so that it is differentiable at CP.
    ``power`` [W], ``balance`` [J], ``cp`` [W] and ``w_prime`` [J] as for
    :func:`pacing.model.energy.w_prime_rate`.
    """
    return energy.w_prime_rate(power, balance, cp, w_prime, smoothing)


def pedal_limits(
    v_com: Numeric, kappa: Numeric, alpha: Numeric, p: Numeric, cos_alpha: Numeric | None = None
) -> tuple[Numeric, Numeric, Numeric]:
    """Cadence, pedalling power limit and force limit on a fixed gear.

    The cranks turn with the rear wheel, so cadence follows *wheel* speed (faster than the
    centre of mass in bends, eq. 11). The force limit ``P_leg / v`` is formed from the torque
    limit so that it stays finite at rest.

    Parameters
    ----------
    v_com : float, array or casadi.SX
        Centre-of-mass speed [m/s].
    kappa : float, array or casadi.SX
        Curvature of the wheel path [1/m].
    alpha : float, array or casadi.SX
        Tipping angle from the horizontal [rad].
    p : casadi.SX or array
        The parameter vector (:data:`PARAMETER_NAMES`, each in its own unit).
    cos_alpha : float, array or casadi.SX, optional
        ``cos(alpha)`` when the caller has it (:func:`pacing.model.physics.lean_solution`).

    Returns
    -------
    cadence [rpm], power limit [W], force limit [N] (per unit centre-of-mass speed)
    """
    q = _named(p)
    ratio = physics.wheel_to_com_distance_ratio(kappa, alpha, q["com_height_m"], cos_alpha)
    cadence = 60 * v_com * ratio / q["development_m"]
    power_limit = pedal_power_limit(cadence, q["peak_power_w"], q["optimal_cadence_rpm"])
    torque = pedal_torque_limit(cadence, q["peak_power_w"], q["optimal_cadence_rpm"])
    force_limit = torque * 2 * math.pi * ratio / q["development_m"]
    return cadence, power_limit, force_limit


def _lean(v, kappa, com_height, lean_iterations: int | None):
    """``(alpha, (cos(alpha), sin(alpha)))`` of the lean solve (eq. 9-10), or ``(alpha, None)``.

    The optimiser's (None): :func:`pacing.model.physics.tipping_angle`, whose cosine and sine
    each function takes itself (its NLP, derivatives and all, as it always was); a count of
    Newton steps (the simulator's roll-outs): :func:`pacing.model.physics.lean_solution`, the
    same steps with the sines and cosines carried by identities (the same lean to round-off,
    a third of the roll-out's libm calls).
    """
    if lean_iterations is None:
        return physics.tipping_angle(v, kappa, com_height), None
    alpha, cos_alpha, sin_alpha = physics.lean_solution(v, kappa, com_height, lean_iterations)
    return alpha, (cos_alpha, sin_alpha)


def _build_dynamics(lean_iterations: int | None) -> ca.Function:
    v = ca.SX.sym("v")
    w = ca.SX.sym("w")
    force = ca.SX.sym("F")
    kappa = ca.SX.sym("kappa")
    beta = ca.SX.sym("beta")
    p = ca.SX.sym("p", len(PARAMETERS))
    q = _named(p)

    mass = q["rider_mass_kg"] + q["bike_mass_kg"]
    eta = physics.efficiency(q["eta_stiffness"], q["eta_bearings"], q["eta_drivetrain"])
    rho = atmosphere.air_density(
        q["pressure_pa"], q["temperature_c"], q["relative_humidity_pct"] / 100
    )
    alpha, cos_sin = _lean(v, kappa, q["com_height_m"], lean_iterations)
    cos_alpha = None if cos_sin is None else cos_sin[0]
    kappa_m = physics.com_curvature(kappa, alpha, q["com_height_m"], cos_alpha)
    ratio = physics.wheel_to_com_distance_ratio(kappa, alpha, q["com_height_m"], cos_alpha)
    camber = physics.camber_angle_deg(alpha, beta, CAMBER_SMOOTHING_DEG)
    scrub = physics.scrub_coefficient(camber, q["scrub_per_deg"])
    normal = physics.normal_force(mass, v, kappa_m, alpha, cos_sin)
    rolling = physics.rolling_resistance_force(normal, q["rolling_resistance"], scrub)
    drag = physics.drag_force(rho, q["cda_m2"], v)
    accel = physics.acceleration(eta * force, drag, rolling, mass)
    power = force * v
    w_dot = w_prime_rate(power, w, q["cp_w"], q["w_prime_j"])
    slip = physics.slip_ratio(v, kappa_m, beta)
    cadence, power_limit, force_limit = pedal_limits(v, kappa, alpha, p, cos_alpha)
    aux = ca.vertcat(
        power,
        alpha,
        camber,
        drag,
        rolling,
        normal,
        slip,
        cadence,
        power_limit,
        force_limit,
        ratio,
        scrub,
    )
    return ca.Function(
        "dynamics",
        [ca.vertcat(v, w), force, ca.vertcat(kappa, beta), p],
        [ca.vertcat(accel, w_dot), v * ratio, aux],
        ["x", "u", "track", "p"],
        ["xdot", "v_wheel", "aux"],
    )


def _build_pedal_force(lean_iterations: int | None) -> ca.Function:
    """Pedal force from a commanded power, clipped to the pedalling limit (simulation)."""
    power = ca.SX.sym("P")
    v = ca.SX.sym("v")
    kappa = ca.SX.sym("kappa")
    p = ca.SX.sym("p", len(PARAMETERS))
    q = _named(p)
    alpha, cos_sin = _lean(v, kappa, q["com_height_m"], lean_iterations)
    cos_alpha = None if cos_sin is None else cos_sin[0]
    _, power_limit, force_limit = pedal_limits(v, kappa, alpha, p, cos_alpha)
    # Where the command exceeds the limit the limit's force applies; it is finite at rest.
    # The other branch divides by a speed that is positive whenever it is selected at rest
    # (0 W at 0 m/s), so the guard never changes a result.
    force = ca.if_else(power > power_limit, force_limit, power / ca.fmax(v, 1e-9))
    return ca.Function(
        "pedal_force", [power, v, kappa, p], [force], ["P", "v", "kappa", "p"], ["F"]
    )


def _build_track() -> ca.Function:
    s = ca.SX.sym("s")
    p = ca.SX.sym("p", len(PARAMETERS))
    kappa, beta = track_at(s, p)
    return ca.Function("track", [s, p], [ca.vertcat(kappa, beta)], ["s", "p"], ["track"])


@dataclass(frozen=True)
class Model:
    """The model's CasADi functions, shared by simulation, optimisation and sensitivities.

    Attributes
    ----------
    dynamics : casadi.Function
        ``(x=[v, W'bal], u=F, track=[kappa, beta], p) -> (xdot=[dv/dt, dW'/dt], v_wheel, aux)``
        with ``aux`` named by :data:`AUX_NAMES`.
    pedal_force : casadi.Function
        ``(P, v, kappa, p) -> F``: the pedal force for a commanded power, clipped to the
        pedalling limit at the current cadence.
    track : casadi.Function
        ``(s, p) -> [kappa, beta]`` at race distance ``s`` along the wheel path.
    """

    dynamics: ca.Function
    pedal_force: ca.Function
    track: ca.Function


@cache
def build_model(lean_iterations: int | None = None) -> Model:
    """Build the model once per process and return it (later calls reuse it).

    ``lean_iterations`` is the count of Newton steps on the lean (eq. 9-10). None builds the
    optimiser's model: :data:`pacing.model.physics.LEAN_NEWTON_ITERATIONS` steps in
    trigonometric form (:func:`pacing.model.physics.tipping_angle`). A count builds the
    simulator's form, whose sines and cosines are carried by identities
    (:func:`pacing.model.physics.lean_solution`; the simulator's roll-out takes
    :data:`pacing.simulation.LEAN_NEWTON_ITERATIONS`): ``build_model(3)`` is the optimiser's
    model to round-off, not in the same expressions.
    """
    return Model(
        _build_dynamics(lean_iterations), _build_pedal_force(lean_iterations), _build_track()
    )
