"""Optimal pacing and forward simulation of track-cycling pursuits.

The model is Lukes, Hart & Haake (2012), "An analytical model for track cycling", Proc IMechE
Part P 226:143-151, doi:10.1177/1754337111433242.

The user's vocabulary is here, imported on first use (so ``import pacing`` stays light)::

    import pacing

    problem = pacing.load_problem("default", ["rider.cda_m2=0.185"])
    plan = pacing.optimize(problem)
    ride = pacing.simulate(problem, "ride.fit")     # a path is read with read_power_file
    print(plan.finish_time_s, plan.lap_table()[:2], ride.finish_time_s)
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_EXPORTS = {
    # problems
    "load_problem": "pacing.io.problems",
    "Problem": "pacing.problem",
    "with_value": "pacing.problem",
    # rides
    "Ride": "pacing.ride",
    "Split": "pacing.ride",
    "Lap": "pacing.ride",
    # power files
    "read_power_file": "pacing.io.power",
    "PowerProfile": "pacing.profile",
    "GenericProfile": "pacing.profile",
    # the verbs
    "simulate": "pacing.api",
    "SimulationResult": "pacing.simulation",
    "optimize": "pacing.optimization",
    "PacingOptimizer": "pacing.optimization",
    "OptimalPacing": "pacing.optimization",
    "Collocation": "pacing.collocation",
    "IpoptSettings": "pacing.optimization",
    "sensitivities": "pacing.api",
    "SensitivityReport": "pacing.sensitivity",
    "compare": "pacing.comparison",
    "Comparison": "pacing.comparison",
    # the rider's CP and W' from power files
    "critical_power": "pacing.power_duration",
    "CriticalPowerFit": "pacing.power_duration",
    # many scenarios
    "sweep": "pacing.sweeps",
    # plans for a target
    "plan_for_target": "pacing.targets",
    "TargetPlan": "pacing.targets",
    "TargetOutOfReach": "pacing.targets",
    "calibrate": "pacing.calibration",
    "CalibrationResult": "pacing.calibration",
    "design_precision": "pacing.calibration_design",
    # the team pursuit
    "Team": "pacing.team",
    "TeamRider": "pacing.team",
    "Drafting": "pacing.team",
    "TurnPlan": "pacing.team",
    "TeamOptimizer": "pacing.team_optimization",
    "optimize_team_plan": "pacing.team_optimization",
    "TeamPacing": "pacing.team_result",
    "optimize_team": "pacing.team_search",
    "TeamSearch": "pacing.team_search",
    "simulate_team": "pacing.team_simulation",
    "plan_from_laps": "pacing.team_schedule",
    "replay_optimum": "pacing.team_simulation",
    "TeamSimulation": "pacing.team_simulation",
    "team_sensitivities": "pacing.team_sensitivity",
    "team_sensitivity_report": "pacing.team_sensitivity",
    "TeamSensitivity": "pacing.team_sensitivity",
}

__all__ = [
    "CalibrationResult",
    "Collocation",
    "Comparison",
    "CriticalPowerFit",
    "Drafting",
    "GenericProfile",
    "IpoptSettings",
    "Lap",
    "OptimalPacing",
    "PacingOptimizer",
    "PowerProfile",
    "Problem",
    "Ride",
    "SensitivityReport",
    "SimulationResult",
    "Split",
    "TargetOutOfReach",
    "TargetPlan",
    "Team",
    "TeamOptimizer",
    "TeamPacing",
    "TeamRider",
    "TeamSearch",
    "TeamSensitivity",
    "TeamSimulation",
    "TurnPlan",
    "__version__",
    "calibrate",
    "compare",
    "critical_power",
    "design_precision",
    "load_problem",
    "optimize",
    "optimize_team",
    "optimize_team_plan",
    "plan_for_target",
    "plan_from_laps",
    "read_power_file",
    "replay_optimum",
    "sensitivities",
    "simulate",
    "simulate_team",
    "sweep",
    "team_sensitivities",
    "team_sensitivity_report",
    "with_value",
]

if TYPE_CHECKING:
    from pacing.api import sensitivities, simulate
    from pacing.calibration import CalibrationResult, calibrate
    from pacing.calibration_design import design_precision
    from pacing.collocation import Collocation
    from pacing.comparison import Comparison, compare
    from pacing.io.power import read_power_file
    from pacing.io.problems import load_problem
    from pacing.optimization import IpoptSettings, OptimalPacing, PacingOptimizer, optimize
    from pacing.power_duration import CriticalPowerFit, critical_power
    from pacing.problem import Problem, with_value
    from pacing.profile import GenericProfile, PowerProfile
    from pacing.ride import Lap, Ride, Split
    from pacing.sensitivity import SensitivityReport
    from pacing.simulation import SimulationResult
    from pacing.sweeps import sweep
    from pacing.targets import TargetOutOfReach, TargetPlan, plan_for_target
    from pacing.team import Drafting, Team, TeamRider, TurnPlan
    from pacing.team_optimization import TeamOptimizer, optimize_team_plan
    from pacing.team_result import TeamPacing
    from pacing.team_schedule import plan_from_laps
    from pacing.team_search import TeamSearch, optimize_team
    from pacing.team_sensitivity import (
        TeamSensitivity,
        team_sensitivities,
        team_sensitivity_report,
    )
    from pacing.team_simulation import TeamSimulation, replay_optimum, simulate_team


def __getattr__(name: str) -> Any:
    """Import an exported name on first use (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'pacing' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
