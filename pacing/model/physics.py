"""The equations of Lukes, Hart & Haake (2012) as plain functions.

Each function takes floats, numpy arrays or CasADi expressions and returns the same kind, so
the forward simulator, the optimiser and the sensitivities all use this one source.
Equation numbers are the paper's: R. Lukes, J. Hart and S. Haake, "An analytical model for
track cycling", Proc IMechE Part P 226 (2012) 143-151, doi:10.1177/1754337111433242.

Conventions
-----------
- Curvature ``kappa = 1/r`` [1/m] is used instead of radius so that straights (``kappa = 0``)
  need no special case.
- The tipping angle ``alpha`` is measured from the horizontal, as in the paper: ``pi/2`` is
  upright. Its complement ``lean = pi/2 - alpha`` is the lean from the vertical.
- Speeds without a qualifier are centre-of-mass speeds (the paper's Calculation 1).
"""

from __future__ import annotations

import math

from pacing._backend import Numeric, backend

GRAVITY = 9.80665
"""Standard gravity [m/s^2]."""

SCRUB_PER_DEGREE = 0.0072
"""Rise of the rolling resistance per degree of camber, mu_S [1/deg] (eq. 16)."""

LEAN_NEWTON_ITERATIONS = 3
"""Newton steps taken on eq. 9-10; from the point-mass guess three reach round-off
(relative residual below 4e-15 over 5-25 m/s, radii 15-60 m, L_m up to 1.1 m)."""


def efficiency(stiffness: Numeric, bearings: Numeric, drivetrain: Numeric) -> Numeric:
    """Overall bicycle efficiency eta = eta_st * eta_b * eta_dt (eq. 4).

    Parameters
    ----------
    stiffness, bearings, drivetrain : float
        Frame-stiffness, bearing and chain-drive efficiencies, each in (0, 1] [-].
    """
    return stiffness * bearings * drivetrain


def transmitted_force(power: Numeric, speed: Numeric, eta: Numeric) -> Numeric:
    """Propulsive force at the wheel, F_T = eta P / v (eq. 4).

    Parameters
    ----------
    power : float, array or casadi.SX
        Rider's power at the cranks, P_cyc [W].
    speed : float, array or casadi.SX
        Centre-of-mass speed [m/s]; must be positive (a standing start is handled by the
        pedalling limit, see :func:`pacing.model.pedalling.pedal_torque_limit`).
    eta : float
        Overall bicycle efficiency [-].
    """
    return eta * power / speed


def drag_force(air_density: Numeric, cda: Numeric, speed: Numeric) -> Numeric:
    """Aerodynamic drag F_D = 1/2 rho CdA v^2 (eq. 5).

    Parameters
    ----------
    air_density : float
        rho [kg/m^3].
    cda : float
        Drag area C_D A [m^2].
    speed : float, array or casadi.SX
        Speed of the rider through still air (centre of mass) [m/s].
    """
    return 0.5 * air_density * cda * speed**2


def normal_force(
    mass: Numeric,
    speed: Numeric,
    com_curvature: Numeric,
    alpha: Numeric,
    cos_sin: tuple[Numeric, Numeric] | None = None,
) -> Numeric:
    """Normal contact force in a bend, F_N = m v^2/r_m cos(alpha) + m g sin(alpha) (eq. 3).

    On a straight (``com_curvature = 0``, ``alpha = pi/2``) this is the weight (eq. 2).
    ``cos_sin``: ``(cos(alpha), sin(alpha))`` when the caller has them (:func:`lean_solution`).

    Parameters
    ----------
    mass : float
        System mass, rider plus bicycle [kg].
    speed : float, array or casadi.SX
        Centre-of-mass speed [m/s].
    com_curvature : float, array or casadi.SX
        Curvature of the centre of mass's path, 1/r_m [1/m].
    alpha : float, array or casadi.SX
        Tipping angle from the horizontal [rad].
    """
    b = backend(speed, com_curvature, alpha)
    cos, sin = (b.cos(alpha), b.sin(alpha)) if cos_sin is None else cos_sin
    return mass * speed**2 * com_curvature * cos + mass * GRAVITY * sin


