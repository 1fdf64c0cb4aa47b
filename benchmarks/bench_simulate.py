"""Speed and accuracy of the forward simulation (run by hand: python benchmarks/bench_simulate.py).

Prints a Markdown table of the measured figures; copy it into benchmarks/README.md with the
machine it ran on. Every figure is a wall-clock median over repeats in this process.
"""

import os
import platform
import warnings

import numpy as np
from _timing import clock, once  # benchmarks/_timing.py

from pacing import simulation as sim
from pacing.energy import w_prime_balance_differential, w_prime_balance_integral
from pacing.model import build_model, parameter_vector
from pacing.problem import Problem


def rollout_only(problem, dt, jit, seconds):
    """Just the CasADi rollout calls for ``seconds`` of riding (no post-processing)."""
    steps = max(1, round(sim.CHUNK_S / dt))
    rollout, backend = sim.rollout_function(dt, steps, jit)
    pv = parameter_vector(problem.parameters())
    chunks = int(np.ceil(seconds / (steps * dt)))
    power = np.full((3, steps), 545.0)

    def run():
        x = np.array([0.0, 0.0])
        for _ in range(chunks):
            xs, _ = rollout(x, power, pv)
            x = xs[:, -1]

    buffer, evaluate = rollout.buffer()
    x0, p_in = np.zeros(2), np.full((steps, 3), 545.0)
    xs, rec = np.empty((steps, 2)), np.empty((steps, len(sim.RECORD_NAMES)))
    for i, a in enumerate((x0, p_in, pv)):
        buffer.set_arg(i, memoryview(a))
    buffer.set_res(0, memoryview(xs))
    buffer.set_res(1, memoryview(rec))

    def run_buffer():
        x0[:] = 0.0
        for _ in range(chunks):
            evaluate()
            x0[:] = xs[-1]

    return backend, chunks * steps, clock(run), clock(run_buffer)


def main():
    rows = []
    problem = Problem()

    t_model, _ = once(build_model)
    t_step, _ = once(lambda: sim.step_function(0.01))
    steps = round(sim.CHUNK_S / 0.01)
    t_vm, _ = once(lambda: sim.rollout_function(0.01, steps, jit=False))
    t_jit, (_, backend) = once(lambda: sim.rollout_function(0.01, steps, jit=True))
    rows.append(("build: pacing.model.build_model()", f"{1e3 * t_model:.0f} ms"))
    rows.append(("build: RK4 step function (SX, cse), dt = 0.01 s", f"{1e3 * t_step:.0f} ms"))
    rows.append((f"build: rollout of {steps} steps, CasADi VM", f"{1e3 * t_vm:.0f} ms"))
    rows.append(
        (f"build: same rollout JIT-compiled (gcc -O2) -> {backend}", f"{1e3 * t_jit:.0f} ms")
    )

    reference = sim.simulate(problem)
    finish = reference.finish_time_s
    rows.append(
        (f"4 km finish, generic profile, RK4 dt = {sim.RK4_DT_S:g} s (default)", f"{finish:.6f} s")
    )

    for jit in (True, False):
        name, n, (med, low), (med_b, low_b) = rollout_only(problem, 0.01, jit, finish)
        rows.append(
            (
                f"rollout only, {n} steps ({name}, casadi.DM call)",
                f"{1e3 * med:.1f} ms (min {1e3 * low:.1f})",
            )
        )
        rows.append(
            (
                f"rollout only, {n} steps ({name}, numpy buffers)",
                f"{1e3 * med_b:.1f} ms (min {1e3 * low_b:.1f}); {1e6 * med_b / n:.2f} us/step",
            )
        )

    for jit in (True, False):
        result = sim.simulate(problem, jit=jit)
        med, low = clock(lambda jit=jit: sim.simulate(problem, jit=jit))
        rows.append(
            (
                f"simulate(), 4 km, default dt = {sim.RK4_DT_S:g} s ({result.backend})",
                f"{1e3 * med:.1f} ms (min {1e3 * low:.1f})",
            )
        )

    s = reference.series
    args = (s["time_s"], s["power_w"], problem.rider.cp_w, problem.rider.w_prime_j)
    med_d, _ = clock(lambda: w_prime_balance_differential(*args))
    med_i, _ = clock(lambda: w_prime_balance_integral(*args))
    rows.append(
        (
            f"  of which W' balance, {s['time_s'].size} samples (differential + integral)",
            f"{1e3 * med_d:.1f} + {1e3 * med_i:.1f} ms",
        )
    )

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # paper mode: never below CP
        paper = sim.simulate(problem, paper=True)
        med, low = clock(lambda: sim.simulate(problem, paper=True), repeats=7)
    rows.append(
        (
            "paper mode 4 km finish (0.05 s, primed 0.05 m/s, no pedal limit)",
            f"{paper.finish_time_s:.6f} s",
        )
    )
    rows.append(
        ("simulate(paper=True), 4 km (numpy loop)", f"{1e3 * med:.0f} ms (min {1e3 * low:.0f})")
    )

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for dt in (0.02, 0.01, 0.001):
            finish_paper = sim.simulate(problem, paper=True, dt=dt).finish_time_s
            rows.append((f"paper procedure at dt = {dt:g} s: 4 km finish", f"{finish_paper:.3f} s"))

    # Accuracy against a fine reference, and the cost of each step size.
    fine = sim.simulate(problem, dt=0.00125).finish_time_s
    for dt in (0.05, 0.02, 0.01, 0.005, 0.0025):
        result = sim.simulate(problem, dt=dt)
        med, _ = clock(lambda dt=dt: sim.simulate(problem, dt=dt), repeats=7)
        rows.append(
            (
                f"dt = {dt:g} s: 4 km time minus dt = 0.00125 s",
                f"{1e6 * (result.finish_time_s - fine):+.3f} us; simulate() {1e3 * med:.1f} ms",
            )
        )

    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}"
    )
    print()
    print("| measurement | value |")
    print("|---|---|")
    for name, value in rows:
        print(f"| {name} | {value} |")


if __name__ == "__main__":
    main()
