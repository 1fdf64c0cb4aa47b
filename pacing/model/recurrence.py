"""The first-order linear recurrence of the W' balance models, vectorised.

Both W' balance models of :mod:`pacing.model.energy` integrate, interval by interval, a quantity
(the W' spent) that decays by a factor and grows by an amount on each interval::

    y[0] = start,    y[i+1] = exp(exponent[i]) y[i] + addend[i]

with ``exponent <= 0``. :func:`decaying_sum` evaluates it without a Python loop over the
samples, from its closed form

    y[m] = exp(L[m]) (y[k] + sum_{k <= i < m} addend[i] exp(-L[i+1])),

``L[m]`` the sum of the exponents from sample ``k`` to ``m``. The samples are cut into
blocks over which ``L`` falls by at most :data:`BLOCK_SPAN` (the recurrence is restarted at
each block's first sample), so ``exp(-L)`` stays within ``[1, e]``: no overflow however long
the ride, and with non-negative addends (every term then positive, no cancellation) the
result is the loop's to round-off (a relative error of order the number of samples times
the machine epsilon, like the loop's own). Where every exponent is 0 (W' only spent) it is
one cumulative sum, the loop's additions in the loop's order.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["BLOCK_SPAN", "decaying_sum"]

BLOCK_SPAN = 1.0
"""Largest fall of the summed exponent within one block [-]: ``exp(-L)`` stays below e."""


def decaying_sum(exponent: ArrayLike, addend: ArrayLike, start: float = 0.0) -> np.ndarray:
    """``y[0] = start``, ``y[i+1] = exp(exponent[i]) y[i] + addend[i]``, without a loop.

    Parameters
    ----------
    exponent : array_like
        Logarithm of each step's decay factor [-], ``(n,)``, finite and <= 0.
    addend : array_like
        What each step adds after the decay [unit of y], ``(n,)``; >= 0 for the round-off
        guarantee of the module's text.
    start : float
        ``y[0]`` [unit of y].

    Returns
    -------
    numpy.ndarray
        ``y``, ``(n + 1,)``.
    """
    exponent = np.asarray(exponent, dtype=float)
    addend = np.asarray(addend, dtype=float)
    if exponent.shape != addend.shape or exponent.ndim != 1:
        raise ValueError(
            f"decaying_sum: exponent and addend must be 1-D of one length, got shapes "
            f"{exponent.shape} and {addend.shape}"
        )
    if not np.all(exponent <= 0):  # also rejects NaN
        raise ValueError("decaying_sum: every exponent must be <= 0 (a decay, not a growth)")
    y = np.empty(exponent.size + 1)
    y[0] = start
    if not np.sum(exponent) > -BLOCK_SPAN:
        # The block of each sample: how many spans its summed exponent has fallen.
        level = np.floor(np.concatenate([[0.0], -np.cumsum(exponent)]) / BLOCK_SPAN)
        edges = [0, *(np.flatnonzero(np.diff(level)) + 1).tolist(), y.size]
    else:  # one block (a pursuit's whole ride, mostly)
        edges = [0, y.size]
    for first, end in itertools.pairwise(edges):
        if first > 0:  # into the block by one step of the recurrence itself
            y[first] = math.exp(exponent[first - 1]) * y[first - 1] + addend[first - 1]
        if end - first > 1:
            _block(y, exponent[first : end - 1], addend[first : end - 1], first)
    return y


def _block(y: np.ndarray, exponent: np.ndarray, addend: np.ndarray, first: int) -> None:
    """Fill ``y[first + 1 : first + 1 + len(exponent)]`` from ``y[first]`` (closed form)."""
    fallen = np.cumsum(exponent)  # L of samples first + 1, first + 2, ...
    terms = np.empty(exponent.size + 1)
    terms[0] = y[first]
    if fallen[-1] == 0.0:  # no decay in the block: the loop's own additions
        terms[1:] = addend
        y[first + 1 : first + 1 + exponent.size] = np.cumsum(terms)[1:]
        return
    grown = np.exp(-fallen)  # in [1, e]: exp(L) is its inverse, one exp fewer
    terms[1:] = addend * grown
    y[first + 1 : first + 1 + exponent.size] = np.cumsum(terms)[1:] / grown
