"""Transcription: an optimal-control statement as an NLP on a collocation mesh.

:class:`Transcription` turns any optimal-control statement
(:class:`pacing.optimal.ocp.OptimalControlProblem`, phases in time or in distance) into an NLP
with the method of :class:`pacing.optimal.collocation.Collocation`, on the mesh of
:mod:`pacing.optimal.mesh` for a distance-domain phase, and reads its solution back as
:class:`PhaseTrajectory` objects (at the collocation nodes, or dense from the polynomials).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np
import numpy.typing as npt

from pacing.model.dynamics import PARAMETER_NAMES
from pacing.optimal.collocation import Collocation, collocation_matrices, lagrange_basis
from pacing.optimal.mesh import Mesh, build_mesh, knot_positions
from pacing.optimal.ocp import OptimalControlProblem, Phase, PhaseEnds
from pacing.problem import Problem

__all__ = ["FREE_BLOCK", "PhaseMesh", "PhaseTrajectory", "Transcription"]


FREE_BLOCK = "free"
"""Name of the NLP's block of free parameters (:attr:`OptimalControlProblem.free_parameters`),
after every phase's variables."""


@dataclass(frozen=True)
class PhaseMesh:
    """One phase on the mesh: its intervals and where its decision variables sit."""

    phase: Phase
    intervals: int
    mesh: Mesh | None
    """Knot recipes of a distance-domain phase (None in time)."""
    fractions: np.ndarray | None
    """Interval lengths of a time-domain phase as shares of its duration (None in distance)."""


@dataclass(frozen=True)
class PhaseTrajectory:
    """A phase's solution at points in ride order: independent variable, states, control."""

    phase: Phase
    sigma: np.ndarray
    states: np.ndarray
    control: np.ndarray


