"""The compiled NLP's pieces: the Hessian and the Jacobian from the NLP told its fixed inputs.

A coarse NLP (a 1 km race, degree 1) as in tests/test_nlp_cache.py, in a cache directory of
the test's own.
"""

import shutil
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from pacing import _gcc
from pacing.optimal import nlp_cache
from pacing.optimal.optimizer import Collocation, IpoptSettings, PacingOptimizer
from pacing.problem import Event, Problem

COARSE = Collocation(intervals=16, degree=1, time_intervals=4)
PROBLEM = Problem(event=Event(distance_m=1000.0))
NEEDS_GCC = pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc on PATH")


def _optimizer(compile_mode):
    return PacingOptimizer(PROBLEM, COARSE, solver=IpoptSettings(compile=compile_mode))


@pytest.fixture(autouse=True)
def fresh_cache(monkeypatch, tmp_path):
    monkeypatch.setenv(nlp_cache.CACHE_ENV, str(tmp_path / "cache"))
    monkeypatch.setattr(nlp_cache, "_UNAVAILABLE", [])


def _functions(nlp):
    solver = ca.nlpsol("solver", "ipopt", nlp, {"expand": False})
    return solver.get_function("nlp_hess_l"), solver.get_function("nlp_jac_g")


def test_the_told_nlp_has_the_same_hessian_and_jacobian():
    transcription = _optimizer("no").transcription
    nlp, told = transcription.nlp, transcription.derivative_nlp
    rng = np.random.default_rng(1)
    x = rng.uniform(0.5, 2.0, nlp["x"].shape[0])
    p = np.asarray(_optimizer("no").statement.parameters, dtype=float)
    lam_g = rng.normal(size=nlp["g"].shape[0])
    for mine, theirs, args in zip(
        _functions(nlp), _functions(told), ([x, p, 1.0, lam_g], [x, p]), strict=True
    ):
        a, b = mine(*args)[-1], theirs(*args)[-1]
        assert a.sparsity() == b.sparsity()
        # the same operations on the same numbers: equal to round-off
        np.testing.assert_allclose(np.asarray(b.nonzeros()), np.asarray(a.nonzeros()),
                                   rtol=1e-12, atol=0.0)  # fmt: skip


def test_the_sources_are_four_pieces_and_the_told_ones_smaller(tmp_path):
    transcription = _optimizer("no").transcription
    nlp, key = transcription.nlp, nlp_cache.nlp_key(transcription.nlp)
    told = nlp_cache._sources(nlp, key, str(tmp_path / "told"), transcription.derivative_nlp)
    plain = nlp_cache._sources(nlp, key, str(tmp_path / "plain"))
    names = [Path(s).name for s in told]
    assert names == [
        "pacing_part_hessian.c",
        "pacing_part_jacobian.c",
        "pacing_part_gradient.c",
        "pacing_part_rest.c",
    ]
    hessian, jacobian, gradient, rest = (Path(s).read_text() for s in told)
    assert "nlp_hess_l" in hessian and "nlp_jac_g" not in hessian
    assert "nlp_jac_g" in jacobian and "nlp_hess_l" not in jacobian
    assert "int nlp_grad(" in gradient and "nlp_jac_g" not in gradient
    for name in ("nlp_grad_f", "nlp_g", "nlp_f", nlp_cache._marker(key)):
        assert f"int {name}(" in rest
    for name in ("nlp_hess_l(", "nlp_jac_g(", "nlp_grad("):
        assert name not in rest
    for mine, theirs in zip(told[:2], plain[:2], strict=True):
        assert Path(mine).stat().st_size < Path(theirs).stat().st_size


@NEEDS_GCC
def test_a_library_with_told_pieces_gives_the_vms_optimum_and_multipliers():
    compiled, vm = _optimizer("yes"), _optimizer("no")
    assert compiled.library is not None
    a, b = compiled.solve(), vm.solve()
    assert a.success and b.success and a.solver.compiled
    # as tests/test_nlp_cache.py: far inside IPOPT's tol (1e-8); lam_p from the NLP itself
    assert a.finish_time_s == pytest.approx(b.finish_time_s, rel=1e-10)
    assert np.allclose(a.raw["x"], b.raw["x"], rtol=1e-8, atol=1e-8)
    assert np.allclose(a.raw["lam_p"], b.raw["lam_p"], rtol=1e-6, atol=1e-9)


@NEEDS_GCC
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="binary arrays: Linux only")
def test_a_library_with_its_index_arrays_binary_gives_the_vms_optimum(monkeypatch):
    """The coarse NLP's arrays are small: with the threshold at 16 the pieces move some (its
    gradient's only large array is zero-initialised, ``{0}``, and stays)."""
    monkeypatch.setattr(_gcc, "BINARY_ARRAY_ELEMENTS", 16)
    moved, incbin = [], _gcc._incbin
    monkeypatch.setattr(_gcc, "_incbin", lambda *args: moved.append(args[0]) or incbin(*args))
    compiled, vm = _optimizer("yes"), _optimizer("no")
    assert compiled.library is not None
    pieces = {symbol.split("_part_")[1].split("_")[0] for symbol in moved}
    assert pieces == {"hessian", "jacobian", "rest"}
    a, b = compiled.solve(), vm.solve()
    assert a.success and b.success and a.solver.compiled
    assert a.finish_time_s == pytest.approx(b.finish_time_s, rel=1e-10)
    assert np.allclose(a.raw["x"], b.raw["x"], rtol=1e-8, atol=1e-8)
    assert np.allclose(a.raw["lam_p"], b.raw["lam_p"], rtol=1e-6, atol=1e-9)


def test_the_hessian_and_gradient_pieces_get_their_own_flags(monkeypatch):
    seen = {}

    def record(sources, library, *, flags, timeout_s, gcc, source_flags):
        seen.update(zip((Path(s).name for s in sources), source_flags, strict=True))
        return library

    monkeypatch.setattr(nlp_cache._gcc, "compile_library", record)
    names = ("hessian", "jacobian", "gradient", "rest")
    nlp_cache._compile("gcc", [f"d/pacing_part_{n}.c" for n in names], "d/lib.so")
    assert seen == {
        "pacing_part_hessian.c": nlp_cache.HESSIAN_FLAGS,
        "pacing_part_jacobian.c": nlp_cache.COMPILER_FLAGS,
        "pacing_part_gradient.c": nlp_cache.GRADIENT_FLAGS,
        "pacing_part_rest.c": nlp_cache.COMPILER_FLAGS,
    }


def test_each_piece_is_compiled_with_its_flags():
    commands = nlp_cache._gcc.piece_commands("gcc", ["a.c", "b.c"], ["a.o", "b.o"],
                                             [("-O0",), ("-O1", "-g")])  # fmt: skip
    assert commands == [
        ["gcc", "-O0", "-fPIC", "-c", "a.c", "-o", "a.o"],
        ["gcc", "-O1", "-g", "-fPIC", "-c", "b.c", "-o", "b.o"],
    ]
    with pytest.raises(ValueError, match="2 sources, 2 objects and 1 sets of flags"):
        nlp_cache._gcc.piece_commands("gcc", ["a.c", "b.c"], ["a.o", "b.o"], [("-O0",)])
