"""Process pools of the package: a worker leaves Ctrl-C to its parent.

Used by the sweeps (:mod:`pacing.sweeps`); the team search forks its own
(:mod:`pacing.team.workers`, with :func:`quiet_worker`).

Workers are forked where that is safe (Linux, called from the main thread, no thread but
daemons): a forked worker starts at once and holds what the parent built (a sweep's NLP).
Elsewhere they are spawned, and a spawned worker imports the script that started the pool
again: a script that starts one from its top level, not under ``if __name__ ==
"__main__":``, would start one in every worker, and each worker would die at its start
(multiprocessing's RuntimeError, the pool starting new ones for ever). That script is
refused at once with one line that names the guard (:func:`check_guarded`).
"""

from __future__ import annotations

import ast
import linecache
import multiprocessing
import sys
import threading
from collections.abc import Callable, Generator, Iterable
from typing import Any

__all__ = ["can_fork", "check_guarded", "pool_feed", "quiet_worker"]


def quiet_worker() -> None:
    """A pool's worker leaves Ctrl-C to the parent, which stops the pool (an initializer)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def can_fork() -> bool:
    """Whether worker processes may be forked from this one.

    On Linux, when called from the main thread and every other thread is a daemon (a
    notebook kernel's heartbeat and I/O threads, say), and not in a pool's worker itself.
    """
    others = [t for t in threading.enumerate() if t is not threading.current_thread()]
    return (
        sys.platform.startswith("linux")
        and not multiprocessing.current_process().daemon
        and threading.current_thread() is threading.main_thread()
        and all(t.daemon for t in others)
    )


def _is_main_guard(node: ast.stmt) -> bool:
    """Whether ``node`` is ``if __name__ == "__main__":`` (either way round)."""
    if not isinstance(node, ast.If) or not isinstance(node.test, ast.Compare):
        return False
    test = node.test
    if len(test.ops) != 1 or not isinstance(test.ops[0], ast.Eq):
        return False
    sides = [test.left, test.comparators[0]]
    names = [s.id for s in sides if isinstance(s, ast.Name)]
    texts = [s.value for s in sides if isinstance(s, ast.Constant)]
    return names == ["__name__"] and texts == ["__main__"]


def _unguarded_line() -> tuple[str, int] | None:
    """The script and line, at its top level and outside the guard, that led to this call."""
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if main is None or not path:
        return None  # an interactive session or ``python -c``: nothing is imported again
    frame = sys._getframe(1)
    while frame is not None and not (
        frame.f_globals is vars(main) and frame.f_code.co_name == "<module>"
    ):
        frame = frame.f_back  # type: ignore[assignment]  # f_back is None at the bottom
    if frame is None:
        return None
    try:  # the script's source, as tracebacks read it (linecache): only where workers spawn
        tree = ast.parse("".join(linecache.getlines(path)), path)
    except (SyntaxError, ValueError):
        return None
    line = frame.f_lineno
    for node in tree.body:
        end = getattr(node, "end_lineno", node.lineno) or node.lineno
        if node.lineno <= line <= end:
            guarded = isinstance(node, ast.If) and _is_main_guard(node)
            guarded = guarded and any(
                b.lineno <= line <= (b.end_lineno or b.lineno) for b in getattr(node, "body", [])
            )
            return None if guarded else (str(path), line)
    return None


def check_guarded(what: str) -> None:
    """Refuse to spawn workers from a script's top level outside ``if __name__ == "__main__":``.

    Raises
    ------
    RuntimeError
        One line naming ``what`` started them, the script and its line, and the guard.
    """
    found = _unguarded_line()
    if found is not None:
        path, line = found
        raise RuntimeError(
            f"{what}: worker processes started from the top level of {path} (line {line}) "
            'would run it again each; put the script\'s work under `if __name__ == "__main__":`'
            " or use workers=1"
        )


def _context(what: str):
    if can_fork():
        return multiprocessing.get_context("fork")
    check_guarded(what)
    return multiprocessing.get_context("spawn")


def pool_feed(
    function: Callable[[Any], Any],
    work: Iterable[Any],
    workers: int,
    follow: Callable[[Any], Any] | None = None,
    what: str = "pacing",
) -> Generator[Any]:
    """``function`` of each item of ``work`` in ``workers`` processes, as they finish.

    ``follow(result)``, after each result, may give one more item to do (None: none): work
    that depends on what came back. ``what`` names the caller in the error of an unguarded
    script (:func:`check_guarded`).

    However it ends (done, an error, Ctrl-C, the caller closing the generator) the pool is
    terminated and joined, and its semaphores are released at once: an interrupted command
    ends with ``os._exit``, which skips the finalisers that would release them, and Python's
    resource tracker would then warn of "leaked semaphore objects". A KeyboardInterrupt is
    raised again afresh after the pool is gone (the one caught holds the pool in its
    traceback).
    """
    import gc
    import queue

    pool = _context(what).Pool(workers, initializer=quiet_worker)
    finished: queue.SimpleQueue = queue.SimpleQueue()
    running = 0
    interrupted = False

    def submit(pool: Any, item: Any) -> None:
        nonlocal running
        pool.apply_async(
            function,
            (item,),
            callback=lambda value: finished.put((True, value)),
            error_callback=lambda exc: finished.put((False, exc)),
        )
        running += 1

    try:
        for item in work:
            submit(pool, item)
        while running:
            ok, value = finished.get()
            running -= 1
            if not ok:
                raise value
            yield value
            more = None if follow is None else follow(value)
            if more is not None:
                submit(pool, more)
        pool.close()
    except KeyboardInterrupt:
        interrupted = True
    finally:
        pool.terminate()
        pool.join()
        del pool
        gc.collect()  # the pool's queues, and with them its semaphores (unlinked)
    if interrupted:
        raise KeyboardInterrupt
