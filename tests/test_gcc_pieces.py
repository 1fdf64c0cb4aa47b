"""The compile service's pieces: compiled as they are written, as many at once as cores."""

import os
import shutil

import casadi as ca
import pytest

from pacing import _gcc

NEEDS_GCC = pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc on PATH")


def _function(name, k):
    x = ca.SX.sym("x")
    return ca.Function(name, [x], [k * ca.sin(x)])


def _written(directory, events, count=3):
    """A generator of ``count`` sources, each written when asked for (noted in ``events``)."""
    for i in range(count):
        events.append(f"write {i}")
        yield _gcc.generate(f"piece{i}.c", [_function(f"f{i}", i + 1)], str(directory))


@NEEDS_GCC
@pytest.mark.parametrize("cores", [1, 2])
def test_pieces_compile_as_written_at_most_cores_at_once(tmp_path, monkeypatch, cores):
    events, running, most = [], [], [0]
    start = _gcc._Gcc.__init__

    def counted(self, command):
        start(self, command)
        running.append(self)
        most[0] = max(most[0], sum(gcc.process.poll() is None for gcc in running))
        events.append("gcc")

    monkeypatch.setattr(_gcc._Gcc, "__init__", counted)
    monkeypatch.setattr(_gcc, "cores", lambda: cores)
    library = str(tmp_path / "lib.so")
    _gcc.compile_library(_written(tmp_path, events), library, flags=("-O1",), timeout_s=300)
    assert events[:2] == ["write 0", "gcc"]  # gcc begins before the next piece is written
    assert 1 <= most[0] <= cores
    for i in range(3):
        assert float(ca.external(f"f{i}", library)(0.5)) == pytest.approx((i + 1) * 0.479425538)


@NEEDS_GCC
def test_a_failing_piece_stops_the_others_and_links_nothing(tmp_path):
    sources = list(_written(tmp_path, []))
    bad = tmp_path / "bad.c"
    bad.write_text("this is not C\n")
    library = tmp_path / "lib.so"
    with pytest.raises(RuntimeError, match="gcc exited with status 1"):
        _gcc.compile_library([*sources, str(bad)], str(library), flags=("-O1",), timeout_s=300)
    assert not library.exists()


@NEEDS_GCC
def test_a_generator_that_fails_stops_the_pieces_started(tmp_path, monkeypatch):
    started = []
    start = _gcc._Gcc.__init__

    def kept(self, command):
        start(self, command)
        started.append(self)

    monkeypatch.setattr(_gcc._Gcc, "__init__", kept)

    def failing():
        yield from _written(tmp_path, [], count=1)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        _gcc.compile_library(failing(), str(tmp_path / "lib.so"), flags=("-O1",), timeout_s=300)
    assert started and all(gcc.process.poll() is not None for gcc in started)
    assert not os.path.exists(tmp_path / "lib.so")
