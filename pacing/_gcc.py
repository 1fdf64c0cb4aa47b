"""The compile service: CasADi functions generated as C, compiled by gcc, loaded again.

Both users of compiled code go through it with their own flags and time limits: the roll-outs
and sweeps of the simulator (:mod:`pacing.integrate.rollout`, gcc ``-O3`` or ``-O2``; the
roll-outs kept in the cache directory by :mod:`pacing._function_cache`, a sweep or a function
the cache cannot keep compiled in a private temporary directory that is gone once the library
is loaded) and the compiled NLP cache (:mod:`pacing.optimal.nlp_cache`, ``-Og``, its gradient's
piece ``-O0``, its libraries kept in the cache directory).

- :func:`generate`: functions written as one C file by ``casadi.CodeGenerator``, its large
  integer arrays (on Linux) as binary files beside it that the assembler includes;
- :func:`compile_library`: sources compiled into a shared library within a time limit
  (one source in one gcc call, several compiled in parallel, each from the moment it is
  written, and then linked);
- :func:`compile_function` and :func:`compiled_or_vm`: one function generated, compiled and
  loaded (``casadi.external``), or, when that cannot be done, itself in CasADi's virtual
  machine, the first reason remembered for the process (:func:`jit_unavailable`,
  :func:`remember_failure`);
- :func:`compiler_identity`: the first line of ``gcc --version``, part of the caches' keys.

Every failure is told the same way: gcc past its time limit is stopped and is a RuntimeError
``"gcc took longer than T s"``; gcc exiting non-zero is a RuntimeError ``"gcc exited with
status N: <its last line>"``; gcc stopped by the SIGINT of a Ctrl-C (or Ctrl-C here) is a
KeyboardInterrupt, never a fall-back.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence

import casadi as ca
import numpy as np

from pacing import _atomic

__all__ = [
    "COMPILER",
    "compile_function",
    "compile_library",
    "compiled_or_vm",
    "compiler",
    "compiler_identity",
    "cores",
    "generate",
    "jit_unavailable",
    "piece_commands",
    "remember_failure",
]

COMPILER = "gcc"
"""The C compiler, looked up on PATH."""

POLL_S = 0.02
"""How often a compile looks whether its gcc processes have ended [s]."""

_JIT_UNAVAILABLE: list[str] = []
"""Why this process compiles no function (no gcc, a failed compile), once it is known."""


def compiler() -> str | None:
    """The path of :data:`COMPILER` on PATH, or None."""
    return shutil.which(COMPILER)


@functools.lru_cache(maxsize=4)
def compiler_identity(path: str) -> str:
    """The first line of ``gcc --version`` for the gcc at ``path`` (asked once a process)."""
    done = subprocess.run([path, "--version"], capture_output=True, check=False, timeout=30)
    lines = done.stdout.decode(errors="replace").splitlines()
    return lines[0].strip() if lines else "unknown"


def generate(file_name: str, functions: Sequence[ca.Function], directory: str) -> str:
    """``functions`` written as C into ``directory`` as ``file_name``; the source's path.

    Without CasADi's comments (``verbose`` off: they repeat every index list, and made the
    hour's Jacobian 15.3 MB of C instead of 9.4), and with the large integer arrays in
    binary files beside it (:func:`_binary_arrays`); each file written whole
    (:func:`pacing._atomic.atomic_write`).
    """
    generator = ca.CodeGenerator(file_name, {"verbose": False})
    for function in functions:
        generator.add(function)
    stem = re.sub(r"\W", "_", os.path.splitext(file_name)[0])
    text, arrays = _binary_arrays(generator.dump(), directory, stem)
    os.makedirs(directory, exist_ok=True)  # as CasADi's own ``generate`` does
    for path, data in arrays:
        _atomic.atomic_write(path, data)
    source = os.path.join(directory, file_name)
    _atomic.atomic_write(source, _C_OPEN + text + _C_CLOSE)
    return source


_C_OPEN = '#ifdef __cplusplus\nextern "C" {\n#endif\n\n'
_C_CLOSE = '#ifdef __cplusplus\n} /* extern "C" */\n#endif\n'
"""What ``casadi.CodeGenerator.generate`` writes around the code of its ``dump``."""

BINARY_ARRAY_ELEMENTS = 4096
"""Integer arrays of the generated C from this many elements on are written as binary files
that the assembler includes (``.incbin``), not as C initialisers that gcc parses: the index
lists and sparsity patterns of a long event's NLP, 1.2 million numbers in the hour's
Jacobian, on which gcc spent 2.7 of its 4.7 s (benchmarks/README.md, "Compiled NLP: the
index arrays as binary")."""

_INTEGER_ARRAY = re.compile(
    r"^static const casadi_int (casadi_\w+)\[(\d+)\] = \n  \{([^}]*)\};\n", re.MULTILINE
)


def _binary_arrays(text: str, directory: str, stem: str) -> tuple[str, list[tuple[str, bytes]]]:
    """``text`` (C) with its large integer arrays moved out; the files to write for them.

    Each array of :data:`BINARY_ARRAY_ELEMENTS` or more becomes a file of its values as
    ``casadi_int`` (64-bit, this machine's byte order), named by ``stem`` and its bytes'
    hash (two sources in one directory never share one), and, in the C, an ``extern``
    declaration bound to a local, hidden symbol that a top-level ``asm`` defines in
    ``.rodata`` with ``.incbin``: the same bytes the initialiser gave, without gcc parsing
    them. Only on Linux (ELF, GNU as) and where the directory's absolute path is printable
    and has no double quote or backslash (so that the assembler takes it quoted); elsewhere
    ``text`` is left as CasADi wrote it.
    """
    directory = os.path.abspath(directory)
    linux = sys.platform.startswith("linux")
    if not linux or not directory.isprintable() or any(c in directory for c in '"\\'):
        return text, []
    arrays: list[tuple[str, bytes]] = []

    def binary(match: re.Match[str]) -> str:
        name, size = match.group(1), int(match.group(2))
        values = _integers(match.group(3), size) if size >= BINARY_ARRAY_ELEMENTS else None
        if values is None:
            return match.group(0)
        data = values.tobytes()
        symbol = f"pacing_array_{stem}_{hashlib.sha256(data).hexdigest()[:16]}"
        path = os.path.join(directory, f"{symbol}.bin")
        arrays.append((path, data))
        return f'extern const casadi_int {name}[{size}] __asm__("{symbol}");\n' + _incbin(
            symbol, path, len(data)
        )

    text = _INTEGER_ARRAY.sub(binary, text)
    if arrays:
        text += "typedef char pacing_array_check[sizeof(casadi_int) == 8 ? 1 : -1];\n"
    return text, arrays


def _integers(body: str, size: int) -> np.ndarray | None:
    """The ``size`` comma-separated integers of an initialiser's ``body``, or None."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)  # older numpy's "not all read"
        try:
            values = np.fromstring(body, dtype=np.int64, sep=",")
        except (ValueError, DeprecationWarning):
            return None
    return values if values.size == size else None


def _incbin(symbol: str, path: str, size: int) -> str:
    """A top-level ``asm`` that defines the local read-only ``symbol`` as ``path``'s bytes."""
    lines = (
        ".pushsection .rodata",
        ".balign 16",
        f".hidden {symbol}",
        f".type {symbol}, STT_OBJECT",
        f".size {symbol}, {size}",
        f"{symbol}:",
        f'.incbin \\"{path}\\"',
        ".popsection",
    )
    return "__asm__(" + " ".join(f'"{line}\\n"' for line in lines) + ");\n"


# --------------------------------------------------------------------------------------------
# Running gcc


def _failure(returncode: int, said: bytes) -> None:
    """Raise for a gcc that was interrupted or failed (see the module); nothing if it ran."""
    if returncode == -signal.SIGINT:
        raise KeyboardInterrupt
    if returncode:
        lines = said.decode(errors="replace").strip().splitlines()
        raise RuntimeError(
            f"gcc exited with status {returncode}" + (f": {lines[-1]}" if lines else "")
        )


def _run(command: Sequence[str], timeout_s: float, limit_s: float) -> None:
    """Run one gcc ``command`` for at most ``timeout_s``; ``limit_s`` is the one to name."""
    try:
        done = subprocess.run(command, capture_output=True, check=False, timeout=timeout_s)
    except subprocess.TimeoutExpired:  # run() has killed gcc
        raise RuntimeError(f"gcc took longer than {limit_s:g} s") from None
    _failure(done.returncode, done.stderr)


class _Gcc:
    """One gcc process, its messages kept in a temporary file (a pipe could fill and stall it)."""

    def __init__(self, command: Sequence[str]):
        self.said = tempfile.TemporaryFile()  # noqa: SIM115 (closed by stop(), or below)
        try:
            self.process = subprocess.Popen(
                list(command), stdout=subprocess.DEVNULL, stderr=self.said
            )
        except BaseException:
            self.said.close()
            raise

    def done(self) -> bool:
        """Whether gcc has ended; raise if it failed (:func:`_failure`)."""
        if self.process.poll() is None:
            return False
        self.said.seek(0)
        _failure(self.process.returncode, self.said.read())
        return True

    def stop(self) -> None:
        """Kill gcc if it still runs; close its messages."""
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        self.said.close()


def _wait(running: list[_Gcc], deadline: float, limit_s: float, *, until: int = 0) -> None:
    """Wait until at most ``until`` of ``running`` run, removing those done; raise on failure.

    RuntimeError ``"gcc took longer than limit_s s"`` past ``deadline``.
    """
    while len(running) > until:
        finished = [gcc for gcc in running if gcc.done()]
        for gcc in finished:
            running.remove(gcc)
            gcc.stop()
        if finished:
            continue
        if time.monotonic() > deadline:
            raise RuntimeError(f"gcc took longer than {limit_s:g} s")
        time.sleep(POLL_S)


def _run_all(
    commands: Iterable[Sequence[str]], deadline: float, limit_s: float, jobs: int | None = None
) -> None:
    """Run ``commands``, ``jobs`` at a time (default all), and wait for all until ``deadline``.

    The next command is taken from ``commands`` (a generator may make it) when a place is
    free. The first failure raises; processes still running when one fails, passes the
    deadline or is interrupted are killed.
    """
    running: list[_Gcc] = []
    try:
        for command in commands:
            if jobs is not None:
                _wait(running, deadline, limit_s, until=jobs - 1)
            running.append(_Gcc(command))
        _wait(running, deadline, limit_s)
    finally:
        for gcc in running:
            gcc.stop()


def cores() -> int:
    """The cores this process may run on: how many gcc processes compile at once."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


PieceFlags = Sequence[Sequence[str]] | Callable[[str], Sequence[str]]
"""gcc's flags for each source: one set per source, or a function of the source's path."""


def compile_library(
    sources: Iterable[str],
    library: str,
    *,
    flags: Sequence[str],
    timeout_s: float,
    gcc: str = COMPILER,
    source_flags: PieceFlags | None = None,
) -> str:
    """Compile C ``sources`` into the shared library ``library`` with gcc; its path.

    A list of one source is compiled and linked in one gcc call; otherwise each source is
    compiled to its object (beside it) in parallel, as many at once as there are cores
    (:func:`cores`: more would share them, and the longest piece would finish later), each
    as soon as ``sources`` yields it and a core is free, then they are linked, all within
    ``timeout_s`` together. So a generator that writes each source (:func:`generate`) when
    asked for it writes the next while gcc compiles the ones before; give the longest first.

    Parameters
    ----------
    sources : iterable of str
        Paths of the C files (:func:`generate`), or a generator of them.
    library : str
        Path of the library to make.
    flags : sequence of str
        gcc's flags for the compile (``-fPIC`` and ``-shared`` are added).
    timeout_s : float
        Longest the whole compile may take [s].
    gcc : str
        The compiler to run (a path, or a name on PATH).
    source_flags : sequence of sequences of str, or callable, optional
        gcc's flags for each source, in place of ``flags`` (:func:`piece_commands`): one set
        per source, in order, or a function of the source's path.

    Raises
    ------
    RuntimeError
        If gcc fails or takes longer than ``timeout_s``.
    KeyboardInterrupt
        If the compile is interrupted (the gcc processes started are stopped).
    """
    deadline = time.monotonic() + timeout_s
    if isinstance(sources, Sequence) and len(sources) == 1:
        command = [gcc, *_flags(source_flags, flags, 0, sources[0]), "-fPIC", "-shared"]
        _run([*command, sources[0], "-o", library], timeout_s, timeout_s)
        return library
    objects: list[str] = []

    def commands() -> Iterator[list[str]]:  # each source written when a core is free
        for index, source in enumerate(sources):
            objects.append(os.path.splitext(source)[0] + ".o")
            each = [_flags(source_flags, flags, index, source)]
            yield from piece_commands(gcc, [source], objects[-1:], each)

    _run_all(commands(), deadline, timeout_s, jobs=cores())
    _run_all([[gcc, "-shared", *objects, "-o", library]], deadline, timeout_s)
    return library


def _flags(
    source_flags: PieceFlags | None, flags: Sequence[str], index: int, source: str
) -> Sequence[str]:
    """The gcc flags of the ``index``-th source ``source`` (:func:`compile_library`)."""
    if source_flags is None:
        return flags
    return source_flags(source) if callable(source_flags) else source_flags[index]


def piece_commands(
    gcc: str,
    sources: Sequence[str],
    objects: Sequence[str],
    flags: Sequence[Sequence[str]],
) -> list[list[str]]:
    """The gcc command that compiles each of ``sources`` to its object, with its ``flags``."""
    if not len(sources) == len(objects) == len(flags):
        raise ValueError(
            f"{len(sources)} sources, {len(objects)} objects and {len(flags)} sets of flags"
        )
    return [
        [gcc, *f, "-fPIC", "-c", s, "-o", o]
        for s, o, f in zip(sources, objects, flags, strict=True)
    ]


# --------------------------------------------------------------------------------------------
# One function, compiled and loaded


def compile_function(
    function: ca.Function, *, flags: Sequence[str], timeout_s: float
) -> ca.Function:
    """``function`` generated as C, compiled with gcc and loaded (``casadi.external``).

    The source and library live in a private temporary directory, removed once the library
    is loaded (or the compile failed or was interrupted), so nothing is left behind.

    Raises
    ------
    KeyboardInterrupt
        If the compile is interrupted (Ctrl-C reaches gcc and this process).
    RuntimeError
        If gcc fails or takes longer than ``timeout_s``, or loading fails.
    """
    name = function.name()
    directory = tempfile.mkdtemp(prefix="pacing_jit_")
    try:
        source = generate(f"{name}.c", [function], directory)
        library = os.path.join(directory, f"{name}.so")
        compile_library([source], library, flags=flags, timeout_s=timeout_s)
        return ca.external(name, library)
    finally:
        shutil.rmtree(directory, ignore_errors=True)


def jit_unavailable() -> str | None:
    """Why compiled code is not used in this process (no gcc, a failed compile), or None."""
    return _JIT_UNAVAILABLE[0] if _JIT_UNAVAILABLE else None


def compiled_or_vm(
    function: ca.Function, *, flags: Sequence[str], timeout_s: float, stacklevel: int = 3
) -> tuple[ca.Function, bool]:
    """``function`` compiled (:func:`compile_function`), or itself if that cannot be done.

    Returns the function and whether it is compiled. The first failure (no gcc on PATH, a
    compiler or loader error, a compile past ``timeout_s``) is remembered
    (:func:`jit_unavailable`, which a simulation's notes quote) and no further compile is
    tried in the process; an interrupt is not a failure and propagates.

    Warns
    -----
    RuntimeWarning
        Once, when a compile fails (not when there is no gcc): the reason, and that this
        process runs its functions in the VM from then on; ``stacklevel`` as for
        :func:`warnings.warn`, counted from this function.
    """
    if _JIT_UNAVAILABLE:
        return function, False
    if compiler() is None:
        _JIT_UNAVAILABLE.append("no gcc on PATH")
        return function, False
    try:
        return compile_function(function, flags=flags, timeout_s=timeout_s), True
    except Exception as exc:  # any compiler or loader failure: the VM gives the same numbers
        remember_failure(function, exc, stacklevel=stacklevel + 1)
        return function, False


def remember_failure(function: ca.Function, exc: Exception, *, stacklevel: int) -> None:
    """Remember that compiling ``function`` failed with ``exc`` (:func:`jit_unavailable`).

    No later compile is tried in the process.

    Warns
    -----
    RuntimeWarning
        The reason, and that this process runs its functions in the VM from then on;
        ``stacklevel`` counted from this function.
    """
    _JIT_UNAVAILABLE.append(f"{type(exc).__name__}: {exc}")
    warnings.warn(
        f"compiling {function.name()} failed ({_JIT_UNAVAILABLE[0]}); it and every later "
        f"function of this process run in CasADi's virtual machine (the same numbers, "
        f"slower)",
        RuntimeWarning,
        stacklevel=stacklevel,
    )
