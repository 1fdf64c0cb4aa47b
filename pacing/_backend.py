"""Numerical back end shared by the physics functions: numpy for numbers, CasADi for symbols.

Every physics function is written once against the small namespace returned by
:func:`backend`, so the same source evaluates floats, numpy arrays and CasADi expressions.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import TypeAlias

import casadi as ca
import numpy as np

__all__ = ["Numeric", "backend", "is_symbolic"]

Numeric: TypeAlias = float | np.ndarray | ca.SX | ca.MX | ca.DM
"""A float, a numpy array or a CasADi matrix: what a physics function takes and returns
(the result is of the kind of its inputs, CasADi if any input is)."""

_CASADI_TYPES = (ca.SX, ca.MX, ca.DM)

_FUNCTIONS = (
    # name, numpy, CasADi
    ("sin", np.sin, ca.sin),
    ("cos", np.cos, ca.cos),
    ("atan", np.arctan, ca.atan),
    ("sqrt", np.sqrt, ca.sqrt),
    ("exp", np.exp, ca.exp),
    ("fabs", np.abs, ca.fabs),
    ("fmin", np.minimum, ca.fmin),
    ("fmax", np.maximum, ca.fmax),
    ("fmod", np.mod, ca.fmod),
)
"""Each function of the namespace, as numpy and as CasADi spell it (one list, so the two
namespaces cannot drift apart)."""

_NUMPY = SimpleNamespace(symbolic=False, **{name: f for name, f, _ in _FUNCTIONS})
_CASADI = SimpleNamespace(symbolic=True, **{name: f for name, _, f in _FUNCTIONS})


def is_symbolic(*values: object) -> bool:
    """Return True if any of ``values`` is a CasADi matrix (SX, MX or DM)."""
    return any(isinstance(v, _CASADI_TYPES) for v in values)


def backend(*values: object) -> SimpleNamespace:
    """Return the math namespace (numpy or CasADi) suited to ``values``."""
    return _CASADI if is_symbolic(*values) else _NUMPY
