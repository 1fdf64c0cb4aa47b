"""Problem files: TOML with units in the key names, strictly checked.

A problem file has the tables ``[rider]``, ``[bike]``, ``[environment]``, ``[velodrome]`` and
``[event]``, and optionally ``[profile]`` (a generic power profile) and top-level ``name`` and
``description``. Every table may carry ``source`` and ``<key>_source`` strings saying where
values came from. ``[velodrome]`` may name a built-in or file velodrome with
``preset = "saint-quentin"`` (or a path relative to the problem file) and override its keys.

An unknown key, a missing required key or a value out of range is a ``ValueError`` whose
one-line message names the file and the key.
"""

from __future__ import annotations

import dataclasses
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from pacing.problem import SECTIONS, GenericProfile, Problem, field_names
from pacing.velodrome import Velodrome

REQUIRED_SECTIONS = ("rider", "bike", "environment", "velodrome", "event")
"""Tables every problem file must have (so nothing is assumed silently)."""

REQUIRED_KEYS = {
    "rider": ("mass_kg", "cp_w", "w_prime_j"),
    "event": ("distance_m",),
}
"""Keys that have no default in a problem file."""

DEFAULT_PROBLEM = "default"
"""Name of the built-in default problem: a 4 km pursuit on the generic 250 m track."""


def _builtin_dir(kind: str = "") -> Path:
    base = resources.files("pacing") / "problems"
    return Path(str(base / kind)) if kind else Path(str(base))


def builtin_problems() -> list[str]:
    """Names of the problems shipped with the package."""
    return sorted(p.stem for p in _builtin_dir().glob("*.toml"))


def builtin_velodromes() -> list[str]:
    """Names of the velodromes shipped with the package."""
    return sorted(p.stem for p in _builtin_dir("velodromes").glob("*.toml"))


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except (IsADirectoryError, UnicodeDecodeError, PermissionError) as exc:
        raise ValueError(f"{path}: cannot be read as a TOML text file ({exc})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML ({exc})") from None


def resolve(name_or_path: str | Path, kind: str = "") -> Path:
    """Find a problem (``kind=""``) or velodrome (``kind="velodromes"``) by name or path."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists() or len(path.parts) > 1:
        return path
    candidate = _builtin_dir(kind) / f"{name_or_path}.toml"
    if candidate.exists():
        return candidate
    known = builtin_velodromes() if kind == "velodromes" else builtin_problems()
    what = "velodrome" if kind == "velodromes" else "problem"
    raise ValueError(
        f"no built-in {what} named {name_or_path!r} and no such file (built-in: {', '.join(known)})"
    )


def _section_kwargs(cls, table: dict[str, Any], section: str, where: str) -> dict[str, Any]:
    """Keep the dataclass fields of ``table``; reject unknown keys, drop ``source`` notes."""
    if not isinstance(table, dict):
        raise ValueError(f"{where}: '{section}' must be a table, got {table!r}")
    known = field_names(cls)
    kwargs = {}
    for key, value in table.items():
        if key in known:
            kwargs[key] = tuple(value) if isinstance(value, list) else value
        elif key == "source" or (key.endswith("_source") and key[: -len("_source")] in known):
            if not isinstance(value, str):
                raise ValueError(f"{where}: '{section}.{key}' must be a string, got {value!r}")
        else:
            raise ValueError(
                f"{where}: unknown key '{section}.{key}' (known keys: {', '.join(known)})"
            )
    return kwargs


def _build(cls, kwargs: dict[str, Any], section: str, where: str):
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def load_velodrome(name_or_path: str | Path) -> Velodrome:
    """Read a velodrome TOML file (a built-in name or a path)."""
    path = resolve(name_or_path, "velodromes")
    data = _read_toml(path)
    kwargs = _section_kwargs(Velodrome, data, "velodrome", str(path))
    kwargs.setdefault("name", path.stem)
    return _build(Velodrome, kwargs, "velodrome", str(path))


def _velodrome_from_table(table: dict[str, Any], base_dir: Path, where: str) -> Velodrome:
    if not isinstance(table, dict):
        raise ValueError(f"{where}: 'velodrome' must be a table, got {table!r}")
    table = dict(table)
    preset = table.pop("preset", None)
    overrides = _section_kwargs(Velodrome, table, "velodrome", where)
    if preset is None:
        return _build(Velodrome, overrides, "velodrome", where)
    if not isinstance(preset, str):
        raise ValueError(f"{where}: 'velodrome.preset' must be a name or path, got {preset!r}")
    relative = base_dir / preset
    base = load_velodrome(relative if relative.suffix == ".toml" else preset)
    try:
        return dataclasses.replace(base, **overrides)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def _parse_value(text: str) -> Any:
    """A ``--set`` value as TOML (numbers, booleans, quoted strings, lists) or a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(data: dict[str, Any], overrides: list[str], where: str) -> dict[str, Any]:
    """Apply ``SECTION.KEY=VALUE`` overrides to raw problem data (before it is checked)."""
    data = {k: dict(v) if isinstance(v, dict) else v for k, v in data.items()}
    for item in overrides:
        key, sep, text = item.partition("=")
        section, dot, name = key.strip().partition(".")
        if not sep or not dot or not name:
            raise ValueError(f"--set {item!r}: expected SECTION.KEY=VALUE, e.g. rider.cda_m2=0.19")
        if section not in SECTIONS:
            raise ValueError(
                f"--set {item!r}: unknown section {section!r} (known: {', '.join(SECTIONS)})"
            )
        allowed = field_names(SECTIONS[section]) + (["preset"] if section == "velodrome" else [])
        if name not in allowed:
            raise ValueError(
                f"--set {item!r}: unknown key '{section}.{name}' (known keys: {', '.join(allowed)})"
            )
        data.setdefault(section, {})[name] = _parse_value(text.strip())
        if section == "rider" and name in ("height_m", "drag_coefficient"):
            data[section].pop("cda_m2", None)
    return data


