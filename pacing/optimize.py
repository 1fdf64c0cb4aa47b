"""Optimal pacing by direct collocation over distance, solved with IPOPT.

The problem (who rides what where, :class:`pacing.problem.Problem`) is stated apart from its
transcription (:class:`Collocation`). The race is two phases sharing one model
(:func:`pacing.model.build_model`):

1. a short *start phase* in time, from rest to ``start_phase_m`` metres along the home
   straight (free duration). At rest the distance-domain equations are singular
   (``dt/ds = 1/v``); in time they are regular, and the pedal-force control keeps the
   transmitted force finite, so the standing start needs no fudge speed;
2. the *race phase* in distance, to the finish. The track is then known at every mesh point,
   the finish is a fixed point, and the knots sit on the velodrome's region boundaries and on
   every half-lap mark, so splits are mesh values.

States are speed, W' balance and time (race phase) or distance (start phase); the control is
the pedal force at every collocation point. W' balance follows the Skiba (2015)
differential model and may not go below zero; power lies between zero and the pedalling limit
at the current cadence. The objective is the finish time plus a tiny penalty on control jumps
(:attr:`Collocation.smoothing`) that removes the chattering a singular arc invites.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from pacing.collocation import (
    Collocation,
    build_mesh,
    collocation_matrices,
    knot_positions,
    lagrange_basis,
)
from pacing.energy import pedal_torque_limit
from pacing.model import (
    AUX_NAMES,
    PARAMETER_NAMES,
    build_model,
    parameter_vector,
)
from pacing.problem import Problem
from pacing.simulate import Split

EXPAND = False
"""Keep the NLP as an MX graph of mapped SX interval functions: 10x faster to build than
expanding it to one SX graph, for a solve about 3x slower per iteration (benchmarks/)."""
MU_STRATEGY = "monotone"
"""IPOPT's barrier-parameter update: "monotone" converged in 30-40 iterations on every mesh
tried, where "adaptive" sometimes wandered for hundreds."""
WARM_START_OPTIONS = {
    "warm_start_init_point": "yes",
    "mu_init": 1e-6,
    "warm_start_bound_push": 1e-9,
    "warm_start_bound_frac": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_slack_bound_frac": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
}
"""IPOPT options for a re-solve from the previous primal-dual solution."""

DENSE_POINTS = 8
"""Points per interval of :attr:`OptimalPacing.dense`."""

SERIES_KEYS = (
    "distance_m",
    "time_s",
    "power_w",
    "speed_com_mps",
    "speed_wheel_mps",
    "lean_deg",
    "w_prime_balance_j",
    "cadence_rpm",
    "power_limit_w",
)
"""Series written by :meth:`OptimalPacing.to_dict` and ``pacing optimize --csv``."""

W_SCALE = 1000.0
"""W' balance is carried in kJ inside the NLP, so all states are of order 1-100."""


@dataclass(frozen=True)
class SolverStats:
    """What IPOPT reported and how long it took."""

    status: str
    success: bool
    iterations: int
    build_s: float
    solve_s: float
    objective: float

    @property
    def wall_s(self) -> float:
        """Build plus solve wall time [s]."""
        return self.build_s + self.solve_s