def rolling_resistance_force(
    normal: Numeric, rolling_coefficient: Numeric, scrub: Numeric
) -> Numeric:
    """Rolling resistance F_R = F_N mu_R C_S (eq. 6).

    Parameters
    ----------
    normal : float, array or casadi.SX
        Normal contact force F_N [N].
    rolling_coefficient : float
        Tyre rolling-resistance coefficient mu_R [-].
    scrub : float, array or casadi.SX
        Scrubbing correction C_S [-] (eq. 16).
    """
    return normal * rolling_coefficient * scrub


def acceleration(transmitted: Numeric, drag: Numeric, rolling: Numeric, mass: Numeric) -> Numeric:
    """Acceleration of the centre of mass, a = (F_T - F_D - F_R) / m (eq. 1 and 8).

    Parameters
    ----------
    transmitted, drag, rolling : float, array or casadi.SX
        Forces F_T, F_D and F_R [N].
    mass : float
        System mass [kg].
    """
    return (transmitted - drag - rolling) / mass


def centre_of_mass_radius(r_wheel: Numeric, alpha: Numeric, com_height: Numeric) -> Numeric:
    """Radius of the centre of mass's path in a bend, r_m = r_wh - L_m cos(alpha) (eq. 10).

    Parameters
    ----------
    r_wheel : float, array or casadi.SX
        Radius of the wheels' path [m].
    alpha : float, array or casadi.SX
        Tipping angle from the horizontal [rad]; pi/2 is upright.
    com_height : float
        Distance from the tyre contact line to the centre of mass, L_m [m].
    """
    b = backend(r_wheel, alpha)
    return r_wheel - com_height * b.cos(alpha)


def tipping_angle(
    speed: Numeric, wheel_curvature: Numeric, com_height: Numeric, iterations: int | None = None
) -> Numeric:
    """Tipping angle alpha solving eq. 9 and eq. 10 together.

    Eq. 9, ``tan(alpha) = g r_m / v^2``, and eq. 10, ``r_m = r_wh - L_m cos(alpha)``, are
    written in curvature and in the lean from the vertical, ``lean = pi/2 - alpha``::

        g sin(lean) (1 - L_m kappa sin(lean)) - v^2 kappa cos(lean) = 0

    which is regular on a straight (``kappa = 0`` gives ``lean = 0``) and at rest. Newton's
    method starts from the point-mass lean ``atan(v^2 kappa / g)`` (the solution for
    ``L_m = 0``) and takes ``iterations`` steps (:data:`LEAN_NEWTON_ITERATIONS` by default), a
    fixed count so the result is also a smooth CasADi expression. With three the residual is
    at round-off for every speed and radius a velodrome has (tested for 5-25 m/s and radii
    15-60 m).

    Parameters
    ----------
    speed : float, array or casadi.SX
        Centre-of-mass speed v [m/s].
    wheel_curvature : float, array or casadi.SX
        Curvature of the wheels' path, 1/r_wh [1/m], >= 0.
    com_height : float or casadi.SX
        L_m [m]; ``L_m * kappa`` must stay below 1.
    iterations : int, optional
        Newton steps, >= 0; None takes :data:`LEAN_NEWTON_ITERATIONS` (the optimiser's). The
        simulator's models take their lean from :func:`lean_solution` instead.

    Returns
    -------
    float, array or casadi.SX
        alpha [rad], pi/2 when upright.
    """
    b = backend(speed, wheel_curvature, com_height)
    centripetal = speed**2 * wheel_curvature
    lean = b.atan(centripetal / GRAVITY)
    for _ in range(LEAN_NEWTON_ITERATIONS if iterations is None else iterations):
        s, c = b.sin(lean), b.cos(lean)
        tilt = com_height * wheel_curvature
        residual = GRAVITY * s * (1 - tilt * s) - centripetal * c
        slope = GRAVITY * c * (1 - 2 * tilt * s) + centripetal * s
        lean = lean - residual / slope
    return math.pi / 2 - lean


