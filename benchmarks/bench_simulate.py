"""Speed and accuracy of the forward simulation (run by hand: python benchmarks/bench_simulate.py).

Prints a Markdown table of the measured figures; copy it into benchmarks/README.md with the
machine it ran on. Every figure is a wall-clock median over repeats in this process.

``--floor`` measures instead what bounds the compiled RK4 step: the same 26,000-step
roll-out as built, then in the optimiser's form of the model (``build_model()``) with the
lean angle's solve (eq. 9-10) written other ways or left out, and on a flat straight track
(the physics changed on purpose, to find the floor; nothing else uses it).
"""

import contextlib
import dataclasses
import math
import os
import platform
import sys
import warnings

import numpy as np
from _timing import clock, once  # benchmarks/_timing.py

from pacing import integrate, postprocess, simulation
from pacing.model import dynamics as model
from pacing.model import physics
from pacing.model.dynamics import build_model, parameter_vector
from pacing.model.energy import TauModel, w_prime_balance_differential, w_prime_balance_integral
from pacing.problem import Problem
from pacing.profile import power_source


def rollout_only(problem, dt, jit, seconds, lean=simulation.LEAN_NEWTON_ITERATIONS):
    """Just the CasADi rollout calls for ``seconds`` of riding (no post-processing).

    ``lean``: the Newton steps on the lean, the simulator's by default (None: the optimiser's).
    """
    steps = max(1, round(integrate.CHUNK_S / dt))
    rollout, backend = integrate.rollout_function(dt, steps, jit, lean)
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
    xs, rec = np.empty((steps, 2)), np.empty((steps, len(integrate.RECORD_NAMES)))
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


def breakdown(problem, dt):
    """Medians [s] of simulate(), its roll-out and its two W' balances at step ``dt``."""
    source = power_source(problem, None, False, where="simulate")
    pv = parameter_vector(problem.parameters())
    stop = min(source.stop_s + source.hold_s, integrate.time_limit_s(problem.event.distance_m))

    def roll():
        return integrate.roll_out(
            [0.0, 0.0], source.power_at, pv, dt, distance_m=problem.event.distance_m,
            stop_s=stop, lean_iterations=simulation.LEAN_NEWTON_ITERATIONS,
        )  # fmt: skip

    grid, _ = roll()
    end, _ = postprocess.end_of_ride(grid, problem, source, pv)
    series, *_ = postprocess.series_of(problem, grid, end, TauModel.SKIBA_2012, None)
    rider = dataclasses.replace(problem.rider, cp_w=problem.cp_at_venue_w)  # as simulate()

    def balances():
        postprocess.w_prime_balances(
            series["time_s"], series["power_w"], rider, TauModel.SKIBA_2012, None
        )

    total, low = clock(lambda: simulation.simulate(problem, dt=dt))
    return total, low, clock(roll)[0], clock(balances)[0], series["time_s"].size


def lean_tangent_form(speed, kappa, com_height):
    """eq. 9-10 solved for tan(lean), no trigonometry in the iterations (``--floor`` only).

    ``tan(lean) (1 - L_m kappa sin(lean)) = v^2 kappa / g`` from its first-order guess in
    ``L_m kappa``, two Newton steps (round-off over 0-25 m/s, radii 15-60 m), one atan.
    """
    xp = physics.backend(speed, kappa, com_height)
    t0, tilt = speed**2 * kappa / physics.GRAVITY, com_height * kappa
    t = t0 / (1 - tilt * t0 / xp.sqrt(1 + t0 * t0))
    for _ in range(2):
        w = 1 / xp.sqrt(1 + t * t)
        t = t - (t * (1 - tilt * t * w) - t0) / (1 - tilt * t * w * (1 + w * w))
    return math.pi / 2 - xp.atan(t)


@contextlib.contextmanager
def patched(module, name, value):
    """``module.name`` replaced, the model and roll-outs rebuilt; restored afterwards."""
    saved = getattr(module, name)
    setattr(module, name, value)
    try:
        for cache in (integrate.step._STEPS, integrate.rollout._ROLLOUTS):
            cache.clear()
        build_model.cache_clear()
        yield
    finally:
        setattr(module, name, saved)
        for cache in (integrate.step._STEPS, integrate.rollout._ROLLOUTS):
            cache.clear()
        build_model.cache_clear()


def floor():
    """The 26,000-step compiled roll-out with the lean solve written other ways or left out."""
    problem = Problem()
    variants = [
        ("the optimiser's form: point-mass guess, 3 Newton steps (sin, cos each)", None),
        ("tangent form: 2 Newton steps without trigonometry, one atan", lean_tangent_form),
        (
            "point-mass lean only, atan(v^2 kappa / g) (not the model: a bound)",
            lambda v, k, lm: math.pi / 2 - physics.backend(v, k, lm).atan(v**2 * k / 9.80665),
        ),
        (
            "upright everywhere, no lean solve (not the model: a bound)",
            lambda v, k, lm: 0 * v + math.pi / 2,
        ),
    ]
    backend, n, _, (med, low) = rollout_only(problem, 0.01, True, 260.0)
    steps = simulation.LEAN_NEWTON_ITERATIONS
    instructions = integrate.step_function(0.01, lean_iterations=steps).n_instructions()
    rows = [
        (
            f"the simulator's, as built: {simulation.LEAN_NEWTON_ITERATIONS} Newton steps, sines "
            f"and cosines by identities (lean_solution); {instructions} instructions",
            n,
            med,
            low,
            backend,
        )
    ]
    for name, lean in variants:
        context = (
            contextlib.nullcontext() if lean is None else patched(physics, "tipping_angle", lean)
        )
        with context:
            backend, n, _, (med, low) = rollout_only(problem, 0.01, True, 260.0, None)
            instructions = integrate.step_function(0.01).n_instructions()
        rows.append((f"{name}; {instructions} instructions", n, med, low, backend))
    flat = lambda s, p: (0 * s, 0 * s + 0.2)  # noqa: E731
    with patched(model, "track_at", flat), patched(physics, "tipping_angle", variants[3][1]):
        backend, n, _, (med, low) = rollout_only(problem, 0.01, True, 260.0, None)
        instructions = integrate.step_function(0.01).n_instructions()
    rows.append(
        (
            f"flat straight track, no lean (the rest of the model); {instructions} instructions",
            n,
            med,
            low,
            backend,
        )
    )
    print("| roll-out variant (dt = 0.01 s) | steps | median | min |")
    print("|---|---|---|---|")
    for name, n, med, low, backend in rows:
        print(f"| {name} ({backend}) | {n} | {1e3 * med:.1f} ms | {1e3 * low:.1f} ms |")