class Transcription:
    """An optimal-control statement as an NLP on a collocation mesh.

    Each phase gets states at its knots (``X``) and collocation points (``XC``), a control at
    the collocation points (``U``) and, if its end is free, that end (``END``). Collocation
    residuals, continuity and path constraints are one interval function mapped over the
    intervals (``Function.map``). The NLP is symbolic in the model parameters ``p``: a
    distance phase's knots are expressions of the track geometry, so the multipliers of
    ``p`` give the optimum's derivatives.

    Attributes
    ----------
    nlp : dict
        ``{"x", "p", "f", "g"}`` for :func:`casadi.nlpsol`.
    derivative_nlp : dict
        The same NLP, its interval functions told which of their inputs do not depend on
        ``x`` (``is_diff_in``: the track, the interval lengths of a distance phase, the
        parameters without free ones): the same values and the same derivatives with
        respect to ``x``, from generated code a quarter the size (:func:`_told_inputs`); its
        derivatives with respect to ``p`` leave out the intervals, so it serves the Hessian
        and the constraints' Jacobian only (:mod:`pacing.optimal.nlp_cache`), never ``lam_p``.
    lbg, ubg : numpy.ndarray
        Bounds of ``g``.
    phases : tuple of PhaseMesh
    """

    def __init__(self, ocp: OptimalControlProblem, method: Collocation):
        self.method = method
        self.tau, *self._matrices = collocation_matrices(method.degree, method.scheme)
        self.phases = tuple(self._lay_out(phase, ocp.problem) for phase in ocp.phases)
        self.names = ocp.parameter_names  # the model's, or a statement's own
        p = ca.MX.sym("p", len(self.names))
        self.free = tuple(ocp.free_parameters)
        free = ca.MX.sym("free", len(self.free))
        pq = _substituted(p, free, self.free, self.names)  # the free parameters in place
        q = {name: pq[i] for i, name in enumerate(self.names)}
        self._blocks: list[tuple[str, tuple[int, int]]] = []
        self._maps: dict[tuple, tuple[ca.Function, ca.Function]] = {}
        self._g: list[tuple[ca.MX, float, float]] = []
        self.g_blocks: list[tuple[str, tuple[int, int]]] = []
        """The constraints ``g`` in order, as ``(name, (rows, cols))`` blocks (column-major):
        ``"<phase>.res"``, ``".cont"``, ``".path"`` per phase, then each boundary condition."""
        self._g_told: list[ca.MX] = []  # the same constraints from :func:`_told_inputs`
        symbols: list[ca.MX] = []
        knots: dict[str, ca.MX] = {}
        ends: dict[str, PhaseEnds] = {}
        penalty: ca.MX | float = 0
        controls: dict[str, ca.MX] = {}
        for pm in self.phases:  # in ride order, in the NLP as in the statement
            x, xc, u, end = self._variables(pm, symbols)
            controls[pm.phase.name] = u
            knots[pm.phase.name], h = self._knots(pm, p, end)  # the mesh: never free
            variables = ca.vertcat(*[ca.vec(s) for s in symbols], free)
            args = (x, xc, u, knots[pm.phase.name], h, pq, variables)
            self._collocate(pm, ocp.track, *args)
            ends[pm.phase.name] = PhaseEnds(x[:, 0], x[:, -1], knots[pm.phase.name][0], end)
            penalty += self._smoothing(pm, u, ocp.problem)
        penalty += self._joins(ocp, controls)
        if self.free:  # last, so the phases' variables lead as in a statement without them
            symbols.append(free)
            self._blocks.append((FREE_BLOCK, (len(self.free), 1)))
        for constraint in ocp.boundary:
            expr = constraint.expression(ends, q)
            self._add(expr, constraint.lower, constraint.upper, name=constraint.name)
        self.nlp = {
            "x": ca.vertcat(*[ca.vec(s) for s in symbols]),
            "p": p,
            "f": ocp.objective(ends, q) + penalty,
            "g": ca.vertcat(*[ca.vec(e) for e, _, _ in self._g]),
        }
        self.derivative_nlp = {**self.nlp, "g": ca.vertcat(*self._g_told)}
        self.lbg = np.concatenate([np.broadcast_to(lo, e.shape[0]) for e, lo, _ in self._g])
        self.ubg = np.concatenate([np.broadcast_to(hi, e.shape[0]) for e, _, hi in self._g])
        self._distance_knots = {
            pm.phase.name: ca.Function("knots", [p], [knots[pm.phase.name]])
            for pm in self.phases
            if pm.mesh is not None
        }
        del self._g, self._g_told

    # ---- building ----------------------------------------------------------------------------
    def _lay_out(self, phase: Phase, problem: Problem) -> PhaseMesh:
        if phase.domain == "distance":
            mesh = build_mesh(problem, self.method, phase.start, phase.end, phase.mesh_span)
            return PhaseMesh(phase, len(mesh.recipes) - 1, mesh, None)
        n = phase.intervals or self.method.time_intervals
        grading = np.geomspace(1.0, phase.grading, n)
        return PhaseMesh(phase, n, None, grading / grading.sum())

    def _variables(self, pm: PhaseMesh, symbols: list) -> tuple:
        """Declare a phase's decision variables (in NLP order) and return them."""
        name, n, d, nx = pm.phase.name, pm.intervals, self.method.degree, len(pm.phase.states)

        def var(block, rows, cols=1):
            sym = ca.MX.sym(f"{name}.{block}", rows, cols)
            self._blocks.append((f"{name}.{block}", (rows, cols)))
            symbols.append(sym)
            return sym

        end = var("END", 1) if pm.phase.end is None else pm.phase.end
        return var("X", nx, n + 1), var("XC", nx, d * n), var("U", 1, d * n), end

    @staticmethod
    def _knots(pm: PhaseMesh, p: ca.MX, end) -> tuple[ca.MX, ca.MX]:
        """The phase's knots and interval lengths (a row).

        Expressions of the geometry (distance) or of the phase's end (time).
        """
        if pm.mesh is not None:
            q = {name: p[i] for i, name in enumerate(PARAMETER_NAMES)}
            lengths = (q["lap_length_m"], q["bend_radius_m"], q["transition_length_m"])
            knots = knot_positions(pm.mesh, *lengths)
            return knots, ca.reshape(knots[1:] - knots[:-1], 1, pm.intervals)
        fractions = _fractions(pm)
        shares = np.concatenate([[0.0], np.cumsum(fractions)])
        duration = end - pm.phase.start
        h = ca.reshape(duration * ca.DM(fractions), 1, pm.intervals)
        return pm.phase.start + duration * ca.DM(shares), h

    def _mapped(self, phase: Phase, track: ca.Function, n: int, differentiable: list[bool]):
        """The phase's interval function mapped over ``n`` intervals, and told its inputs.

        Phases of one rate (a long race's parts and blocks of laps) share one function, so
        the NLP's generated code holds it once, not once a phase.
        """
        key = (phase.rate, phase.distance_state, len(phase.states), track, n, tuple(differentiable))
        if key not in self._maps:
            interval = _interval_function(phase, track, self.method.degree, *self._matrices)
            self._maps[key] = (interval.map(n), _told_inputs(interval, differentiable).map(n))
        return self._maps[key]

    def _add(self, expr, lower, upper, told=None, *, name: str) -> None:
        """Constraints ``lower <= expr <= upper``; ``told``: ``expr`` from told inputs."""
        self.g_blocks.append((name, expr.shape))
        self._g.append((ca.vec(expr), lower, upper))
        self._g_told.append(ca.vec(expr if told is None else told))

    def _collocate(self, pm, track, x, xc, u, knots, h, p, variables) -> None:
        """Collocation residuals, continuity and path constraints of every interval.

        Each also as computed by the interval function told which inputs do not depend on
        the NLP's ``variables`` (:attr:`derivative_nlp`).
        """
        d, n, phase = self.method.degree, pm.intervals, pm.phase
        if phase.distance_state is None:
            at = ca.repmat(ca.reshape(knots[:-1], 1, n), d, 1) + ca.mtimes(
                ca.DM(self.tau[1:]).reshape((d, 1)), h
            )
            trk = track.map(d * n)(ca.reshape(at, 1, d * n), p)  # interval by interval
        else:
            trk = ca.DM.zeros(track.size1_out(0), d * n)  # read from the distance state
        args = (x[:, :-1], xc, u, h, trk, ca.repmat(p, 1, n))
        mapped, told_map = self._mapped(phase, track, n, [_depends(a, variables) for a in args])
        res, x_end, path = mapped(*args)
        told = told_map(*args)
        self._add(res, 0.0, 0.0, told[0], name=f"{phase.name}.res")
        self._add(x_end - x[:, 1:], 0.0, 0.0, told[1] - x[:, 1:], name=f"{phase.name}.cont")
        # ``path`` is (paths x d, n): per interval, per collocation point, every path row.
        lower, upper = np.tile(phase.path_lower, d * n), np.tile(phase.path_upper, d * n)
        self._add(path, lower, upper, told[2], name=f"{phase.name}.path")

    def _smoothing(self, pm: PhaseMesh, u: ca.MX, problem: Problem):
        """The phase's penalty ``eps * integral (du/dsigma)^2``.

        From differences between successive collocation points, so its size does not depend
        on the mesh; the spacing is the nominal one (the statement's problem), so the
        penalty's form is fixed for any parameters.
        """
        if pm.phase.smoothing == 0:
            return 0
        points = self._points(pm, self._nominal_knots(pm, problem))
        jumps = u[1:] - u[:-1]
        return pm.phase.smoothing * ca.sum2(jumps**2 / ca.DM(np.diff(points)).T)

    def _joins(self, ocp: OptimalControlProblem, controls: dict[str, ca.MX]):
        """The smoothing penalty across the statement's :attr:`smoothed_joins`."""
        penalty: ca.MX | float = 0
        meshes = {pm.phase.name: pm for pm in self.phases}
        for a, b, eps in ocp.smoothed_joins:
            first, last = (self._points(meshes[n], self._nominal_knots(meshes[n], ocp.problem))
                           for n in (b, a))  # fmt: skip
            gap = first[0] - meshes[b].phase.start + meshes[a].phase.end - last[-1]
            penalty += eps * (controls[b][0, 0] - controls[a][0, -1]) ** 2 / gap
        return penalty

    @staticmethod
    def _nominal_knots(pm: PhaseMesh, problem: Problem) -> np.ndarray:
        """A phase's knots for the statement's problem (its geometry, or its end or guess)."""
        if pm.mesh is not None:
            v = problem.velodrome
            lengths = (v.lap_length_m, v.bend_radius_m, v.transition_length_m)
            return np.asarray(knot_positions(pm.mesh, *lengths), dtype=float).ravel()
        return _time_knots(pm, None)

    def _points(self, pm: PhaseMesh, knots: np.ndarray) -> np.ndarray:
        """Collocation points of every interval, interval by interval."""
        return (knots[:-1, None] + np.diff(knots)[:, None] * self.tau[None, 1:]).ravel()

    # ---- numbers for a solve -----------------------------------------------------------------
    @property
    def intervals(self) -> dict[str, int]:
        """Intervals of each phase, by name."""
        return {pm.phase.name: pm.intervals for pm in self.phases}

    def knots(self, pm: PhaseMesh, pvec: np.ndarray, end: float | None = None) -> np.ndarray:
        """A phase's knots [s or m] for parameters ``pvec`` (and a free end's value)."""
        if pm.mesh is not None:
            return np.asarray(self._distance_knots[pm.phase.name](pvec), dtype=float).ravel()
        return _time_knots(pm, end)

    def pack(self, parts: Mapping[str, npt.ArrayLike]) -> np.ndarray:
        """The NLP's variable vector from its blocks (:meth:`unpack`'s inverse)."""
        return np.concatenate(
            [np.asarray(parts[name], float).reshape(-1, order="F") for name, _ in self._blocks]
        )

    def unpack(self, vector) -> dict[str, np.ndarray]:
        """The NLP's variable vector as blocks ``"<phase>.X"``, ``".XC"``, ``".U"``, ``".END"``."""
        vector = np.asarray(vector, dtype=float).ravel()
        out, k = {}, 0
        for name, (rows, cols) in self._blocks:
            out[name] = vector[k : k + rows * cols].reshape((rows, cols), order="F")
            k += rows * cols
        return out

    def bounds(self, ocp: OptimalControlProblem) -> tuple[np.ndarray, np.ndarray]:
        """Bounds on the variables from the statement's (the same structure, any problem)."""
        lo: dict[str, npt.ArrayLike] = {}
        hi: dict[str, npt.ArrayLike] = {}
        for pm, phase in zip(self.phases, ocp.phases, strict=True):
            name, n, d = phase.name, pm.intervals, self.method.degree
            for block, cols in (("X", n + 1), ("XC", d * n)):
                lo[f"{name}.{block}"] = np.repeat(
                    np.array(phase.state_lower)[:, None], cols, axis=1
                )
                hi[f"{name}.{block}"] = np.repeat(
                    np.array(phase.state_upper)[:, None], cols, axis=1
                )
            lo[f"{name}.U"] = np.full((1, d * n), phase.control_lower)
            hi[f"{name}.U"] = np.full((1, d * n), phase.control_upper)
            lo[f"{name}.END"], hi[f"{name}.END"] = phase.end_bounds
        lo[FREE_BLOCK] = [ocp.free_parameters[n][0] for n in self.free]
        hi[FREE_BLOCK] = [ocp.free_parameters[n][1] for n in self.free]
        return self.pack(lo), self.pack(hi)

    def initial_guess(self, ocp: OptimalControlProblem, start=None) -> np.ndarray:
        """The statement's guess at the knots and collocation points.

        ``start``: a solution vector of a statement with the same phases (and mesh), whose
        phases' variables are used instead; the free parameters start at their guesses.
        """
        free = np.array([ocp.free_parameters[n][2] for n in self.free], dtype=float)
        if start is not None:
            start = np.asarray(start, dtype=float).ravel()
            count = sum(r * c for name, (r, c) in self._blocks if name != FREE_BLOCK)
            if start.size < count:
                raise ValueError(
                    f"start has {start.size} variables, the phases of this NLP {count}"
                )
            return np.concatenate([start[:count], free])
        parts, pvec = {FREE_BLOCK: free}, ocp.parameters
        for pm, phase in zip(self.phases, ocp.phases, strict=True):
            knots = self.knots(pm, pvec, phase.end_guess)
            parts[f"{phase.name}.X"], _ = phase.guess(knots)
            parts[f"{phase.name}.XC"], control = phase.guess(self._points(pm, knots))
            parts[f"{phase.name}.U"] = control[None, :]
            parts[f"{phase.name}.END"] = np.array([[phase.end_guess or 0.0]])
        return self.pack(parts)

    # ---- reading a solution -------------------------------------------------------------------
    def free_values(self, vector) -> dict[str, float]:
        """The free parameters' values in a solution vector, by name (empty without any)."""
        if not self.free:
            return {}
        values = self.unpack(vector)[FREE_BLOCK].ravel()
        return {name: float(v) for name, v in zip(self.free, values, strict=True)}

    def solved_parameters(self, vector, pvec: np.ndarray) -> np.ndarray:
        """``pvec`` with the free parameters at their values in the solution ``vector``."""
        out = np.array(pvec, dtype=float)
        for name, value in self.free_values(vector).items():
            out[self.names.index(name)] = value
        return out

    def _phase_values(self, pm: PhaseMesh, parts: dict, pvec: np.ndarray) -> tuple:
        name = pm.phase.name
        end = float(parts[f"{name}.END"][0, 0]) if pm.phase.end is None else None
        return (
            self.knots(pm, pvec, end),
            parts[f"{name}.X"],
            parts[f"{name}.XC"],
            parts[f"{name}.U"],
        )

    def nodes(self, vector, pvec: np.ndarray) -> list[PhaseTrajectory]:
        """Each phase at its knots and collocation points, in ride order.

        Radau's last collocation point is the interval's end, so it appears once; the control
        at a knot is that of the interval ending there (the first knot's, of the first point).
        """
        parts, d, out = self.unpack(vector), self.method.degree, []
        keep = self.tau[1:] < 1 - 1e-12
        for pm in self.phases:
            knots, x, xc, u = self._phase_values(pm, parts, pvec)
            points = self._points(pm, knots)
            cols, pos, ctrl = [x[:, :1]], [knots[:1]], [u[:, :1]]
            for k in range(pm.intervals):
                block = slice(k * d, (k + 1) * d)
                cols += [xc[:, block][:, keep], x[:, k + 1 : k + 2]]
                pos += [points[block][keep], knots[k + 1 : k + 2]]
                ctrl += [u[:, block][:, keep], u[:, block][:, -1:]]
            traj = PhaseTrajectory(
                pm.phase, np.concatenate(pos), np.hstack(cols), np.hstack(ctrl).ravel()
            )
            out.append(traj)
        return out

    def dense(self, vector, pvec: np.ndarray, points: int) -> list[PhaseTrajectory]:
        """Each phase from its collocation polynomials, ``points`` per interval, in ride order.

        Every interval contributes its start and ``points - 1`` inner points; the last phase
        also its end. The control exists at the collocation points only: through them and the
        previous interval's last value at the interval's start, its polynomial interpolates
        on [0, 1] (never extrapolates); on Radau points that previous value is the control at
        this very knot.
        """
        parts, d, out = self.unpack(vector), self.method.degree, []
        fine = np.linspace(0.0, 1.0, points + 1)[:-1]
        basis = lagrange_basis(self.tau, fine)  # (d+1) x points
        for i, pm in enumerate(self.phases):
            knots, x, xc, u = self._phase_values(pm, parts, pvec)
            sig, states, ctrl, previous = [], [], [], u[0, 0]
            for k in range(pm.intervals):
                pts = np.hstack([x[:, k : k + 1], xc[:, k * d : (k + 1) * d]])
                values = np.concatenate([[previous], u[0, k * d : (k + 1) * d]])
                previous = values[-1]
                sig.append(knots[k] + (knots[k + 1] - knots[k]) * fine)
                states.append(pts @ basis)
                ctrl.append(values @ basis)
            if i == len(self.phases) - 1:
                sig.append(knots[-1:])
                states.append(x[:, -1:])
                ctrl.append(u[0, -1:])
            out.append(
                PhaseTrajectory(
                    pm.phase, np.concatenate(sig), np.hstack(states), np.concatenate(ctrl)
                )
            )
        return out


