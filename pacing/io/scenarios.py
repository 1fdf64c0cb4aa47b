"""Reading the two scenarios of ``pacing compare`` from problem files and ``--set`` items."""

from __future__ import annotations

from pathlib import Path

from pacing.io.problems import load_problem
from pacing.problem import Problem

__all__ = ["load_scenarios"]


def load_scenarios(
    base: str | Path, other: str | Path | None = None, overrides: list[str] | None = None
) -> tuple[Problem, Problem, str, str]:
    """The two problems of ``pacing compare`` and their labels.

    ``base`` and ``other`` are built-in names or TOML paths. The ``--set`` overrides apply to
    the other scenario: to ``other`` if given, else to a copy of ``base``.

    Returns
    -------
    base problem, other problem, base label, other label
    """
    overrides = list(overrides or [])
    base_problem = load_problem(base)
    if other is None:
        if not overrides:
            raise ValueError(
                "pacing compare needs OTHER.toml or at least one --set KEY=VALUE to compare against"
            )
        other_problem = load_problem(base, overrides)
        other_label = f"{base_problem.name} with " + ", ".join(overrides)
    else:
        other_problem = load_problem(other, overrides)
        other_label = other_problem.name + (f" with {', '.join(overrides)}" if overrides else "")
    return base_problem, other_problem, base_problem.name, other_label
