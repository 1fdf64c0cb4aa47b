"""How IPOPT solves a transcribed NLP: :class:`IpoptSettings` and the options it gives.

The discretisation is :class:`pacing.optimal.collocation.Collocation`'s; the solve is
:class:`pacing.optimal.optimizer.PacingOptimizer`'s (and the team's), which take these.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from pacing.optimal.collocation import check_integer, check_number
from pacing.optimal.nlp_cache import CompileMode, check_compile_mode

__all__ = [
    "EXPAND",
    "MUMPS_MEM_PERCENT",
    "MU_STRATEGY",
    "PIVOT_ORDER",
    "PIVOT_ORDERS",
    "WARM_START_OPTIONS",
    "IpoptSettings",
]

EXPAND = False
"""Keep the NLP as an MX graph of mapped SX interval functions: 10x faster to build than
expanding it to one SX graph, for a solve about 3x slower per iteration (benchmarks/)."""
MU_STRATEGY: Literal["monotone", "adaptive"] = "monotone"
"""IPOPT's barrier-parameter update: "monotone" converged in 30-40 iterations on every mesh
tried, where "adaptive" sometimes wandered for hundreds."""
WARM_START_OPTIONS: dict[str, str | float] = {
    "warm_start_init_point": "yes",
    "mu_init": 1e-6,
    "warm_start_bound_push": 1e-9,
    "warm_start_bound_frac": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_slack_bound_frac": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
}
"""IPOPT options for a re-solve from the previous primal-dual solution."""

PIVOT_ORDERS = {"auto": 7, "amd": 0, "amf": 2, "scotch": 3, "pord": 4, "metis": 5, "qamd": 6}
"""MUMPS's fill-reducing orderings of the KKT matrix, by name (IPOPT's ``mumps_pivot_order``);
"auto" lets MUMPS choose (METIS where it has it). The ordering changes the pivots and so the
round-off of every step: measured, "amd" solved the team pursuit's NLP in 42 iterations of
40-50 ms where "auto" took 42 of 55-70 ms expanded and 104 unexpanded, the 4 km alike (37); a
long event's count barely moves with it (:data:`pacing.optimal.warm.FEASIBLE_GUESS_OPTIONS`)."""

PIVOT_ORDER = "amd"
"""The ordering a solve uses unless told otherwise (:data:`PIVOT_ORDERS`). MUMPS's own
choice is METIS, whose ordering of the hour's KKT matrix took 0.19 s a solve for about as
much fill as AMD's (1.30 and 1.23 million entries in the factors, estimated). Measured on
every built-in event and the 15-100 km races and the hour (benchmarks/README.md, "The
orderings of MUMPS"): the same iterations under both but for the 15 km (63 under AMD, 168)
and the flying 200 m (101, 103), each answer within 4e-10 (s or m) of the other's, AMD's solves
as quick or up to a fifth quicker (the hour 3.02 s against 3.40 s, the 100 km 4.65 against
5.51 s). The 15 km and 30 km at altitude go the other way (124 and 117 iterations under AMD,
74 and 104 under METIS): their counts are the orderings' lottery either way."""

MUMPS_MEM_PERCENT = 50
"""MUMPS's working space over its own estimate [%] (IPOPT's ``mumps_mem_percent``; IPOPT's
default 1000, and it doubles the figure and factorises again whenever MUMPS asks for more).
Measured (benchmarks/README.md, "MUMPS's working space"): at 1000 every factorisation of
the team pursuit's KKT matrix allocated 55 MB and used 16, and the kernel's page faults
took 0.33 s of the 2.06 s its 99 iterations spent in the linear solver; at 50 the same
iterations and answer to the last digit, 1.38 s there and 6 ms an iteration quicker in all;
at 5 one factorisation had to ask again."""


@dataclass(frozen=True)
class IpoptSettings:
    """How IPOPT solves the NLP (the discretisation is :class:`Collocation`'s).

    Parameters
    ----------
    tolerance : float
        Convergence tolerance (``tol``).
    max_iterations : int
        Iteration limit (``max_iter``).
    mu_strategy : {"monotone", "adaptive"}
        Barrier-parameter update (:data:`MU_STRATEGY`).
    expand : bool
        Expand the NLP to one SX graph before solving (:data:`EXPAND`); not used when the
        NLP is compiled.
    verbose : bool
        Print IPOPT's iterations.
    pivot_order : {"auto", "amd", "amf", "scotch", "pord", "metis", "qamd"}
        MUMPS's ordering of the linear systems (:data:`PIVOT_ORDERS`; default
        :data:`PIVOT_ORDER`).
    warm_mu_init : float
        IPOPT's ``mu_init`` for a warm start (a sweep's: :data:`pacing.sweeps.WARM_MU_INIT`;
        not the default: a long race's cold solve starts from its guess, not coarse).
    compile : {"auto", "yes", "no"}
        Evaluate the NLP's functions as compiled code from the on-disk cache
        (:mod:`pacing.optimal.nlp_cache`): ``"auto"`` uses a cached library if there is one,
        else compiles a large NLP at once and a middle one beside its first VM solve (for the
        solves after it, :mod:`pacing.optimal.background`), a small one never (a first solve
        stays quick), a team's always (:attr:`PacingOptimizer.AUTO_COMPILES`); ``"yes"`` compiles on
        a miss (about 7 s for the default NLP, once per structure; the VM with one warning
        if there is no gcc or the compile fails); ``"no"`` always the VM.
    """

    tolerance: float = 1e-8
    max_iterations: int = 1000
    mu_strategy: Literal["monotone", "adaptive"] = MU_STRATEGY
    expand: bool = EXPAND
    verbose: bool = False
    compile: CompileMode = "auto"
    pivot_order: str = PIVOT_ORDER
    warm_mu_init: float = float(WARM_START_OPTIONS["mu_init"])

    def __post_init__(self):
        check_compile_mode("ipopt.compile", self.compile)
        check_number("ipopt.warm_mu_init", self.warm_mu_init, 1e-14, 1.0)
        check_number("ipopt.tolerance", self.tolerance, 1e-14, 1e-2)
        check_integer("ipopt.max_iterations", self.max_iterations, 1, 100000)
        if self.mu_strategy not in ("monotone", "adaptive"):
            raise ValueError(
                f"ipopt.mu_strategy must be 'monotone' or 'adaptive', got {self.mu_strategy!r}"
            )
        if self.pivot_order not in PIVOT_ORDERS:
            raise ValueError(
                f"ipopt.pivot_order must be one of {', '.join(PIVOT_ORDERS)}, "
                f"got {self.pivot_order!r}"
            )

    def options(self, *, warm: bool = False) -> dict[str, Any]:
        """Options for :func:`casadi.nlpsol`; ``warm`` adds :data:`WARM_START_OPTIONS`."""
        ipopt: dict[str, Any] = {
            "tol": self.tolerance,
            "max_iter": self.max_iterations,
            "print_level": 5 if self.verbose else 0,
            "sb": "yes",
            "mu_strategy": self.mu_strategy,
            "mumps_pivot_order": PIVOT_ORDERS[self.pivot_order],
            "mumps_mem_percent": MUMPS_MEM_PERCENT,
        }
        if warm:
            ipopt.update(WARM_START_OPTIONS, mu_init=self.warm_mu_init)
        return {"expand": self.expand, "print_time": False, "ipopt": ipopt}
