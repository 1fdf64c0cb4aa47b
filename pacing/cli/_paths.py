"""Output paths of the ``pacing`` command, checked before any work is done.

The rules:

- an output (``--json``, ``--csv``, ``--plot``) never overwrites an input (``--problem``,
  ``--velodrome``, ``--power``, ``--splits``, ``BASE``, ``OTHER``), compared by resolved path,
  nor another output of the same command;
- its directory must exist and it must not be a directory itself;
- ``--plot OUT`` needs an image suffix matplotlib can write (``.png``, ``.pdf``, ``.svg``, ...),
  so the file written is exactly ``OUT``;
- ``report --out DIR`` must not hold an input under a name the report writes.

A broken rule is a ValueError (exit status 2) naming the options and the path.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

__all__ = ["INPUT_OPTIONS", "OUTPUT_OPTIONS", "check_paths", "image_suffixes"]

INPUT_OPTIONS = {
    "problem": "--problem",
    "velodrome": "--velodrome",
    "power": "--power",
    "splits": "--splits",
    "base": "BASE",
    "other": "OTHER",
}
"""Argument destinations that name files read, with the option as the user typed it."""

OUTPUT_OPTIONS = {"json": "--json", "csv": "--csv", "plot": "--plot"}
"""Argument destinations that name files written."""


def image_suffixes() -> tuple[str, ...]:
    """File suffixes matplotlib writes figures to (``.png``, ``.pdf``, ``.svg``, ...)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(f".{name}" for name in sorted(FigureCanvasBase.get_supported_filetypes()))


def _same_file(a: Path, b: Path) -> bool:
    if a.resolve() == b.resolve():
        return True
    try:
        return os.path.samefile(a, b)  # hard links
    except OSError:
        return False


def _given(args, options: dict[str, str]) -> list[tuple[str, Path]]:
    return [
        (flag, Path(value))
        for dest, flag in options.items()
        if isinstance(value := getattr(args, dest, None), str | os.PathLike) and str(value)
    ]


def _check_output(flag: str, path: Path) -> None:
    if path.is_dir():
        raise ValueError(f"{flag} {path}: is a directory; give a file name")
    parent = path.resolve().parent
    if not parent.is_dir():
        raise ValueError(f"{flag} {path}: no directory {parent} to write into")
    if flag == "--plot" and path.suffix.lower() not in (suffixes := image_suffixes()):
        what = f"{path.suffix!r} is not an image suffix" if path.suffix else "no image suffix"
        raise ValueError(f"--plot {path}: {what}; use one of {', '.join(suffixes)}")


def _check_report_dir(out: Path, inputs: list[tuple[str, Path]]) -> None:
    from pacing.report import FIGURE_CAPTIONS, REPORT_FILES

    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: exists and is not a directory")
    written = {*REPORT_FILES.values(), *(f"{name}.png" for name in FIGURE_CAPTIONS)}
    for flag, path in inputs:
        if path.name in written and _same_file(path.parent, out):
            raise ValueError(
                f"--out {out} would overwrite the input {flag} {path}: choose another directory"
            )


def check_paths(args: argparse.Namespace) -> None:
    """Refuse output paths that would overwrite an input, each other, or not be what was asked.

    Raises
    ------
    ValueError
        Naming the option, the path and the rule it breaks.
    """
    inputs, outputs = _given(args, INPUT_OPTIONS), _given(args, OUTPUT_OPTIONS)
    for number, (flag, path) in enumerate(outputs):
        for in_flag, in_path in inputs:
            if _same_file(path, in_path):
                raise ValueError(
                    f"{flag} {path} is the input {in_flag} {in_path}: refusing to overwrite "
                    "an input; choose another path"
                )
        for other_flag, other_path in outputs[:number]:
            if _same_file(path, other_path):
                raise ValueError(f"{other_flag} and {flag} both write {path}: give two paths")
        _check_output(flag, path)
    out = getattr(args, "out", None)
    if isinstance(out, str) and out:
        _check_report_dir(Path(out), inputs)
