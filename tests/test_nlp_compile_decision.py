"""Which NLPs ``compile="auto"`` compiles on a cache miss: at once, in the background, or not.

A coarse NLP (a 1 km race, degree 1) as in tests/test_nlp_cache.py, in a cache directory of
the test's own; the size thresholds are monkeypatched so that it counts as small or large.
"""

import dataclasses
import os
import shutil

import numpy as np
import pytest

from pacing.optimal import background, nlp_cache
from pacing.optimal.optimizer import Collocation, IpoptSettings, PacingOptimizer
from pacing.problem import Event, Problem

COARSE = Collocation(intervals=16, degree=1, time_intervals=4)
PROBLEM = Problem(event=Event(distance_m=1000.0))
NEEDS_GCC = pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc on PATH")
NEVER = 10**9


def _optimizer(compile_mode="auto"):
    return PacingOptimizer(PROBLEM, COARSE, solver=IpoptSettings(compile=compile_mode))


@pytest.fixture(autouse=True)
def fresh_cache(monkeypatch, tmp_path):
    monkeypatch.setenv(nlp_cache.CACHE_ENV, str(tmp_path / "cache"))
    monkeypatch.setattr(nlp_cache, "_UNAVAILABLE", [])


@pytest.fixture(scope="module")
def vm_finish():
    return _optimizer("no").solve().timed_s


def _sizes(monkeypatch, *, at_once, aside):
    monkeypatch.setattr(nlp_cache, "AUTO_COMPILE_VARIABLES", at_once)
    monkeypatch.setattr(background, "BACKGROUND_COMPILE_VARIABLES", aside)


def test_the_default_thresholds_keep_the_4_km_in_the_vm_and_compile_the_hour():
    variables = _optimizer("no").transcription.nlp["x"].numel()
    assert variables < background.BACKGROUND_COMPILE_VARIABLES
    # the 4 km has 3,127 variables (VM solve about 1 s), the hour about 44,000 (45-53 s)
    assert background.BACKGROUND_COMPILE_VARIABLES > 3127
    assert background.BACKGROUND_COMPILE_VARIABLES < nlp_cache.AUTO_COMPILE_VARIABLES
    assert nlp_cache.AUTO_COMPILE_VARIABLES < 44_000


def test_a_small_nlp_stays_in_the_vm_on_a_miss(monkeypatch):
    built = []
    monkeypatch.setattr(nlp_cache, "build_library", lambda *a, **k: built.append(a) or "lib")
    optimizer = _optimizer("auto")
    assert optimizer.library is None and optimizer.pending is None and built == []
    assert nlp_cache.cache_entries() == []


@NEEDS_GCC
def test_a_large_nlp_compiles_at_once_to_the_same_answer(monkeypatch, vm_finish):
    _sizes(monkeypatch, at_once=1, aside=1)
    optimizer = _optimizer("auto")
    assert optimizer.library is not None and optimizer.pending is None
    ride = optimizer.solve()
    assert ride.solver.compiled
    np.testing.assert_allclose(ride.timed_s, vm_finish, rtol=1e-10)


def test_no_never_compiles_whatever_the_size(monkeypatch):
    _sizes(monkeypatch, at_once=1, aside=1)
    monkeypatch.setattr(nlp_cache, "build_library", lambda *a, **k: pytest.fail("compiled"))
    monkeypatch.setattr(background, "start", lambda *a, **k: pytest.fail("compiled"))
    optimizer = _optimizer("no")
    assert optimizer.library is None and optimizer.pending is None


@NEEDS_GCC
def test_a_failed_gcc_falls_back_to_the_vm_with_the_same_answer(monkeypatch, vm_finish):
    _sizes(monkeypatch, at_once=1, aside=1)
    monkeypatch.setattr(nlp_cache, "COMPILER_FLAGS", ("-fno-such-option-at-all",))
    with pytest.warns(RuntimeWarning, match=r"compiling the NLP failed \(gcc exited"):
        optimizer = _optimizer("auto")
    assert optimizer.library is None and optimizer.pending is None
    ride = optimizer.solve()
    assert not ride.solver.compiled and ride.timed_s == vm_finish
    assert nlp_cache.cache_entries() == []


