"""Numerical back end shared by the physics functions: numpy for numbers, CasADi for symbols.

Every physics function is written once against the small namespace returned by
:func:`backend`, so the same source evaluates floats, numpy arrays and CasADi expressions.
"""

from __future__ import annotations

from types import SimpleNamespace

import casadi as ca
import numpy as np

_CASADI_TYPES = (ca.SX, ca.MX, ca.DM)

_NUMPY = SimpleNamespace(
    sin=np.sin,
    cos=np.cos,
    atan=np.arctan,
    sqrt=np.sqrt,
    exp=np.exp,
    fabs=np.abs,
    fmin=np.minimum,
    fmax=np.maximum,
    fmod=np.mod,
    symbolic=False,
)

_CASADI = SimpleNamespace(
    sin=ca.sin,
    cos=ca.cos,
    atan=ca.atan,
    sqrt=ca.sqrt,
    exp=ca.exp,
    fabs=ca.fabs,
    fmin=ca.fmin,
    fmax=ca.fmax,
    fmod=ca.fmod,
    symbolic=True,
)


def is_symbolic(*values: object) -> bool:
    """Return True if any of ``values`` is a CasADi matrix (SX, MX or DM)."""
    return any(isinstance(v, _CASADI_TYPES) for v in values)


def backend(*values: object) -> SimpleNamespace:
    """Return the math namespace (numpy or CasADi) suited to ``values``."""
    return _CASADI if is_symbolic(*values) else _NUMPY
