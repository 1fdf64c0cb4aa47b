"""An IPOPT solve that Ctrl-C stops and that says it was stopped.

CasADi turns a KeyboardInterrupt met inside a solve into an IPOPT status; :func:`run_solver`
raises it again, so a command can tell an interrupted solve from a failed one.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import casadi as ca


@contextmanager
def _interrupts() -> Iterator[list[int]]:
    """Record a Ctrl-C (SIGINT) during a solve, and still let CasADi stop for it.

    CasADi turns the KeyboardInterrupt it sees into an IPOPT status
    (:data:`pacing.optimal.optimizer.INTERRUPTED`), so the caller could not tell it from a
    failed solve. In the main thread, while the block runs, SIGINT is recorded in the yielded
    list, passed on to the previous handler if it is a Python function, and raised as
    KeyboardInterrupt (which makes CasADi stop iterating); the previous handler is restored
    afterwards. Elsewhere (signals reach the main thread only) nothing changes.
    """
    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return
    previous = signal.getsignal(signal.SIGINT)
    if previous in (signal.SIG_IGN, None):
        yield received
        return

    def record(signum, frame):
        received.append(signum)
        if callable(previous):  # chain: the command's own record of Ctrl-C (or Python's)
            previous(signum, frame)
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, record)
    try:
        yield received
    finally:
        signal.signal(signal.SIGINT, previous)


def run_solver(solver: ca.Function, args: dict[str, Any]) -> dict[str, Any]:
    """Call ``solver``; raise KeyboardInterrupt if Ctrl-C stopped it."""
    with _interrupts() as received:
        try:
            sol = solver(**args)
        except RuntimeError:  # CasADi wraps a KeyboardInterrupt it met in a Function call
            if not received:
                raise
    if received:
        status = str(solver.stats().get("return_status", "unknown"))
        raise KeyboardInterrupt(f"optimisation interrupted ({status})")
    return sol