def newton_rows(problem, reference):
    """The 4 km at the default step with each count of Newton steps on the lean, against the
    simulator's (:data:`pacing.simulation.LEAN_NEWTON_ITERATIONS`): finish, worst split, and
    the roll-out's cost (26,000 steps at 0.01 s, numpy buffers, compiled)."""
    rows, saved = [], simulation.LEAN_NEWTON_ITERATIONS
    finish = reference.finish_time_s
    try:
        for lean in (1, 2, 3):
            simulation.LEAN_NEWTON_ITERATIONS = lean
            ride = simulation.simulate(problem)
            worst = max(
                abs(a.time_s - b.time_s) for a, b in zip(ride.splits, reference.splits, strict=True)
            )
            _, n, _, (med, low) = rollout_only(problem, 0.01, True, 260.0, lean)
            rows.append(
                (
                    f"{lean} Newton step(s) on the lean: 4 km finish; minus the simulator's "
                    f"({saved}); worst half-lap split; roll-out of {n} steps",
                    f"{ride.finish_time_s:.9f} s; {1e6 * (ride.finish_time_s - finish):+.3f} us; "
                    f"{1e6 * worst:.3f} us; {1e3 * med:.1f} ms (min {1e3 * low:.1f})",
                )
            )
    finally:
        simulation.LEAN_NEWTON_ITERATIONS = saved
    return rows


def main():
    rows = []
    problem = Problem()

    t_model, _ = once(build_model)
    t_step, _ = once(lambda: integrate.step_function(0.01))
    steps = round(integrate.CHUNK_S / 0.01)
    t_vm, _ = once(lambda: integrate.rollout_function(0.01, steps, jit=False))
    t_jit, (_, backend) = once(lambda: integrate.rollout_function(0.01, steps, jit=True))
    rows.append(("build: pacing.model.dynamics.build_model()", f"{1e3 * t_model:.0f} ms"))
    rows.append(("build: RK4 step function (SX, cse), dt = 0.01 s", f"{1e3 * t_step:.0f} ms"))
    rows.append((f"build: rollout of {steps} steps, CasADi VM", f"{1e3 * t_vm:.0f} ms"))
    rows.append(
        (
            f"build: same rollout JIT-compiled (gcc {' '.join(integrate.ROLLOUT_FLAGS)}) -> "
            f"{backend}",
            f"{1e3 * t_jit:.0f} ms",
        )
    )

    reference = simulation.simulate(problem)
    finish = reference.finish_time_s
    rows.append(
        (
            f"4 km finish, generic profile, RK4 dt = {simulation.RK4_DT_S:g} s (default)",
            f"{finish:.6f} s",
        )
    )

    rows.extend(newton_rows(problem, reference))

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
        result = simulation.simulate(problem, jit=jit)
        med, low = clock(lambda jit=jit: simulation.simulate(problem, jit=jit))
        rows.append(
            (
                f"simulate(), 4 km, default dt = {simulation.RK4_DT_S:g} s ({result.backend})",
                f"{1e3 * med:.1f} ms (min {1e3 * low:.1f})",
            )
        )

    for dt in (0.05, 0.01):
        total, low, roll, balances, samples = breakdown(problem, dt)
        rows.append(
            (
                f"simulate(), 4 km, dt = {dt:g} s: total; roll-out; both W' balances "
                f"({samples} samples); the rest",
                f"{1e3 * total:.1f} ms (min {1e3 * low:.1f}); {1e3 * roll:.1f}; "
                f"{1e3 * balances:.1f}; {1e3 * (total - roll - balances):.1f} ms",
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
        paper = simulation.simulate(problem, paper=True)
        med, low = clock(lambda: simulation.simulate(problem, paper=True), repeats=7)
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
            finish_paper = simulation.simulate(problem, paper=True, dt=dt).finish_time_s
            rows.append((f"paper procedure at dt = {dt:g} s: 4 km finish", f"{finish_paper:.3f} s"))

    # Accuracy against a fine reference, and the cost of each step size.
    fine = simulation.simulate(problem, dt=0.00125).finish_time_s
    for dt in (0.05, 0.02, 0.01, 0.005, 0.0025):
        result = simulation.simulate(problem, dt=dt)
        med, _ = clock(lambda dt=dt: simulation.simulate(problem, dt=dt), repeats=7)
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
    floor() if "--floor" in sys.argv[1:] else main()
