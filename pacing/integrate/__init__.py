"""Time integration of the model: one integrator for one rider and a squad.

One piece each, shared by the simulator (:mod:`pacing.simulation`), the gradient through it
(:mod:`pacing.sensitivity`), the calibration's fit and the squad's simulation
(:mod:`pacing.team.simulation`), so that all integrate and place crossings the same way:

- :mod:`pacing.integrate.step`: the classic RK4 step of any right-hand side
  (:func:`rk4_step`), and of the model with the power sampled within the step
  (:func:`step_function`);
- :mod:`pacing.integrate.rollout`: the step rolled out over chunks of time until a distance
  or a time is reached (:func:`roll_out`), compiled to native code when a compiler is
  available (:mod:`pacing._gcc`) and kept on disk for later processes
  (:mod:`pacing._function_cache`), else run in CasADi's virtual machine;
- :mod:`pacing.integrate.crossing`: where distance reaches given values, on the cubic Hermite
  interpolant of distance against time through both ends of a step with the wheel speeds
  there as slopes (fourth order, like the integrator);
- :mod:`pacing.integrate.tangent`: the roll-out with the state's sensitivities carried
  along, and the crossing times' derivatives.
"""

from pacing.integrate.crossing import crossing_function, crossings, hermite, hermite_crossing
from pacing.integrate.rollout import (
    CHUNK_S,
    CHUNKS_RESERVED,
    COMPILE_TIMEOUT_S,
    COMPILER_FLAGS,
    ROLLOUT_FLAGS,
    Grid,
    compile_function,
    compiled_or_vm,
    function_tag,
    jit_unavailable,
    roll_out,
    rollout_function,
)
from pacing.integrate.step import (
    DT_RANGE_S,
    REC,
    RECORD_NAMES,
    check_dt,
    record_at,
    record_function,
    rk4_step,
    step_function,
    time_limit_s,
)
from pacing.integrate.tangent import (
    TANGENT_EXTRA,
    crossing_derivatives,
    roll_out_tangent,
    tangent_rollout_function,
)

__all__ = [
    "CHUNKS_RESERVED",
    "CHUNK_S",
    "COMPILER_FLAGS",
    "COMPILE_TIMEOUT_S",
    "DT_RANGE_S",
    "REC",
    "RECORD_NAMES",
    "ROLLOUT_FLAGS",
    "TANGENT_EXTRA",
    "Grid",
    "check_dt",
    "compile_function",
    "compiled_or_vm",
    "crossing_derivatives",
    "crossing_function",
    "crossings",
    "function_tag",
    "hermite",
    "hermite_crossing",
    "jit_unavailable",
    "record_at",
    "record_function",
    "rk4_step",
    "roll_out",
    "roll_out_tangent",
    "rollout_function",
    "step_function",
    "tangent_rollout_function",
    "time_limit_s",
]
