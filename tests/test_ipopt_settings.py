"""IPOPT's settings: MUMPS's working space changes the time a solve takes, never its answer."""

import dataclasses

import pytest

from pacing.optimal import settings
from pacing.optimal.optimizer import PacingOptimizer
from pacing.optimal.settings import MUMPS_MEM_PERCENT, IpoptSettings
from pacing.problem import Event, Problem


def test_options_carry_the_working_space():
    assert IpoptSettings().options()["ipopt"]["mumps_mem_percent"] == MUMPS_MEM_PERCENT
    assert IpoptSettings().options(warm=True)["ipopt"]["mumps_mem_percent"] == MUMPS_MEM_PERCENT


@pytest.mark.parametrize("percent", [1000, 1])
def test_working_space_leaves_the_solve_as_it_was(monkeypatch, percent):
    # 1000 is IPOPT's own default; at 1 MUMPS runs short and IPOPT doubles it and factorises
    # again. Either way the factors, so every step and the finish, are the same to the bit.
    problem = dataclasses.replace(Problem(), event=Event(distance_m=1000.0))
    ours = PacingOptimizer(problem).solve(warm_start=False)
    monkeypatch.setattr(settings, "MUMPS_MEM_PERCENT", percent)
    other = PacingOptimizer(problem).solve(warm_start=False)
    assert ours.success and other.success
    assert other.solver.iterations == ours.solver.iterations
    assert other.finish_time_s == ours.finish_time_s