def lean_solution(
    speed: Numeric, wheel_curvature: Numeric, com_height: Numeric, iterations: int | None = None
) -> tuple[Numeric, Numeric, Numeric]:
    """``(alpha, cos(alpha), sin(alpha))``: :func:`tipping_angle` with its sines by identities.

    The same Newton steps from the same point-mass guess ``atan(x)``, ``x = v^2 kappa / g``,
    but no sine or cosine is taken of an iterate. The guess's are ``x / r`` and ``1 / r``
    (``r = sqrt(1 + x^2)``), at which the residual is ``-g L_m kappa sin^2`` exactly, so
    the first step is ``L_m kappa x^2 / (r^3 - 2 L_m kappa x)``; each step's sine and cosine
    are the last ones rotated by the step, whose own are Taylor series (:func:`_rotated`).
    ``alpha`` equals :func:`tipping_angle`'s to round-off (within 1e-13 rad over 0-25 m/s,
    radii 15-60 m, L_m 0.3-1.1 m), and the cosine and sine that eq. 3 and eq. 10-11 need
    come with it: one ``atan`` (which no step waits for) and one ``sqrt`` instead of an
    ``atan`` and a ``sin`` and a ``cos`` for each step and for the result. The simulator's
    roll-outs use it (:func:`pacing.model.dynamics.build_model` with a count of steps).
    """
    b = backend(speed, wheel_curvature, com_height)
    centripetal = speed**2 * wheel_curvature
    x = centripetal * (1 / GRAVITY)
    lean = b.atan(x)
    tilt = com_height * wheel_curvature
    steps = LEAN_NEWTON_ITERATIONS if iterations is None else iterations
    r = b.sqrt(1 + x * x)
    s, c = x / r, 1 / r
    for i in range(steps):
        if i == 0:  # at the guess, in closed form
            step = (tilt * x * x) / (2 * tilt * x - r * r * r)
        else:
            residual = GRAVITY * s * (1 - tilt * s) - centripetal * c
            slope = GRAVITY * c * (1 - 2 * tilt * s) + centripetal * s
            step = residual / slope
        lean = lean - step
        s, c = _rotated(s, c, step, short=i > 0 and i == steps - 1)
    return math.pi / 2 - lean, s, c


def _rotated(s: Numeric, c: Numeric, d: Numeric, short: bool = False) -> tuple[Numeric, Numeric]:
    """``(sin(a - d), cos(a - d))`` from ``s = sin(a)``, ``c = cos(a)`` and a small ``d``.

    ``sin(d)`` to ``d^9`` and ``cos(d)`` to ``d^10``. The first Newton step of
    :func:`lean_solution` moves the lean at most ``0.385 L_m kappa / (1 - 0.77 L_m kappa)``:
    0.05 rad where ``L_m kappa < 0.12`` (a 1.1 m centre of mass on a 9 m bend), 0.152 rad at
    the extreme the problem's checks allow (a 5 m bend, ``L_m`` 1.6 m: ``L_m kappa`` 0.32).
    The terms left out are below 1e-19 for ``|d| < 0.05`` and 5e-17 for ``|d| < 0.16``.
    ``short``: to ``d^3`` and ``d^4`` for a last step, of the square of the one before: at
    most 5.5e-5 rad where ``L_m kappa < 0.12`` (speeds to 60 m/s) and 1.7e-3 rad at the
    allowed extreme; the terms left out below 2e-16 for ``|d| < 1.7e-3``. Multiplications by
    constants only (no division).
    """
    d2 = d * d
    if short:
        sin_d = d * (1 - d2 * (1 / 6))
        cos_d = 1 - d2 * (0.5 - d2 * (1 / 24))
    else:
        d4 = d2 * d2
        sin_d = d * ((1 - d2 * (1 / 6)) + d4 * ((1 / 120 - d2 * (1 / 5040)) + d4 * (1 / 362880)))
        cos_d = (1 - d2 * 0.5) + d4 * (
            (1 / 24 - d2 * (1 / 720)) + d4 * (1 / 40320 - d2 * (1 / 3628800))
        )
    return s * cos_d - c * sin_d, c * cos_d + s * sin_d


def com_curvature(
    wheel_curvature: Numeric, alpha: Numeric, com_height: Numeric, cos_alpha: Numeric | None = None
) -> Numeric:
    """Curvature of the centre of mass's path, 1/r_m, from eq. 10 in curvature form.

    ``1/r_m = kappa / (1 - L_m kappa cos(alpha))``, finite on straights. ``cos_alpha`` as
    for :func:`wheel_to_com_distance_ratio`.

    Parameters
    ----------
    wheel_curvature : float, array or casadi.SX
        1/r_wh [1/m].
    alpha : float, array or casadi.SX
        Tipping angle from the horizontal [rad].
    com_height : float
        L_m [m].
    """
    ratio = wheel_to_com_distance_ratio(wheel_curvature, alpha, com_height, cos_alpha)
    return wheel_curvature * ratio


