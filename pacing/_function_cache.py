"""Compiled CasADi functions kept on disk, so that a new process loads what an earlier compiled.

The simulator's roll-outs (:mod:`pacing.integrate.rollout`, and the calibration's tangent
roll-outs) take 0.7-3 s to compile with gcc, which a fit of 0.3 s or a simulation of 0.05 s
would pay again in every process. :func:`compiled_or_vm` keeps each compiled library in
``functions/`` under the cache directory of the compiled NLPs
(:func:`pacing._cache_files.cache_directory`), under a name made of :func:`function_key`: a
hash of the function's serialised form (its whole graph: the step, the number of steps, the
model's equations), the CasADi version, the compiler's identity and flags, the platform and
:data:`FORMAT`. A later process with the same function loads the library in milliseconds.

The trust model and the writing are the NLP cache's (:mod:`pacing.optimal.nlp_cache`, with
the same pieces: :mod:`pacing._cache_files`, :mod:`pacing._cache_lock`): the directory is
made 0700, an entry and its checksum are written 0600 and atomically under a build lock (two
processes missing one entry compile it once), an entry not this user's alone is refused
with a warning and left (the function is then compiled for the process alone, as without a
cache), one whose bytes fail its checksum or that lacks its key's marker symbol is removed
with a warning and compiled again. A cache directory that cannot be made or written is no
error: the function is compiled in a temporary directory as without a cache.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import platform
import shutil
import sys
import tempfile
import warnings
from collections.abc import Sequence

import casadi as ca

from pacing import _cache_files, _cache_lock, _gcc

__all__ = [
    "FORMAT",
    "PREFIX",
    "SUBDIRECTORY",
    "cache_entries",
    "clear_cache",
    "compiled_or_vm",
    "function_directory",
    "function_key",
]

SUBDIRECTORY = "functions"
"""The compiled functions' directory, inside the cache directory."""
PREFIX = "function-"
"""Name of an entry's library, before its key."""
FORMAT = "2"
"""Version of this cache's layout and of the C it is built from, part of every key: a change
rebuilds ("2": the generated C without comments, its large arrays binary)."""
SUFFIX = ".dll" if sys.platform == "win32" else ".so"
_MARKER = "pacing_function_"


def function_directory() -> str:
    """Where the compiled functions are kept: ``functions/`` in the cache directory."""
    return os.path.join(_cache_files.cache_directory(), SUBDIRECTORY)


def function_key(function: ca.Function, flags: Sequence[str], compiler: str) -> str:
    """The cache key of ``function`` compiled by the gcc at ``compiler`` with ``flags``.

    A SHA-256 in hex of the function's serialised form (``Function.serialize``: its graph
    and name), the CasADi version, the compiler's identity (``gcc --version``) and flags,
    the platform and :data:`FORMAT`.
    """
    digest = hashlib.sha256(function.serialize().encode())
    identity = _gcc.compiler_identity(compiler)
    for part in (ca.__version__, identity, *flags, sys.platform, platform.machine(), FORMAT):
        digest.update(b"\0" + part.encode())
    return digest.hexdigest()


def _entry_path(key: str) -> str:
    return os.path.join(function_directory(), f"{PREFIX}{key[:40]}{SUFFIX}")


def _lock_path(key: str) -> str:
    return os.path.join(function_directory(), f"{_cache_lock.PREFIX}{key}")


def _marker(key: str) -> str:
    return _MARKER + key[:40]


def _loads(path: str, key: str) -> bool:
    """Whether the library ``path`` loads and carries ``key``'s marker."""
    try:
        ca.external(_marker(key), path)
    except RuntimeError:  # built for another key
        return False
    return True