def _fractions(pm: PhaseMesh) -> np.ndarray:
    """A time-domain phase's interval lengths as shares of its duration."""
    if pm.fractions is None:
        raise ValueError(f"phase {pm.phase.name!r} is in distance: its knots follow the track")
    return pm.fractions


def _time_knots(pm: PhaseMesh, end: float | None) -> np.ndarray:
    """A time-domain phase's knots [s] to ``end`` (default: its fixed end, else its guess)."""
    end = end if end is not None else pm.phase.end or pm.phase.end_guess
    if end is None:
        raise ValueError(f"phase {pm.phase.name!r}: a free end needs an end_guess")
    shares = np.concatenate([[0.0], np.cumsum(_fractions(pm))])
    return pm.phase.start + (end - pm.phase.start) * shares


def _substituted(
    p: ca.MX, free: ca.MX, names: tuple[str, ...], order: tuple[str, ...] = PARAMETER_NAMES
) -> ca.MX:
    """The parameter vector ``p`` (entries named by ``order``) with ``names`` set to ``free``.

    The track lengths lay the distance mesh's knots and may not be free.
    """
    if not names:
        return p
    fixed = set(names) & {"lap_length_m", "bend_radius_m", "transition_length_m"}
    if fixed:
        raise ValueError(
            f"free parameters may not include the track lengths that lay the mesh: "
            f"{', '.join(sorted(fixed))}"
        )
    rows = [free[names.index(n)] if n in names else p[i] for i, n in enumerate(order)]
    return ca.vertcat(*rows)