def wheel_to_com_distance_ratio(
    wheel_curvature: Numeric, alpha: Numeric, com_height: Numeric, cos_alpha: Numeric | None = None
) -> Numeric:
    """Ratio of wheel to centre-of-mass distance, x_wh / x_m = r_wh / r_m (eq. 11).

    In curvature form ``1 / (1 - L_m kappa cos(alpha))``: 1 on a straight, above 1 in a bend,
    so the wheels (and the measured speed) run faster than the centre of mass there.
    ``cos_alpha``: ``cos(alpha)`` when the caller has it (:func:`lean_solution`).

    Parameters
    ----------
    wheel_curvature : float, array or casadi.SX
        1/r_wh [1/m].
    alpha : float, array or casadi.SX
        Tipping angle from the horizontal [rad].
    com_height : float
        L_m [m].
    """
    cos = backend(wheel_curvature, alpha).cos(alpha) if cos_alpha is None else cos_alpha
    return 1 / (1 - com_height * wheel_curvature * cos)


def camber_angle_deg(alpha: Numeric, banking: Numeric, smoothing_deg: float = 0.0) -> Numeric:
    """Camber of the bicycle relative to the track, sigma = |(90 deg - alpha) - beta| (eq. 16).

    Parameters
    ----------
    alpha : float, array or casadi.SX
        Tipping angle from the horizontal [rad].
    banking : float, array or casadi.SX
        Track banking beta [rad].
    smoothing_deg : float
        With a positive value ``eps`` the absolute value is replaced by
        ``sqrt(x^2 + eps^2)``, which is differentiable where the rider's lean crosses the
        banking (in the transitions) and exceeds ``|x|`` by at most ``eps`` [deg]. The model
        uses 0.05 deg (a change of C_S below 4e-4); 0 gives eq. 16 exactly.

    Returns
    -------
    float, array or casadi.SX
        sigma [deg] (eq. 16 is defined in degrees).
    """
    b = backend(alpha, banking)
    difference = (math.pi / 2 - alpha - banking) * (180 / math.pi)
    if smoothing_deg > 0:
        return b.sqrt(difference**2 + smoothing_deg**2)
    return b.fabs(difference)


def scrub_coefficient(camber_deg: Numeric, scrub_per_degree: Numeric = SCRUB_PER_DEGREE) -> Numeric:
    """Tyre-scrub correction of rolling resistance, C_S = 1 + mu_S sigma (eq. 16).

    Parameters
    ----------
    camber_deg : float, array or casadi.SX
        Camber angle sigma [deg].
    scrub_per_degree : float
        mu_S [1/deg]; 0.0072 from the paper (C_S = 1.097 at sigma = 13.5 deg).
    """
    return 1 + scrub_per_degree * camber_deg


def slip_ratio(speed: Numeric, curvature: Numeric, banking: Numeric) -> Numeric:
    """Side-to-normal force ratio of the tyres on the banking (eq. 17).

    ``(v^2/r cos(beta) - g sin(beta)) / (v^2/r sin(beta) + g cos(beta))``. Positive values push
    the tyres up the slope, negative ones down; the tyres slip when the magnitude exceeds the
    lateral friction coefficient. The paper writes the wheel radius; pass the centre of mass's
    speed and curvature (its centripetal acceleration is what the track must supply).

    Parameters
    ----------
    speed : float, array or casadi.SX
        Speed [m/s].
    curvature : float, array or casadi.SX
        Path curvature [1/m].
    banking : float, array or casadi.SX
        Track banking beta [rad].
    """
    b = backend(speed, curvature, banking)
    centripetal = speed**2 * curvature
    side = centripetal * b.cos(banking) - GRAVITY * b.sin(banking)
    normal = centripetal * b.sin(banking) + GRAVITY * b.cos(banking)
    return side / normal


def frontal_area(height: Numeric, rider_mass: Numeric) -> Numeric:
    """Frontal area from height and mass, A = 0.0293 H^0.725 m_c^0.425 + 0.0604 (eq. 15).

    Bassett et al. (1999), quoted by the paper; it ignores riding position, so use it only when
    no measured CdA is available.

    Parameters
    ----------
    height : float
        Rider's height H [m].
    rider_mass : float
        Rider's mass m_c [kg].

    Returns
    -------
    float
        Frontal area A [m^2].
    """
    return 0.0293 * height**0.725 * rider_mass**0.425 + 0.0604
