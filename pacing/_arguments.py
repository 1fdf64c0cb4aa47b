"""Checks of a public function's arguments: a wrong type is a TypeError naming the function.

Every message reads ``"<function>: <argument> must be <what>, got <type> <value>"`` on one
line, so a user who passed a name where an object was expected learns which call and which
argument, and what to pass instead.
"""

from __future__ import annotations

from typing import Any

__all__ = ["ArgumentTypeError", "check_type", "shown"]


class ArgumentTypeError(TypeError, ValueError):
    """An argument of the wrong type; a ValueError too, as these checks always raised one."""


def shown(value: Any, limit: int = 60) -> str:
    """``type value`` for a message: the type's name and the repr, on one line, shortened."""
    text = " ".join(repr(value).split())
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return f"{type(value).__name__} {text}"


def check_type(
    where: str,
    name: str,
    value: Any,
    kinds: type | tuple[type, ...],
    expected: str,
    *,
    optional: bool = False,
    error: type[TypeError] = TypeError,
) -> None:
    """Raise ``error`` naming ``where`` and ``name`` unless ``value`` is one of ``kinds``.

    Parameters
    ----------
    where : str
        The public function (or class) whose argument this is, e.g. ``"compare"``.
    name : str
        The argument's name.
    value : object
        What was passed.
    kinds : type or tuple of type
        The accepted types; a bool is refused unless ``bool`` is one of them.
    expected : str
        What to pass, for the message, e.g. ``"a number of seconds"``.
    optional : bool
        Accept None as well.
    error : type
        The exception class (a TypeError).
    """
    if optional and value is None:
        return
    accepted = kinds if isinstance(kinds, tuple) else (kinds,)
    if (isinstance(value, bool) and bool not in accepted) or not isinstance(value, accepted):
        raise error(f"{where}: {name} must be {expected}, got {shown(value)}")
