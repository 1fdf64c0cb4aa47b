"""``pacing cache``: the compiled NLPs and roll-outs kept between runs (show, build, clear)."""

from __future__ import annotations

import argparse
import time

from pacing.cli._common import CommandError, add_problem_options
from pacing.cli.optimize import add_mesh_options, mesh_method


def _listed(entries) -> None:
    """One line an entry, then their count and size."""
    for entry in entries:
        stamp = time.strftime("%Y-%m-%d %H:%M", time.localtime(entry.modified))
        what = "" if entry.complete else "  (left by a stopped build)"
        if entry.refused:  # not the user's alone: never loaded
            what = f"  (not used: {entry.refused})"
        print(f"  {stamp}  {entry.size_bytes / 1e6:6.1f} MB  {entry.path}{what}")
    total = sum(entry.size_bytes for entry in entries)
    print(f"{len(entries)} {'entry' if len(entries) == 1 else 'entries'}, {total / 1e6:.1f} MB")


def _show(args) -> int:
    from pacing._function_cache import cache_entries as function_entries
    from pacing._function_cache import function_directory
    from pacing.optimal.nlp_cache import CACHE_ENV, cache_directory, cache_entries

    print(f"cache directory: {cache_directory()} (set {CACHE_ENV} to move it)")
    print("compiled NLPs:")
    _listed(cache_entries())
    print(f"compiled roll-outs ({function_directory()}):")
    _listed(function_entries())
    return 0


def _build(args) -> int:
    from pacing.io.problems import load_problem
    from pacing.optimal.nlp_cache import build_library, cached_library, nlp_key
    from pacing.optimal.optimizer import IpoptSettings, PacingOptimizer

    problem = load_problem(args.problem, args.overrides)
    method = mesh_method(args)
    from pacing.team.optimizer import TeamOptimizer  # a team's NLP serves all its plans

    kind = PacingOptimizer if problem.team is None else TeamOptimizer
    optimizer = kind(problem, method, solver=IpoptSettings(compile="no"))
    nlp = optimizer.transcription.nlp
    key = nlp_key(nlp)
    found = cached_library(key)
    if found:
        print(f"already cached: {found}")
        return 0
    t0 = time.perf_counter()
    try:
        path = build_library(nlp, key, optimizer.transcription.derivative_nlp)
    except (RuntimeError, OSError) as exc:
        raise CommandError(f"compiling the NLP failed: {exc}") from None
    print(f"compiled in {time.perf_counter() - t0:.1f} s: {path}")
    return 0


def _clear(args) -> int:
    from pacing._function_cache import clear_cache as clear_functions
    from pacing._function_cache import function_directory
    from pacing.optimal.nlp_cache import cache_directory, clear_cache

    print(f"removed {clear_cache()} entries from {cache_directory()}")
    print(f"removed {clear_functions()} compiled roll-outs from {function_directory()}")
    from pacing.io.searches import clear_searches, search_directory

    print(f"removed {clear_searches()} stored team searches from {search_directory()}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Show, build or clear the cache of compiled NLPs (show and clear: and roll-outs)."""
    return {"show": _show, "build": _build, "clear": _clear}[args.action](args)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the sub-command to the ``pacing`` command's subparsers."""
    p = sub.add_parser(
        "cache",
        help="the compiled NLPs and roll-outs kept between runs: show, build (an NLP for a "
        "problem and mesh), clear",
        description="Compiled NLPs make every later optimisation of the same structure (event, "
        "track, mesh) several times faster; 'pacing optimize' uses one when it is cached. "
        "Compiled roll-outs (the simulator's and the calibration's) are stored the first time "
        "they are compiled and loaded by later runs.",
    )
    p.add_argument(
        "action",
        choices=("show", "build", "clear"),
        help="show: list the entries; build: compile the NLP of --problem (with --set) on the "
        "mesh given; clear: remove every entry (NLPs and roll-outs)",
    )
    add_problem_options(p)
    add_mesh_options(p)
    p.set_defaults(func=run)
