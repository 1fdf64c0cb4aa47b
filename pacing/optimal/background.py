"""A compiled NLP built in the background while CasADi's virtual machine solves.

An NLP too small to pay for a compile before its first solve (:data:`pacing.optimal.
nlp_cache.AUTO_COMPILE_VARIABLES`) but large enough that its VM solves take seconds
(:data:`BACKGROUND_COMPILE_VARIABLES` or more) is compiled beside its solve: its C sources
are generated at once (CasADi, in the calling thread: its graphs are not shared across
threads), then gcc compiles and links them in a thread of this process while the VM
solves, and the library is stored in the cache like any compile's
(:func:`pacing.optimal.nlp_cache.build_library`: under the entry's build lock, atomically,
with its checksum). The next solve in the process (:meth:`PendingLibrary.library`) and the
next command load it from the cache.

The thread is not a daemon: a process that ends while gcc runs waits for it, so a library is
stored whole or not at all. A Ctrl-C at the terminal reaches gcc too (the signal goes to the
whole process group) and nothing is stored; a command interrupted so ends at once
(``os._exit``), which may leave the build's temporary directory and its lock behind: the
next compile of that NLP takes the lock over, with a warning. A pool's worker (a sweep's)
compiles nothing in the background: it is terminated, not ended. A failed compile is told
once, at the next solve's pick-up, and the process compiles no more
(:func:`pacing.optimal.nlp_cache.compile_unavailable`).
"""

from __future__ import annotations

import multiprocessing
import os
import shutil
import tempfile
import threading
import warnings

import casadi as ca

from pacing import _cache_files
from pacing.optimal import nlp_cache

__all__ = ["BACKGROUND_COMPILE_VARIABLES", "PendingLibrary", "start"]

BACKGROUND_COMPILE_VARIABLES = 8_000
"""Variables from which ``"auto"`` compiles an NLP in the background on a cache miss (below
:data:`pacing.optimal.nlp_cache.AUTO_COMPILE_VARIABLES`, where it compiles at once). Measured
on 2 cores (benchmarks/README.md, "Compile what pays"): the 20 km (12,187 variables) solves
in the VM in 5.1 s of CPU (24 iterations) against 1.4 s of generation, 7.6 s of gcc and 2.1 s
compiled; in the background gcc was done before the VM's solve (no wait at the end), and the
next solve took 1.9 s of CPU. The 10 km (6,217) stays in the VM: 6.1 s of CPU against 6.3 s
of gcc alone."""


class PendingLibrary:
    """A compile under way in a thread (:func:`start`); :meth:`library` once it is done."""

    def __init__(self, key: str, directory: str, sources: list[str], compiler: str):
        self.key = key
        self.error: BaseException | None = None
        self._thread = threading.Thread(
            target=self._build,
            args=(directory, sources, compiler),
            name="pacing-nlp-compile",
            daemon=False,
        )
        self._thread.start()

    def _build(self, directory: str, sources: list[str], compiler: str) -> None:
        """Compile ``sources``, store the library under the entry's lock; no CasADi here."""
        try:
            final = nlp_cache._entry_path(self.key)
            with nlp_cache._exclusive(nlp_cache._lock_path(self.key)):
                if not os.path.lexists(final):  # else built by another meanwhile
                    library = os.path.join(directory, os.path.basename(final))
                    nlp_cache._compile(compiler, sources, library)
                    nlp_cache._store(library, final)
        except BaseException as exc:  # told at the pick-up, in the solving thread
            self.error = exc
        finally:
            shutil.rmtree(directory, ignore_errors=True)

    def ready(self) -> bool:
        """Whether the compile has ended (stored, failed or interrupted)."""
        return not self._thread.is_alive()

    def wait(self, timeout_s: float | None = None) -> bool:
        """Wait for the compile to end, at most ``timeout_s``; whether it has."""
        self._thread.join(timeout_s)
        return self.ready()

    def library(self) -> str | None:
        """The stored library once the compile has ended, checked as any cache entry's.

        None while gcc runs, or when the compile failed (warned once, and no later compile
        is tried in this process) or was interrupted.
        """
        if not self.ready():
            return None
        if self.error is not None:
            if isinstance(self.error, Exception):
                _remember(self.error, stacklevel=4)
            return None
        return nlp_cache.cached_library(self.key)


def _remember(exc: Exception, *, stacklevel: int) -> None:
    """Warn once that the background compile failed; no later compile in this process."""
    if nlp_cache._UNAVAILABLE:
        return
    nlp_cache._UNAVAILABLE.append(str(exc))
    warnings.warn(
        f"compiling the NLP in the background failed ({exc}); this process solves in "
        "CasADi's virtual machine (the same optimum, slower)",
        RuntimeWarning,
        stacklevel=stacklevel,
    )


def start(
    nlp: dict[str, ca.MX], derivatives: dict[str, ca.MX] | None = None
) -> PendingLibrary | None:
    """Start compiling ``nlp`` in the background if it is worth it; None if not.

    Worth it: :data:`BACKGROUND_COMPILE_VARIABLES` or more variables (and not so many that
    it is compiled at once), not a pool's worker (a daemon process), a gcc, no earlier
    failure in this process, no good entry in the cache, and no other process building it
    (its build lock held: the next lookup finds its library). ``derivatives`` as for
    :func:`pacing.optimal.nlp_cache.build_library`.
    """
    if int(nlp["x"].numel()) < BACKGROUND_COMPILE_VARIABLES:
        return None
    if multiprocessing.current_process().daemon:
        return None  # a pool's worker is terminated, not ended: its gcc would be orphaned
    compiler = nlp_cache._compiler()
    if compiler is None or nlp_cache.compile_unavailable() or nlp_cache.compiles_at_once(nlp):
        return None
    try:
        key = nlp_cache.nlp_key(nlp)
        found, _, ours = nlp_cache._lookup(key)
        if found or not ours or os.path.isdir(nlp_cache._lock_path(key)):
            return None
        cache = _cache_files.private_directory(nlp_cache.cache_directory())
        directory = tempfile.mkdtemp(prefix=".build-", dir=cache)
    except (RuntimeError, OSError):  # an unreadable or unwritable cache: the VM, quietly
        return None
    try:
        sources = nlp_cache._sources(nlp, key, directory, derivatives)
    except BaseException as exc:
        shutil.rmtree(directory, ignore_errors=True)
        if not isinstance(exc, (RuntimeError, OSError)):
            raise
        _remember(exc, stacklevel=4)  # CasADi could not generate it: the VM, told once
        return None
    return PendingLibrary(key, directory, sources, compiler)