@dataclass(frozen=True)
class OptimalPacing:
    """The optimal ride: finish time, splits, trajectories and solver statistics.

    ``series`` holds every quantity from the gun to the line: the states' collocation
    polynomials evaluated at :data:`DENSE_POINTS` points per interval, the pedal force
    interpolated through its collocation values, then the model at those states. ``nodes`` holds
    the same at the knots and collocation points, where the NLP imposes its constraints.
    """

    problem: Problem
    finish_time_s: float
    splits: tuple[Split, ...]
    series: dict[str, np.ndarray]
    solver: SolverStats
    warnings: tuple[str, ...] = ()
    start_phase_m: float = 0.0
    nodes: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    """The same quantities as ``series`` at the mesh knots and collocation points only:
    the values the NLP itself holds, where its constraints are imposed."""
    raw: dict = field(default_factory=dict, repr=False)

    @property
    def success(self) -> bool:
        """True if IPOPT converged."""
        return self.solver.success

    def lap_schedule(self) -> list[dict[str, float]]:
        """Target times for a coach on the line, each half lap, with its mean power and speed.

        Returns rows ``{"distance_m", "lap", "half_lap_s", "lap_s", "cumulative_s",
        "mean_power_w", "mean_speed_kmh"}``; ``lap_s`` is the time of the lap ending there
        (only on whole laps, else NaN); the means are over the half lap (power by time,
        speed as distance over time).
        """
        rows, previous_half, previous_lap, previous_d = [], 0.0, 0.0, 0.0
        lap_length = self.problem.velodrome.lap_length_m
        t, p = self.series["time_s"], self.series["power_w"]
        for split in self.splits:
            duration = split.time_s - previous_half
            inside = (t >= previous_half - 1e-9) & (t <= split.time_s + 1e-9)
            row = {
                "distance_m": split.distance_m,
                "lap": split.distance_m / lap_length,
                "half_lap_s": duration,
                "lap_s": split.time_s - previous_lap if split.lap else math.nan,
                "cumulative_s": split.time_s,
                "mean_power_w": float(np.trapezoid(p[inside], t[inside]) / duration),
                "mean_speed_kmh": (split.distance_m - previous_d) / duration * 3.6,
            }
            previous_half, previous_d = split.time_s, split.distance_m
            if split.lap:
                previous_lap = split.time_s
            rows.append(row)
        return rows

    def summary(self) -> dict[str, float | None]:
        """Headline figures of the ride a coach asks for first.

        ``mean_power_w`` (time mean), ``mean_speed_kmh``, the start's ``peak_power_w`` with
        its ``peak_time_s`` and ``peak_cadence_rpm``, ``limit_binding_s`` (how long from the
        gun power stays on the pedalling limit, to 0.1 %), ``w_prime_final_j`` and
        ``w_prime_empty_from_m`` (where less than 1 % of W' is left; None if never).
        """
        s = self.series
        t, p = s["time_s"], s["power_w"]
        peak = int(np.argmax(p))
        # On the limit: judged where the NLP imposes it, at the collocation points.
        n = self.nodes
        at_limit = n["power_w"] >= 0.999 * n["power_limit_w"]
        at_limit[0] = True
        off = np.flatnonzero(~at_limit)
        w = s["w_prime_balance_j"]
        empty = np.flatnonzero(w < 0.01 * self.problem.rider.w_prime_j)
        return {
            "mean_power_w": float(np.trapezoid(p, t) / self.finish_time_s),
            "mean_speed_kmh": self.problem.event.distance_m / self.finish_time_s * 3.6,
            "peak_power_w": float(p[peak]),
            "peak_time_s": float(t[peak]),
            "peak_cadence_rpm": float(s["cadence_rpm"][peak]),
            "limit_binding_s": float(n["time_s"][off[0]] if off.size else t[-1]),
            "w_prime_final_j": float(w[-1]),
            "w_prime_empty_from_m": float(s["distance_m"][empty[0]]) if empty.size else None,
        }

    def power_against_time(self) -> tuple[np.ndarray, np.ndarray]:
        """Optimal power [W] against time [s], densely sampled, for replay in a simulator.

        Within each interval the states are the collocation polynomials, sampled at
        :data:`DENSE_POINTS` points per interval, and the pedal force is the polynomial
        through its collocation values and the previous interval's last one.
        """
        return self.series["time_s"], self.series["power_w"]

    def to_dict(self) -> dict:
        """JSON-ready summary: finish time, lap splits, series and solver status."""
        return {
            "problem": self.problem.name,
            "finish_time_s": self.finish_time_s,
            "summary": self.summary(),
            "splits": [
                {"distance_m": s.distance_m, "time_s": s.time_s} for s in self.splits if s.lap
            ],
            "half_lap_splits": [
                {"distance_m": s.distance_m, "time_s": s.time_s} for s in self.splits
            ],
            "schedule": self.lap_schedule(),
            "series": {k: self.series[k].tolist() for k in SERIES_KEYS},
            "solver": {
                "status": self.solver.status,
                "success": self.solver.success,
                "iterations": self.solver.iterations,
                "wall_s": self.solver.wall_s,
                "build_s": self.solver.build_s,
                "solve_s": self.solver.solve_s,
            },
            "warnings": list(self.warnings),
        }


