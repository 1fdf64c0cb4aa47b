"""A solution on one mesh carried to another: the start of a long race's solve.

A long race (the hour, 50 or 100 km) is solved first on a coarse mesh
(:attr:`pacing.optimal.collocation.Collocation.coarse`: one interval per half lap between
the first and the last lap) and its optimum, primal and dual, interpolated onto the full
mesh (:func:`interpolated`) starts the full solve from near its end, so that IPOPT does not
spend its early barrier steps wandering across the steady middle of a long race
(benchmarks/README.md, "Iterations flat with distance").

How each part is carried, for the Radau collocation of
:class:`pacing.optimal.transcription.Transcription`:

- states and the control: each phase's collocation polynomials evaluated at the other
  mesh's knots and collocation points;
- the multipliers of the collocation residuals and of continuity: estimates of the costates
  (weighted by the collocation point's quadrature weight, the same on both meshes), so
  interpolated in the phase's independent variable at the same collocation point of the
  interval;
- the multipliers of the path constraints and of the bounds of states and control at the
  collocation points: densities times the interval's length, so divided by the coarse
  interval's length, interpolated, and multiplied by the full one's;
- a time-domain phase (the start, a tail) has the same mesh on both, and the boundary
  conditions and free parameters the same rows: copied.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from pacing.optimal.collocation import Collocation, lagrange_basis
from pacing.optimal.ocp import OptimalControlProblem
from pacing.optimal.transcription import PhaseMesh, Transcription
from pacing.problem import Problem

__all__ = [
    "COARSE_START_FROM_M",
    "COARSE_TOLERANCE",
    "FEASIBLE_GUESS_OPTIONS",
    "coarse_start",
    "cold_options",
    "interpolated",
    "same_layout",
    "starts_coarse",
]

COARSE_START_FROM_M = 10000.0
"""A cold solve whose distance phases are longer than this [m] starts from its optimum on
the coarse mesh, carried onto the full mesh by :func:`interpolated` (benchmarks/README.md,
"Iterations flat with distance")."""


COARSE_TOLERANCE = 1e-4
"""IPOPT's ``tol`` for the coarse solve (or the solver's own, if looser): it only starts the
full solve, which converges to its own tolerance. Stopped there, the coarse optimum also
starts the full solve better: in all (coarse and full) the 20 km took 34 iterations instead
of 49, the 50 km 32 instead of 64, the 50 km at CP 440 W 31 instead of 63, the 100 km 33
instead of 51, the same under MUMPS's orderings auto, amd and qamd, each finish within 4e-8 s
of before (benchmarks/README.md, "The coarse solve stopped early")."""

FEASIBLE_GUESS_OPTIONS: dict[str, str | float] = {"mu_init": 1e-5, "perturb_always_cd": "yes"}
"""IPOPT's options for a cold solve from a guess that obeys the dynamics and every limit
(:attr:`pacing.optimal.ocp.OptimalControlProblem.feasible_guess`: a long event's rolled-out
ride, within 0.1 % of the optimum's time).

IPOPT's default ``mu_init`` (0.1) weighs the barrier of tens of thousands of bounds and path
constraints against an objective of the size of the race's time, so its first steps pull
such a guess to the barrier's centre, and the long solve then spends most of its iterations
at one barrier value (mu = 10^-3.8) with huge steps cut to a fraction, its count chaotic in
the linear solver's round-off (MUMPS's ordering: the hour 141 iterations with "auto", 54
with "amd"). Started at 1e-5 the hour and the 100 km stay near the guess; the constraints'
block always regularised (``perturb_always_cd``, where IPOPT's default regularises only a
matrix it finds singular) keeps the coarse solves of the 20 and 50 km from wandering instead.
Measured, compiled, two or three orderings each (benchmarks/README.md, "Long events
started near their guess"): the hour 141/54 -> 36/36/36 iterations, the hour at 80 kg 69/106
-> 34/34, 100 km 186/154 -> 51/51, 50 km 61 -> 64/65, 50 km at CP 440 W 67 -> 63, 20 km 48
-> 49; each answer within 1e-6 s or 1e-4 m of before. Not for the 4 km (its guess is not
rolled out): unchanged, 37 iterations."""


def cold_options(settings: Any, statement: OptimalControlProblem) -> dict[str, Any]:
    """IPOPT's options for a cold solve of ``statement``.

    ``settings.options()`` (an :class:`pacing.optimal.settings.IpoptSettings`), with
    :data:`FEASIBLE_GUESS_OPTIONS` if the statement's guess is feasible.
    """
    options = settings.options()
    if statement.feasible_guess:
        options["ipopt"].update(FEASIBLE_GUESS_OPTIONS)
    return options


def starts_coarse(statement: OptimalControlProblem, method: Collocation) -> bool:
    """Whether a cold solve of ``statement`` starts from its optimum on the coarse mesh.

    Yes for a race over a distance with a distance phase longer than
    :data:`COARSE_START_FROM_M`, transcribed on the full mesh. Not for a time-limited event
    (the hour): on the coarse mesh its solve wandered for about 600 iterations, where the full
    mesh's cold solve takes 36 (:data:`FEASIBLE_GUESS_OPTIONS`; benchmarks/README.md).
    """
    if method.coarse or statement.result != "time":
        return False
    return any(
        ph.domain == "distance" and (ph.end or 0.0) - ph.start > COARSE_START_FROM_M
        for ph in statement.phases
    )


def same_layout(a: Transcription, b: Transcription) -> bool:
    """Whether ``a`` and ``b`` differ only in their distance phases' meshes."""
    if len(a.phases) != len(b.phases) or a.method.degree != b.method.degree:
        return False
    return all(
        pa.phase.name == pb.phase.name
        and (pa.mesh is not None or pa.intervals == pb.intervals)
        and (pa.mesh is None) == (pb.mesh is None)
        for pa, pb in zip(a.phases, b.phases, strict=True)
    )


def coarse_start(optimiser: Any, problem: Problem) -> dict[str, Any] | None:
    """The start of ``optimiser``'s cold solve of ``problem``, from the coarse mesh's optimum.

    ``optimiser``: a :class:`pacing.optimal.optimizer.PacingOptimizer`; an optimiser of its
    class on the coarse mesh (the same statement builder, solver settings and track, IPOPT's
    tolerance :data:`COARSE_TOLERANCE`) solves ``problem`` and its optimum is carried onto
    ``optimiser``'s mesh (:func:`interpolated`).
    Returns ``{"x0", "lam_x0", "lam_g0", "iterations"}`` (the coarse solve's iterations), or
    None if the coarse solve failed.
    """
    tolerance = max(COARSE_TOLERANCE, optimiser.settings.tolerance)
    coarse = type(optimiser)(
        problem,
        replace(optimiser.method, coarse=True),
        statement=optimiser.builder,
        solver=replace(optimiser.settings, verbose=False, tolerance=tolerance),
        track=optimiser.track,
    )
    optimum = coarse.solve(problem)
    if not optimum.solver.success:
        return None
    pvec = optimiser.state(problem).parameters
    carried = interpolated(coarse.transcription, optimum.raw, optimiser.transcription, pvec)
    return {**carried, "iterations": optimum.solver.iterations}


def _points(t: Transcription, pm: PhaseMesh, knots: np.ndarray) -> np.ndarray:
    """Collocation points of every interval, as an (d, n) array."""
    h = np.diff(knots)
    return knots[None, :-1] + t.tau[1:, None] * h[None, :]


def _polynomials(t: Transcription, knots, x, xc, u, at: np.ndarray):
    """States and control of a phase's collocation polynomials at points ``at``."""
    d, n = t.method.degree, knots.size - 1
    k = np.clip(np.searchsorted(knots, at, side="right") - 1, 0, n - 1)
    local = (at - knots[k]) / (knots[k + 1] - knots[k])
    states = np.empty((x.shape[0], at.size))
    control = np.empty(at.size)
    for interval in np.unique(k):
        chosen = k == interval
        basis = lagrange_basis(t.tau, local[chosen])
        pts = np.hstack([x[:, interval : interval + 1], xc[:, interval * d : (interval + 1) * d]])
        block = u[0, interval * d : (interval + 1) * d]
        previous = u[0, interval * d - 1] if interval else block[0]
        states[:, chosen] = pts @ basis
        control[chosen] = np.concatenate([[previous], block]) @ basis
    return states, control


def _along(sigma_from: np.ndarray, values: np.ndarray, sigma_to: np.ndarray) -> np.ndarray:
    """Rows of ``values`` (at ``sigma_from``) linearly interpolated at ``sigma_to``."""
    return np.vstack([np.interp(sigma_to, sigma_from, row) for row in np.atleast_2d(values)])


def _per_point(values, rows: int, d: int, n: int) -> np.ndarray:
    """A (rows * d, n) block (point r's rows stacked in order) as (rows, d, n)."""
    return np.asarray(values).reshape(rows, d, n, order="F")


def _carry_points(block, rows, d, src_points, dst_points, src_h, dst_h) -> np.ndarray:
    """A per-collocation-point block moved between meshes; scaled by ``dst_h / src_h``."""
    n_src, n_dst = src_points.shape[1], dst_points.shape[1]
    per = _per_point(block, rows, d, n_src) / src_h[None, None, :]
    out = np.empty((rows, d, n_dst))
    for r in range(d):
        out[:, r, :] = _along(src_points[r], per[:, r, :], dst_points[r]) * dst_h[None, :]
    return out.reshape(rows * d, n_dst, order="F")


def _blocks(layout, vector) -> dict[str, np.ndarray]:
    out, k = {}, 0
    for name, (rows, cols) in layout:
        out[name] = np.asarray(vector[k : k + rows * cols]).reshape((rows, cols), order="F")
        k += rows * cols
    return out


def _pack(layout, parts) -> np.ndarray:
    return np.concatenate([np.asarray(parts[name]).reshape(-1, order="F") for name, _ in layout])


def interpolated(
    coarse: Transcription, solution: Mapping[str, Any], fine: Transcription, pvec: np.ndarray
) -> dict[str, np.ndarray]:
    """``solution`` (``x``, ``lam_x``, ``lam_g`` on ``coarse``'s NLP) on ``fine``'s mesh.

    Returns ``{"x0", "lam_x0", "lam_g0"}`` for ``fine``'s NLP. ``pvec``: the parameters
    (they place a distance phase's knots). The two must share their layout
    (:func:`same_layout`).
    """
    if not same_layout(coarse, fine):
        raise ValueError("the two transcriptions differ in more than their distance meshes")
    d = fine.method.degree
    x_src = coarse.unpack(solution["x"])
    lx_src = coarse.unpack(solution["lam_x"])
    lg_src = _blocks(coarse.g_blocks, np.asarray(solution["lam_g"]).ravel())
    x_dst = dict(x_src)  # time phases, END and the free block: the same shapes
    lx_dst = dict(lx_src)
    lg_dst = dict(lg_src)
    for pc, pf in zip(coarse.phases, fine.phases, strict=True):
        if pc.mesh is None:
            continue
        name = pc.phase.name
        kc, kf = coarse.knots(pc, pvec), fine.knots(pf, pvec)
        hc, hf = np.diff(kc), np.diff(kf)
        ptc, ptf = _points(coarse, pc, kc), _points(fine, pf, kf)
        flat = ptf.T.ravel()  # interval by interval, as the XC and U blocks
        x, xc, u = (x_src[f"{name}.{b}"] for b in ("X", "XC", "U"))
        x_dst[f"{name}.X"], _ = _polynomials(coarse, kc, x, xc, u, kf)
        x_dst[f"{name}.XC"], control = _polynomials(coarse, kc, x, xc, u, flat)
        x_dst[f"{name}.U"] = control[None, :]
        nx = len(pc.phase.states)
        for block, rows in (("XC", nx), ("U", 1)):
            lam = lx_src[f"{name}.{block}"]
            lx_dst[f"{name}.{block}"] = _carry_points(lam, rows, d, ptc, ptf, hc, hf).reshape(
                rows, d * hf.size, order="F"
            )
        h_at_c, h_at_f = np.append(hc[:1], hc), np.append(hf[:1], hf)
        lam_knots = lx_src[f"{name}.X"] / h_at_c
        lx_dst[f"{name}.X"] = _along(kc, lam_knots, kf) * h_at_f
        res = lg_src[f"{name}.res"]
        lg_dst[f"{name}.res"] = _carry_points(
            res, nx, d, ptc, ptf, np.ones_like(hc), np.ones_like(hf)
        )
        lg_dst[f"{name}.cont"] = _along(kc[1:], lg_src[f"{name}.cont"], kf[1:])
        paths = pc.phase.rate.size1_out(1)
        lg_dst[f"{name}.path"] = _carry_points(lg_src[f"{name}.path"], paths, d, ptc, ptf, hc, hf)
    return {
        "x0": fine.pack(x_dst),
        "lam_x0": fine.pack(lx_dst),
        "lam_g0": _pack(fine.g_blocks, lg_dst),
    }
