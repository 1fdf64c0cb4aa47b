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
    tan=np.tan,
    atan=np.arctan,
    atan2=np.arctan2,
    sqrt=np.sqrt,
    exp=np.exp,
    fabs=np.abs,
    fmin=np.minimum,
    fmax=np.maximum,
    where=np.where,
    fmod=np.mod,
    floor=np.floor,
    symbolic=False,
)

_CASADI = SimpleNamespace(
    sin=ca.sin,
    cos=ca.cos,
    tan=ca.tan,
    atan=ca.atan,
    atan2=ca.atan2,
    sqrt=ca.sqrt,
    exp=ca.exp,
    fabs=ca.fabs,
    fmin=ca.fmin,
    fmax=ca.fmax,
    where=ca.if_else,
    fmod=ca.fmod,
    floor=ca.floor,
    symbolic=True,
)


def is_symbolic(*values: object) -> bool:
    """Return True if any of ``values`` is a CasADi matrix (SX, MX or DM)."""
    return any(isinstance(v, _CASADI_TYPES) for v in values)


def backend(*values: object) -> SimpleNamespace:
    """Return the math namespace (numpy or CasADi) suited to ``values``."""
    return _CASADI if is_symbolic(*values) else _NUMPY


def asarray_if_numeric(value: object) -> object:
    """Turn lists and scalars into float arrays; leave CasADi objects alone."""
    if is_symbolic(value):
        return value
    return np.asarray(value, dtype=float)