def problem_from_dict(data: dict[str, Any], where: str = "<problem>", base_dir: Path | None = None):
    """Build a :class:`Problem` from parsed TOML data; ``where`` names it in errors."""
    base_dir = base_dir or Path.cwd()
    known_top = set(SECTIONS) | {"name", "description", "source"}
    for key in data:
        if key not in known_top:
            known = ", ".join(sorted(known_top))
            raise ValueError(f"{where}: unknown key '{key}' (known: {known})")
    for section in REQUIRED_SECTIONS:
        if section not in data:
            raise ValueError(f"{where}: missing table [{section}]")
    parts = {}
    for section, cls in SECTIONS.items():
        if section == "velodrome":
            parts[section] = _velodrome_from_table(data[section], base_dir, where)
            continue
        if section not in data:
            continue
        kwargs = _section_kwargs(cls, data[section], section, where)
        for key in REQUIRED_KEYS.get(section, ()):
            if key not in kwargs:
                raise ValueError(f"{where}: missing required key '{section}.{key}'")
        if section == "rider" and "cda_m2" not in kwargs:
            if "height_m" in kwargs or "drag_coefficient" in kwargs:
                kwargs["cda_m2"] = None
            else:
                raise ValueError(
                    f"{where}: missing 'rider.cda_m2' (or 'rider.height_m' and "
                    "'rider.drag_coefficient' for the frontal area of eq. 15)"
                )
        elif section == "rider" and ("height_m" in kwargs and "drag_coefficient" in kwargs):
            raise ValueError(
                f"{where}: give either 'rider.cda_m2' or 'rider.height_m' with "
                "'rider.drag_coefficient', not both"
            )
        parts[section] = _build(cls, kwargs, section, where)
    name = data.get("name", Path(where).stem)
    if not isinstance(name, str):
        raise ValueError(f"{where}: 'name' must be a string, got {name!r}")
    return Problem(name=name, **parts)


def load_problem(name_or_path: str | Path | None = None, overrides: list[str] | None = None):
    """Read a problem by built-in name or path (default: the built-in default problem).

    Parameters
    ----------
    name_or_path : str or Path, optional
        A built-in name (see :func:`builtin_problems`) or a TOML file.
    overrides : list of str, optional
        ``SECTION.KEY=VALUE`` changes applied before checking, as ``pacing --set`` does.
    """
    path = resolve(name_or_path or DEFAULT_PROBLEM)
    data = _read_toml(path)
    if not overrides:
        return problem_from_dict(data, str(path), path.parent)
    data = apply_overrides(data, overrides, str(path))
    try:
        return problem_from_dict(data, str(path), path.parent)
    except ValueError as exc:
        # Blame the override, not the file, when the bad value came from --set.
        message = str(exc)
        for item in overrides:
            key = item.partition("=")[0].strip()
            if key and key in message:
                detail = message.removeprefix(f"{path}: ")
                raise ValueError(f"--set {item}: {detail}") from None
        raise


__all__ = [
    "DEFAULT_PROBLEM",
    "GenericProfile",
    "apply_overrides",
    "builtin_problems",
    "builtin_velodromes",
    "load_problem",
    "load_velodrome",
    "problem_from_dict",
]