def _depends(expression: ca.MX | ca.DM, variables: ca.MX) -> bool:
    """Whether ``expression`` depends on any of the NLP's ``variables``."""
    return bool(ca.depends_on(ca.MX(expression), variables))


def _told_inputs(function: ca.Function, differentiable: list[bool]) -> ca.Function:
    """``function`` (an SX function) told which of its inputs are ``differentiable``.

    The same expressions, with CasADi's ``is_diff_in``: its derivatives then carry no seeds
    for the other inputs, so the NLP's Hessian and Jacobian through it generate as C code a
    quarter the size (the team pursuit's 36.6 MB became 8.9 MB) and give the same numbers
    (benchmarks/README.md, "Team pursuit: the cold search").
    """
    inputs = [function.sx_in(i) for i in range(function.n_in())]
    return ca.Function(
        function.name(),
        inputs,
        function.call(inputs),
        function.name_in(),
        function.name_out(),
        {"is_diff_in": differentiable},
    )


def _interval_function(phase: Phase, track: ca.Function, d: int, cmat, dvec) -> ca.Function:
    """Collocation residuals of one interval of ``phase``.

    ``(x0, xc, u, h, track, p)`` (interval-start state, states and control at the collocation
    points, interval length, track at the points, parameters) -> (residuals, interval-end
    state, path constraints). A time-domain phase reads the track from its distance state.
    """
    nx = len(phase.states)
    x0, xc = ca.SX.sym("x0", nx), ca.SX.sym("xc", nx, d)
    u, h = ca.SX.sym("u", 1, d), ca.SX.sym("h")
    # the track's rows and the parameters' size are the statement's (the model's by default)
    tr, pp = ca.SX.sym("tr", track.size1_out(0), d), ca.SX.sym("p", track.size1_in(1))
    pts = ca.horzcat(x0, xc)
    residuals, paths = [], []
    for r in range(1, d + 1):
        slope = sum(cmat[j, r] * pts[:, j] for j in range(d + 1))
        if phase.distance_state is None:
            trk = tr[:, r - 1]
        else:
            trk = track(pts[phase.distance_state, r], pp)
        rate, path = phase.rate(pts[:, r], u[r - 1], trk, pp)
        residuals.append(slope - h * rate)
        paths.append(path)
    x_end = sum(dvec[j] * pts[:, j] for j in range(d + 1))
    return ca.Function(
        f"{phase.name}_interval",
        [x0, xc, u, h, tr, pp],
        [ca.vertcat(*residuals), x_end, ca.vertcat(*paths)],
    )
