"""Large integer arrays of generated C moved into binary files: the same numbers, compiled."""

import re
import shutil
import sys

import casadi as ca
import numpy as np
import pytest

from pacing import _gcc

NEEDS_GCC = pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc on PATH")
LINUX = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="ELF and GNU as only")

SIZE = 3 * _gcc.BINARY_ARRAY_ELEMENTS


def _shuffle(size=SIZE):
    """``x -> x[order] * 2`` for a random ``order``: CasADi writes ``order`` as an integer
    array of ``size`` elements, and the output's sparsity as another (a diagonal)."""
    order = np.random.default_rng(7).permutation(size)
    x = ca.MX.sym("x", size)
    return ca.Function("shuffle", [x], [x[order.tolist()] * 2]), order


def _text(path):
    with open(path, encoding="utf-8") as handle:
        return handle.read()


def _library(tmp_path, function):
    source = _gcc.generate("shuffle.c", [function], str(tmp_path))
    library = str(tmp_path / "shuffle.so")
    _gcc.compile_library([source], library, flags=("-Og",), timeout_s=300)
    return source, ca.external("shuffle", library)


@NEEDS_GCC
@LINUX
def test_large_arrays_leave_the_source_and_give_the_same_numbers(tmp_path):
    function, order = _shuffle()
    source, compiled = _library(tmp_path, function)
    text = _text(source)
    assert not re.search(rf"casadi_int casadi_\w+\[{SIZE}\] = ", text)  # none left to parse
    assert ".incbin" in text
    binaries = sorted(tmp_path.glob("*.bin"))
    assert binaries
    assert any(np.array_equal(np.fromfile(b, dtype=np.int64), order) for b in binaries)
    x = np.arange(SIZE, dtype=float) + 0.5
    assert np.array_equal(np.asarray(compiled(x)).ravel(), 2 * x[order])
    assert np.array_equal(np.asarray(compiled(x)), np.asarray(function(x)))


@NEEDS_GCC
def test_small_arrays_stay_as_casadi_wrote_them(tmp_path):
    function, order = _shuffle(_gcc.BINARY_ARRAY_ELEMENTS // 4)
    source, compiled = _library(tmp_path, function)
    assert ".incbin" not in _text(source)
    assert not list(tmp_path.glob("*.bin"))
    x = np.linspace(0.0, 1.0, order.size)
    assert np.array_equal(np.asarray(compiled(x)).ravel(), 2 * x[order])


@LINUX
@pytest.mark.parametrize("size", [_gcc.BINARY_ARRAY_ELEMENTS - 1, _gcc.BINARY_ARRAY_ELEMENTS])
def test_the_threshold_is_the_arrays_length(tmp_path, size):
    source = _gcc.generate("shuffle.c", [_shuffle(size)[0]], str(tmp_path))
    moved = [np.fromfile(b, dtype=np.int64) for b in tmp_path.glob("*.bin")]
    assert any(a.size == size for a in moved) == (size >= _gcc.BINARY_ARRAY_ELEMENTS)
    assert (".incbin" in _text(source)) == (size >= _gcc.BINARY_ARRAY_ELEMENTS)


@pytest.mark.parametrize("body", ["1, 2, x", "1, 2", "1, 2, 3, 4", "1.5, 2, 3", ""])
def test_a_body_that_is_not_its_size_in_integers_is_not_moved(body):
    assert _gcc._integers(body, 3) is None


def test_a_body_of_integers_is_read_whole():
    values = _gcc._integers("0, 1, 2,\n  -3, 4611686018427387904", 5)
    assert values is not None and values.tolist() == [0, 1, 2, -3, 2**62]


@NEEDS_GCC
@pytest.mark.parametrize("name", ['a "quoted" place', "a \\ place", "a\nplace", "a\rplace"])
def test_a_directory_the_assembler_cannot_quote_keeps_the_c_initialisers(tmp_path, name):
    directory = tmp_path / name
    directory.mkdir()
    function, order = _shuffle()
    source, compiled = _library(directory, function)
    assert ".incbin" not in _text(source)
    assert re.search(rf"casadi_int casadi_\w+\[{SIZE}\] = ", _text(source))
    x = np.arange(SIZE, dtype=float)
    assert np.array_equal(np.asarray(compiled(x)).ravel(), 2 * x[order])


def test_other_platforms_keep_the_c_initialisers(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "platform", "darwin")
    source = _gcc.generate("shuffle.c", [_shuffle()[0]], str(tmp_path))
    assert ".incbin" not in _text(source)
    assert not list(tmp_path.glob("*.bin"))


def test_generated_c_has_no_comments_repeating_the_index_lists(tmp_path):
    source = _gcc.generate("shuffle.c", [_shuffle()[0]], str(tmp_path))
    longest = max(len(line) for line in _text(source).splitlines())
    assert longest < 1000, longest  # a verbose CasADi comment lists every index: 100 kB