@NEEDS_GCC
def test_a_middle_nlp_compiles_in_the_background_for_the_next_solve(monkeypatch, vm_finish):
    _sizes(monkeypatch, at_once=NEVER, aside=1)
    optimizer = _optimizer("auto")
    assert optimizer.library is None and optimizer.pending is not None
    first = optimizer.solve(warm_start=False)  # the VM, unless gcc was done already
    assert optimizer.pending is None or optimizer.pending.wait(600)
    second = optimizer.solve(warm_start=False)
    assert optimizer.library is not None and second.solver.compiled
    for ride in (first, second):
        np.testing.assert_allclose(ride.timed_s, vm_finish, rtol=1e-10)
    [entry] = nlp_cache.cache_entries()  # stored whole, its build directory gone
    assert entry.path == optimizer.library
    assert _optimizer("auto").library == optimizer.library  # the next run loads it


@NEEDS_GCC
def test_a_failed_background_compile_keeps_the_vm_and_says_so(monkeypatch, vm_finish):
    _sizes(monkeypatch, at_once=NEVER, aside=1)
    monkeypatch.setattr(nlp_cache, "COMPILER_FLAGS", ("-fno-such-option-at-all",))
    optimizer = _optimizer("auto")
    assert optimizer.pending is not None and optimizer.pending.wait(600)
    with pytest.warns(RuntimeWarning, match=r"in the background failed \(gcc exited"):
        ride = optimizer.solve()
    assert optimizer.library is None and not ride.solver.compiled
    assert ride.timed_s == vm_finish
    assert nlp_cache.cache_entries() == []  # no half library, no build directory
    assert nlp_cache.compile_unavailable()  # and no later compile in this process
    assert _optimizer("auto").pending is None


@NEEDS_GCC
def test_no_background_compile_while_another_process_builds_it(monkeypatch):
    _sizes(monkeypatch, at_once=NEVER, aside=1)
    nlp = _optimizer("no").transcription.nlp
    lock = nlp_cache._lock_path(nlp_cache.nlp_key(nlp))
    nlp_cache._cache_files.private_directory(nlp_cache.cache_directory())
    os.mkdir(lock)
    assert background.start(nlp) is None
    assert [e.path for e in nlp_cache.cache_entries()] == [lock]  # no build begun


@NEEDS_GCC
def test_a_background_compile_that_cannot_be_generated_keeps_the_vm(monkeypatch, vm_finish):
    _sizes(monkeypatch, at_once=NEVER, aside=1)

    def fails(*args):
        raise RuntimeError("no code for this graph")

    monkeypatch.setattr(nlp_cache, "_sources", fails)
    with pytest.warns(RuntimeWarning, match=r"in the background failed \(no code"):
        optimizer = _optimizer("auto")
    assert optimizer.pending is None and optimizer.solve().timed_s == vm_finish
    assert nlp_cache.cache_entries() == []  # its build directory removed


@NEEDS_GCC
def test_no_background_compile_in_a_pools_worker_nor_for_a_coarse_start(monkeypatch):
    # A pool's worker (a sweep's) is terminated, not ended, so its gcc would be orphaned;
    # a long race's coarse start is solved once. Both solve in the VM on a miss.
    import multiprocessing

    _sizes(monkeypatch, at_once=NEVER, aside=1)
    coarse = PacingOptimizer(PROBLEM, dataclasses.replace(COARSE, coarse=True))
    assert coarse.pending is None and coarse.library is None
    monkeypatch.setattr(multiprocessing.current_process(), "daemon", True, raising=False)
    assert background.start(_optimizer("no").transcription.nlp) is None
    assert nlp_cache.cache_entries() == []


@pytest.mark.parametrize(
    ("given", "expected"),
    [(None, "1"), ({"OPENBLAS_NUM_THREADS": "3"}, "3"), ({"OMP_NUM_THREADS": "2"}, None)],
)
def test_casadis_openblas_runs_one_thread_unless_the_environment_says_otherwise(given, expected):
    # Its threads only spin between MUMPS's factorisations (benchmarks/README.md, "BLAS
    # threads"); the variable must be set before CasADi loads the library, at its first IPOPT.
    import subprocess
    import sys

    names = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")
    env = {k: v for k, v in os.environ.items() if k not in names}
    env.update(given or {})
    code = "import os, pacing.optimal; print(os.environ.get('OPENBLAS_NUM_THREADS'))"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.strip() == str(expected), out.stderr  # OMP_NUM_THREADS alone: unset