def default_start_phase_m(problem: Problem) -> float:
    """Length of the start phase [m]: 10 m, or less so it ends on the home straight."""
    return min(10.0, 0.8 * problem.velodrome.straight_length_m / 2)


class PacingOptimizer:
    """A built NLP for one race structure, solvable for any parameter values.

    Building (symbolic NLP, IPOPT set-up) is done once; :meth:`solve` can then be called for
    problems that differ in any model parameter (mass, CdA, air, CP, W', gear, geometry),
    warm-started from the previous solution. A different event distance or lap length needs
    a new optimiser.
    """

    def __init__(
        self,
        problem: Problem,
        method: Collocation | None = None,
        *,
        verbose: bool = False,
        track: ca.Function | None = None,
    ):
        """Build the NLP.

        Parameters
        ----------
        problem : Problem
            The race to optimise; its event and lap length fix the mesh.
        method : Collocation, optional
            Discretisation and solver settings.
        verbose : bool
            Print IPOPT's iterations.
        track : casadi.Function, optional
            ``(s, p) -> [kappa, beta]`` replacing the velodrome's curvature and banking, for
            studies on another course (a straight, say); the mesh still follows the
            velodrome's regions.
        """
        self.method = method or Collocation()
        self.track = track if track is not None else build_model().track
        self.template = problem
        self.verbose = verbose
        self.start_m = (
            self.method.start_phase_m
            if self.method.start_phase_m is not None
            else default_start_phase_m(problem)
        )
        if problem.event.standing_start and not 0 < self.start_m < (
            problem.velodrome.straight_length_m / 2
        ):
            half = problem.velodrome.straight_length_m / 2
            raise ValueError(
                f"collocation.start_phase_m must be in (0, {half:.2f}) m "
                f"(on the home straight), got {self.start_m!r}"
            )
        self.fatigue = problem.rider.power_limit_falls_with_w_prime
        self._previous = None
        t0 = time.perf_counter()
        self._build(problem)
        self.build_s = time.perf_counter() - t0

    # ----------------------------------------------------------------------------------------
    def _build(self, problem: Problem) -> None:
        m = self.method
        tau, cmat, dvec = collocation_matrices(m.degree, m.scheme)
        self._tau = tau
        d = m.degree
        standing = problem.event.standing_start
        start_m = self.start_m if standing else 0.0
        self.mesh = build_mesh(problem, m, start_m)
        n2 = len(self.mesh.recipes) - 1
        n1 = m.start_intervals if standing else 0
        self.n1, self.n2 = n1, n2
        # Start-phase intervals grow geometrically (last 4x the first): finest at the gun.
        grading = np.geomspace(1.0, 4.0, n1) if n1 else np.zeros(0)
        self._start_fractions = grading / grading.sum() if n1 else grading
        np_ = len(PARAMETER_NAMES)
        p = ca.MX.sym("p", np_)
        q = {name: p[i] for i, name in enumerate(PARAMETER_NAMES)}

        race_int, start_int = self._interval_functions(tau, cmat, dvec)

        # ---- decision variables --------------------------------------------------------------
        blocks: list[tuple[str, ca.MX]] = []

        def var(name, rows, cols=1):
            sym = ca.MX.sym(name, rows, cols)
            blocks.append((name, sym))
            return sym

        x2 = var("X2", 3, n2 + 1)
        xc2 = var("XC2", 3, d * n2)
        u2 = var("U2", 1, d * n2)
        if standing:
            t1 = var("T1", 1)
            x1 = var("X1", 3, n1 + 1)
            xc1 = var("XC1", 3, d * n1)
            u1 = var("U1", 1, d * n1)
        self._blocks = [(name, sym.shape) for name, sym in blocks]
        w = ca.vertcat(*[ca.vec(sym) for _, sym in blocks])

        # ---- race phase ----------------------------------------------------------------------
        knots = knot_positions(
            self.mesh, q["lap_length_m"], q["bend_radius_m"], q["transition_length_m"]
        )
        knots = ca.vertcat(*knots)
        h2 = ca.reshape(knots[1:] - knots[:-1], 1, n2)
        s_col = ca.repmat(ca.reshape(knots[:-1], 1, n2), d, 1) + ca.mtimes(
            ca.DM(tau[1:]).reshape((d, 1)), h2
        )
        s_col = ca.reshape(s_col, 1, d * n2)  # column-major: interval by interval
        trk = self.track.map(d * n2)(s_col, p)
        race_map = race_int.map(n2)
        res2, xend2, lim2 = race_map(x2[:, :-1], xc2, u2, h2, trk, ca.repmat(p, 1, n2))
        g, lbg, ubg = [], [], []

        def add(expr, lo, hi):
            expr = ca.vec(expr)
            g.append(expr)
            lbg.append(np.full(expr.shape[0], lo))
            ubg.append(np.full(expr.shape[0], hi))

        add(res2, 0.0, 0.0)
        add(xend2 - x2[:, 1:], 0.0, 0.0)
        add(lim2, -np.inf, 0.0)

        # ---- start phase ---------------------------------------------------------------------
        if standing:
            h1 = ca.reshape(t1 * ca.DM(self._start_fractions), 1, n1)
            start_map = start_int.map(n1)
            res1, xend1, lim1 = start_map(
                x1[:, :-1], xc1, u1, h1, ca.DM.zeros(2, d * n1), ca.repmat(p, 1, n1)
            )
            add(res1, 0.0, 0.0)
            add(xend1 - x1[:, 1:], 0.0, 0.0)
            add(lim1, -np.inf, 0.0)
            # Initial state: at rest on the line with a full W'.
            add(x1[:, 0] - ca.vertcat(0, 0, q["w_prime_j"] / W_SCALE), 0.0, 0.0)
            # Link: the start phase ends start_m along the track; time, speed, W' carry over.
            add(x1[0, -1] - self.start_m, 0.0, 0.0)
            add(x2[:, 0] - ca.vertcat(t1, x1[1, -1], x1[2, -1]), 0.0, 0.0)
        else:
            v_start = problem.event.start_speed_mps
            add(x2[:, 0] - ca.vertcat(0, v_start, q["w_prime_j"] / W_SCALE), 0.0, 0.0)
        # Smoothing: eps * integral of (dF/ds)^2 over the race phase, from differences between
        # successive collocation points, so its size does not depend on the mesh.
        nominal = np.asarray(
            knot_positions(
                self.mesh,
                problem.velodrome.lap_length_m,
                problem.velodrome.bend_radius_m,
                problem.velodrome.transition_length_m,
            )
        )
        points = (nominal[:-1, None] + np.diff(nominal)[:, None] * tau[None, 1:]).ravel()
        spacing = np.diff(points)
        jumps = u2[1:] - u2[:-1]
        objective = x2[0, -1] + m.smoothing * ca.sum2(jumps**2 / ca.DM(spacing).T)

        nlp = {"x": w, "p": p, "f": objective, "g": ca.vertcat(*g)}
        options = {
            "expand": EXPAND,
            "print_time": False,
            "ipopt": {
                "tol": m.tolerance,
                "max_iter": m.max_iterations,
                "print_level": 5 if self.verbose else 0,
                "sb": "yes",
                "mu_strategy": MU_STRATEGY,
            },
        }
        self.solver = ca.nlpsol("pacing", "ipopt", nlp, options)
        warm = {**options, "ipopt": {**options["ipopt"], **WARM_START_OPTIONS}}
        self._warm_solver = ca.nlpsol("pacing_warm", "ipopt", nlp, warm)
        self.lbg = np.concatenate(lbg)
        self.ubg = np.concatenate(ubg)
        self._knots_fn = ca.Function("knots", [p], [knots])
        self.standing = standing

    def _interval_functions(self, tau, cmat, dvec) -> tuple[ca.Function, ca.Function]:
        """Collocation residuals of one interval, race phase (in distance) and start (in time).

        Each maps ``(x0, xc, u, h, track, p)`` (interval-start state, states and pedal force at
        the collocation points, interval length, track at the points, parameters) to the
        collocation residuals, the interval-end state and the pedalling-limit constraints.
        The start phase reads the track from its distance state instead.
        """
        model = build_model()
        d = self.method.degree
        np_ = len(PARAMETER_NAMES)
        xs = ca.SX.sym("x", 3)  # race phase: [t, v, w_kJ]; start phase: [s, v, w_kJ]
        us = ca.SX.sym("u")
        ks = ca.SX.sym("track", 2)
        ps = ca.SX.sym("p", np_)
        qs = {name: ps[i] for i, name in enumerate(PARAMETER_NAMES)}
        w_j = xs[2] * W_SCALE
        xdot, v_wheel, aux = model.dynamics(ca.vertcat(xs[1], w_j), us, ks, ps)
        p_leg = aux[AUX_NAMES.index("power_limit_w")]
        f_leg = aux[AUX_NAMES.index("force_limit_n")]
        limits = [us - f_leg]
        if self.fatigue:
            frac = w_j / qs["w_prime_j"]
            limits.append(us * xs[1] - (p_leg * frac + qs["cp_w"] * (1 - frac)))
        limits = ca.vertcat(*limits)
        rate_time = ca.vertcat(v_wheel, xdot[0], xdot[1] / W_SCALE)  # d[s, v, w]/dt
        rate_dist = ca.vertcat(1 / v_wheel, xdot[0] / v_wheel, xdot[1] / W_SCALE / v_wheel)
        f_time = ca.Function("f_time", [xs, us, ks, ps], [rate_time, limits])
        f_dist = ca.Function("f_dist", [xs, us, ks, ps], [rate_dist, limits])

        def interval_function(name, rate, with_track_from_state):
            x0 = ca.SX.sym("x0", 3)
            xc = ca.SX.sym("xc", 3, d)
            u = ca.SX.sym("u", 1, d)
            h = ca.SX.sym("h")
            tr = ca.SX.sym("tr", 2, d)
            pp = ca.SX.sym("p", np_)
            pts = ca.horzcat(x0, xc)
            residuals, lims = [], []
            for r in range(1, d + 1):
                slope = sum(cmat[j, r] * pts[:, j] for j in range(d + 1))
                trk = self.track(pts[0, r], pp) if with_track_from_state else tr[:, r - 1]
                rate_r, lim_r = rate(pts[:, r], u[r - 1], trk, pp)
                residuals.append(slope - h * rate_r)
                lims.append(lim_r)
            x_end = sum(dvec[j] * pts[:, j] for j in range(d + 1))
            return ca.Function(
                name,
                [x0, xc, u, h, tr, pp],
                [ca.vertcat(*residuals), x_end, ca.vertcat(*lims)],
            )

        return (
            interval_function("race_interval", f_dist, False),
            interval_function("start_interval", f_time, True),
        )

    def _start_knots(self, duration: float) -> np.ndarray:
        """Start-phase knot times [s] for a start phase lasting ``duration``."""
        return np.concatenate([[0.0], np.cumsum(self._start_fractions)]) * duration

    # ----------------------------------------------------------------------------------------
    def _unpack(self, vector) -> dict[str, np.ndarray]:
        vector = np.asarray(vector, dtype=float).ravel()
        out, k = {}, 0
        for name, (rows, cols) in self._blocks:
            size = rows * cols
            out[name] = vector[k : k + size].reshape((rows, cols), order="F")
            k += size
        return out

    def _pack(self, parts: dict[str, np.ndarray]) -> np.ndarray:
        return np.concatenate(
            [np.asarray(parts[name], float).reshape(-1, order="F") for name, _ in self._blocks]
        )

    def _bounds(self, problem: Problem):
        lo = {name: np.full(shape, -np.inf) for name, shape in self._blocks}
        hi = {name: np.full(shape, np.inf) for name, shape in self._blocks}
        w0 = problem.rider.w_prime_j / W_SCALE
        for prefix in ("X2", "XC2"):
            lo[prefix][1, :] = 1.0  # speed stays positive over the race phase
            hi[prefix][1, :] = 40.0
            lo[prefix][2, :] = 0.0  # W' balance never below zero
            hi[prefix][2, :] = 1.01 * w0
            lo[prefix][0, :] = 0.0
        # Pedal force: from zero to a little above the isometric limit (at zero cadence).
        f_max = 1.5 * float(
            pedal_torque_limit(0.0, problem.rider.peak_power_w, problem.rider.optimal_cadence_rpm)
        )
        f_max *= 2 * math.pi / problem.bike.development_m
        lo["U2"][:] = 0.0
        hi["U2"][:] = f_max
        if self.standing:
            for prefix in ("X1", "XC1"):
                lo[prefix][1, :] = 0.0
                hi[prefix][1, :] = 40.0
                lo[prefix][2, :] = 0.0
                hi[prefix][2, :] = 1.01 * w0
                lo[prefix][0, :] = 0.0
                hi[prefix][0, :] = self.start_m * 1.5
            lo["U1"][:] = 0.0
            hi["U1"][:] = f_max
            lo["T1"][:] = 0.2
            hi["T1"][:] = 30.0
        return self._pack(lo), self._pack(hi)

    def _initial_guess(self, problem: Problem) -> np.ndarray:
        """A feasible-looking ride: accelerate over the start, then even speed and W' use."""
        knots = np.asarray(self._knots_fn(parameter_vector(problem.parameters()))).ravel()
        d, tau = self.method.degree, self._tau
        cruise = 16.0
        force = 35.0
        parts = {}
        t_start = 0.0
        if self.standing:
            a0 = 1.5
            t_start = math.sqrt(2 * self.start_m / a0)
            tk = self._start_knots(t_start)
            tc = (tk[:-1, None] + np.diff(tk)[:, None] * tau[None, 1:]).ravel()

            def start_state(t):
                return np.vstack(
                    [0.5 * a0 * t**2, a0 * t, np.full_like(t, problem.rider.w_prime_j / W_SCALE)]
                )

            parts["T1"] = np.array([[t_start]])
            parts["X1"] = start_state(tk)
            parts["XC1"] = start_state(tc)
            parts["U1"] = np.full((1, d * self.n1), 150.0)
        v_entry = (
            math.sqrt(2 * 1.5 * self.start_m)
            if self.standing
            else max(problem.event.start_speed_mps, 1.0)
        )
        finish = problem.event.distance_m
        span = finish - knots[0]

        def race_state(s):
            rel = (s - knots[0]) / span
            v = cruise + (v_entry - cruise) * np.exp(-(s - knots[0]) / 60.0)
            t = t_start + (s - knots[0]) / cruise + 5.0 * (1 - np.exp(-(s - knots[0]) / 60.0))
            wbal = problem.rider.w_prime_j / W_SCALE * (1 - 0.9 * rel)
            return np.vstack([t, v, wbal])

        sc = (knots[:-1, None] + np.diff(knots)[:, None] * tau[None, 1:]).ravel()
        parts["X2"] = race_state(knots)
        parts["XC2"] = race_state(sc)
        parts["U2"] = np.full((1, d * self.n2), force)
        return self._pack(parts)

    # ----------------------------------------------------------------------------------------
    def check_compatible(self, problem: Problem) -> None:
        """Raise ValueError if ``problem`` needs a different mesh than this optimiser's."""
        t, p = self.template, problem
        same = (
            t.event == p.event
            and t.velodrome.lap_length_m == p.velodrome.lap_length_m
            and t.rider.power_limit_falls_with_w_prime == p.rider.power_limit_falls_with_w_prime
        )
        if not same:
            raise ValueError(
                "this optimiser was built for another event, lap length or power-limit model; "
                "build a new PacingOptimizer"
            )
        if p.event.standing_start and self.start_m >= p.velodrome.straight_length_m / 2:
            raise ValueError(
                f"the start phase ({self.start_m:g} m) no longer lies on the home straight "
                f"({p.velodrome.straight_length_m / 2:.2f} m); build a new PacingOptimizer"
            )

    def solve(self, problem: Problem | None = None, *, warm_start: bool = True) -> OptimalPacing:
        """Solve for ``problem`` (default: the one built for), warm-started if possible."""
        problem = problem or self.template
        self.check_compatible(problem)
        pvec = parameter_vector(problem.parameters())
        lbx, ubx = self._bounds(problem)
        args = {"p": pvec, "lbx": lbx, "ubx": ubx, "lbg": self.lbg, "ubg": self.ubg}
        solver = self.solver
        if warm_start and self._previous is not None:
            solver = self._warm_solver
            args["x0"] = np.clip(self._previous["x"], lbx, ubx)
            args["lam_x0"] = self._previous["lam_x"]
            args["lam_g0"] = self._previous["lam_g"]
        else:
            args["x0"] = np.clip(self._initial_guess(problem), lbx, ubx)
        t0 = time.perf_counter()
        sol = solver(**args)
        solve_s = time.perf_counter() - t0
        stats = solver.stats()
        raw = {k: np.asarray(v).ravel() for k, v in sol.items()}
        status = str(stats.get("return_status", "unknown"))
        success = bool(stats.get("success", False))
        if success:
            self._previous = raw
        solver_stats = SolverStats(
            status=status,
            success=success,
            iterations=int(stats.get("iter_count", -1)),
            build_s=self.build_s,
            solve_s=solve_s,
            objective=float(raw["f"][0]),
        )
        return self._result(problem, pvec, raw, solver_stats)

    # ----------------------------------------------------------------------------------------
    def _dense(self, parts, knots) -> tuple[np.ndarray, ...]:
        """Time, distance, speed, W' and force from the collocation polynomials.

        :data:`DENSE_POINTS` points per interval (its start included), in ride order.
        """
        d, tau = self.method.degree, self._tau
        fine = np.linspace(0.0, 1.0, DENSE_POINTS + 1)[:-1]
        state_basis = lagrange_basis(tau, fine)  # (d+1) x points

        def phase(x_knots, x_col, u, start, step):
            n = x_knots.shape[1] - 1
            out = []
            previous = u[0, 0]
            for k in range(n):
                pts = np.hstack([x_knots[:, k : k + 1], x_col[:, k * d : (k + 1) * d]])
                # The pedal force exists at the collocation points only. Through them and the
                # previous interval's last value at the interval's start, the polynomial
                # interpolates on [0, 1] (never extrapolates): on Radau points the previous
                # value is the force at this very point, the knot.
                values = np.concatenate([[previous], u[0, k * d : (k + 1) * d]])
                previous = values[-1]
                out.append((start[k] + step[k] * fine, pts @ state_basis, values @ state_basis))
            return out, x_knots[:, -1:], u[0, -1]

        pieces = []
        if self.standing:
            tk = self._start_knots(float(parts["T1"][0, 0]))
            chunks, _, _ = phase(parts["X1"], parts["XC1"], parts["U1"], tk[:-1], np.diff(tk))
            for times, states, force in chunks:
                pieces.append((times, states[0], states[1], states[2], force))
        chunks, last, last_force = phase(
            parts["X2"], parts["XC2"], parts["U2"], knots[:-1], np.diff(knots)
        )
        for dist, states, force in chunks:
            pieces.append((states[0], dist, states[1], states[2], force))
        pieces.append((last[0], np.array([knots[-1]]), last[1], last[2], np.array([last_force])))
        time_s, dist, speed, w_kj, force = (
            np.concatenate([p[i] for p in pieces]) for i in range(5)
        )
        return time_s, dist, speed, w_kj * W_SCALE, force

    def _quantities(
        self, time_s, dist, speed, wbal, force, pvec, *, clip=False
    ) -> dict[str, np.ndarray]:
        """Every reported quantity along the ride, from the model at the given states.

        With ``clip`` the force is held to the pedalling limit, which the NLP imposes at the
        collocation points only (between them an interpolated force can pass it by a few W).
        """
        model = build_model()
        tracks = np.asarray(self.track.map(dist.size)(dist[None, :], pvec))
        xs = np.vstack([speed, wbal])
        _, vw, aux = model.dynamics.map(dist.size)(xs, force[None, :], tracks, pvec)
        aux = np.asarray(aux)
        if clip:
            force = np.minimum(force, aux[AUX_NAMES.index("force_limit_n")])
        out = {
            "distance_m": dist,
            "time_s": time_s,
            "power_w": np.maximum(force * speed, 0.0),
            "force_n": force,
            "speed_com_mps": speed,
            "speed_wheel_mps": np.asarray(vw).ravel(),
            "lean_deg": 90 - np.degrees(aux[AUX_NAMES.index("alpha_rad")]),
            "w_prime_balance_j": wbal,
            "banking_deg": np.degrees(tracks[1]),
        }
        for name in (
            "camber_deg",
            "drag_n",
            "rolling_n",
            "slip_ratio",
            "cadence_rpm",
            "power_limit_w",
        ):
            out[name] = aux[AUX_NAMES.index(name)]
        return out

    def _result(self, problem, pvec, raw, stats) -> OptimalPacing:
        parts = self._unpack(raw["x"])
        d, tau = self.method.degree, self._tau
        knots = np.asarray(self._knots_fn(pvec)).ravel()

        def ordered(x_knots, x_col, pos_knots, pos_col, u):
            """Interleave knot and collocation values in ride order.

            Radau's last collocation point is the interval's end, so it appears once.
            """
            n = x_knots.shape[1] - 1
            cols, pos, ctrl = [x_knots[:, :1]], [pos_knots[:1]], [u[:, :1]]
            keep = tau[1:] < 1 - 1e-12
            for k in range(n):
                block = x_col[:, k * d : (k + 1) * d]
                bpos = pos_col[k * d : (k + 1) * d]
                cols += [block[:, keep], x_knots[:, k + 1 : k + 2]]
                pos += [bpos[keep], pos_knots[k + 1 : k + 2]]
                uk = u[:, k * d : (k + 1) * d]
                ctrl += [uk[:, keep], uk[:, -1:]]
            return np.hstack(cols), np.concatenate(pos), np.hstack(ctrl).ravel()

        s_col = (knots[:-1, None] + np.diff(knots)[:, None] * tau[None, 1:]).ravel()
        x2, s2, f2 = ordered(parts["X2"], parts["XC2"], knots, s_col, parts["U2"])
        time_s, speed, wbal, dist, force = x2[0], x2[1], x2[2] * W_SCALE, s2, f2
        if self.standing:
            tk = self._start_knots(float(parts["T1"][0, 0]))
            tc = (tk[:-1, None] + np.diff(tk)[:, None] * tau[None, 1:]).ravel()
            x1, t1s, f1 = ordered(parts["X1"], parts["XC1"], tk, tc, parts["U1"])
            # The start's first control value applies from the gun; drop the duplicate link.
            time_s = np.concatenate([t1s, time_s[1:]])
            dist = np.concatenate([x1[0], dist[1:]])
            speed = np.concatenate([x1[1], speed[1:]])
            wbal = np.concatenate([x1[2] * W_SCALE, wbal[1:]])
            force = np.concatenate([f1, force[1:]])
        nodes = self._quantities(time_s, dist, speed, wbal, force, pvec)
        series = self._quantities(*self._dense(parts, knots), pvec, clip=True)
        splits = tuple(
            Split(float(knots[i]), float(parts["X2"][0, i]), flag)
            for i, flag in zip(self.mesh.lap_marks, self.mesh.lap_flags, strict=True)
        )
        notes = []
        if not stats.success:
            notes.append(f"solver did not converge: {stats.status}")
            warnings.warn(
                f"optimisation failed ({stats.status}); the result is the last iterate",
                RuntimeWarning,
                stacklevel=3,
            )
        slip = np.abs(nodes["slip_ratio"]) > problem.bike.lateral_friction
        if np.any(slip):
            first = float(dist[np.argmax(slip)])
            msg = (
                f"tyre slips at s = {first:.0f} m: side/normal force "
                f"{np.max(np.abs(nodes['slip_ratio'])):.2f} > {problem.bike.lateral_friction:g}"
            )
            notes.append(msg)
            warnings.warn(msg, RuntimeWarning, stacklevel=3)
        return OptimalPacing(
            problem=problem,
            nodes=nodes,
            finish_time_s=float(parts["X2"][0, -1]),
            splits=splits,
            series=series,
            solver=stats,
            warnings=tuple(notes),
            start_phase_m=self.start_m if self.standing else 0.0,
            raw={**raw, "parameters": pvec},
        )


def optimize(
    problem: Problem, method: Collocation | None = None, *, verbose: bool = False
) -> OptimalPacing:
    """Find the pacing that finishes ``problem``'s event soonest.

    Parameters
    ----------
    problem : Problem
        Rider, bike, venue and event.
    method : Collocation, optional
        Discretisation and solver settings (default :class:`Collocation()`).
    verbose : bool
        Print IPOPT's iterations.

    Returns
    -------
    OptimalPacing
        The result; check ``result.success`` (a failed solve warns and returns the last
        iterate).
    """
    return PacingOptimizer(problem, method, verbose=verbose).solve()