def _build(function: ca.Function, key: str, flags: Sequence[str], timeout_s: float) -> str:
    """Compile ``function`` with ``key``'s marker into its entry, under its lock; the path.

    Raises RuntimeError if gcc fails or takes longer than ``timeout_s``, or the library does
    not load; KeyboardInterrupt if the compile is interrupted (nothing is stored).
    """
    final = _entry_path(key)
    with _cache_lock.exclusive(_lock_path(key), timeout_s + _cache_lock.STALE_S):
        found, problem, ours = _cache_files.lookup(
            final, lambda path: _loads(path, key), _lock_path(key), locked=True
        )
        if found:  # built by another process while this one waited
            return found
        if not ours:
            raise RuntimeError(f"{problem}: left as it is, not replaced")
        directory = tempfile.mkdtemp(prefix=".build-", dir=os.path.dirname(final))
        try:
            marker = ca.Function(_marker(key), [], [])
            source = _gcc.generate(f"{function.name()}.c", [function, marker], directory)
            library = os.path.join(directory, os.path.basename(final))
            _gcc.compile_library([source], library, flags=flags, timeout_s=timeout_s)
            if not _loads(library, key):
                raise RuntimeError(f"the compiled library {library} does not load")
            _cache_files.store(library, final)
        finally:
            shutil.rmtree(directory, ignore_errors=True)
    return final


def _prepared(function: ca.Function, flags: Sequence[str], compiler: str):
    """``function``'s key and its entry looked up, the directories made; None if no cache.

    None when the cache directory cannot be made or is not this user's alone (warned), or
    the entry there is refused (warned, left as it is).
    """
    try:
        key = function_key(function, flags, compiler)
        _cache_files.private_directory(_cache_files.cache_directory())
        _cache_files.private_directory(function_directory())
        found, problem, ours = _cache_files.lookup(
            _entry_path(key), lambda path: _loads(path, key), _lock_path(key)
        )
    except OSError:  # no cache directory to be had (a read-only home): no cache, quietly
        return None
    except RuntimeError as exc:  # the cache directory is not this user's alone
        _warn(str(exc), "compiling it for this process alone")
        return None
    if problem:
        _warn(problem, "compiling it again" if ours else "compiling it for this process alone")
    return (key, found) if ours else None


def _warn(problem: str, then: str) -> None:
    warnings.warn(f"compiled function not used: {problem}; {then}", RuntimeWarning, stacklevel=5)


def compiled_or_vm(
    function: ca.Function, *, flags: Sequence[str], timeout_s: float, stacklevel: int = 3
) -> tuple[ca.Function, bool]:
    """``function`` compiled, from the cache when an earlier process compiled it; or itself.

    As :func:`pacing._gcc.compiled_or_vm` (the same fall-backs to CasADi's virtual machine,
    remembered for the process, and the same warning), with the library kept in the cache
    (the module's text): a hit loads it, a miss compiles and stores it.

    Returns
    -------
    casadi.Function, bool
        The function to call and whether it is compiled.
    """
    compiler = _gcc.compiler()
    if _gcc.jit_unavailable() or compiler is None:
        return _gcc.compiled_or_vm(function, flags=flags, timeout_s=timeout_s)
    prepared = _prepared(function, flags, compiler)
    if prepared is None:
        return _gcc.compiled_or_vm(
            function, flags=flags, timeout_s=timeout_s, stacklevel=stacklevel + 1
        )
    key, found = prepared
    try:
        path = found or _build(function, key, flags, timeout_s)
        return ca.external(function.name(), path), True
    except OSError:  # the cache directory could not be written: compiled for this process
        return _gcc.compiled_or_vm(
            function, flags=flags, timeout_s=timeout_s, stacklevel=stacklevel + 1
        )
    except Exception as exc:  # a compiler or loader failure: the VM gives the same numbers
        _gcc.remember_failure(function, exc, stacklevel=stacklevel + 1)
        return function, False


def cache_entries() -> list[_cache_files.CacheEntry]:
    """The compiled functions' libraries and leftover builds, oldest first."""
    return _cache_files.entries(function_directory(), PREFIX, SUFFIX)


def clear_cache() -> int:
    """Remove every compiled function (with its checksum) and leftover build; how many.

    Warns
    -----
    RuntimeWarning
        For each file left (not this user's): its path and owner.
    """
    removed = _cache_files.clear(cache_entries())
    with contextlib.suppress(OSError):  # not there, or something left in it
        os.rmdir(function_directory())
    return removed
