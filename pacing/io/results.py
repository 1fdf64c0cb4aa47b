"""Writing results: JSON documents and CSV time series.

Generic over what produced them (simulation or optimisation): a result is a dict of scalar
summary values, a list of splits (dicts with at least ``distance_m`` and ``time_s``) and a
dict of equal-length 1-D series keyed by name with the unit in the name (``time_s``,
``power_w``). Numbers are written as JSON numbers; NaN and infinities, which JSON does not
have, become ``null``.
"""

from __future__ import annotations

import csv
import dataclasses
import enum
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "check_series",
    "clock",
    "jsonable",
    "result_document",
    "write_json",
    "write_series_csv",
]


def jsonable(value: Any) -> Any:
    """``value`` as plain JSON data.

    Numpy arrays and scalars become lists and numbers, NaN and infinities None, enums their
    values, dataclasses and mappings dicts, tuples and other sequences lists, paths strings.
    """
    if isinstance(value, enum.Enum):
        return jsonable(value.value)
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        number = float(value)
        return number if math.isfinite(number) else None
    if isinstance(value, str) or value is None:
        return value
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, Sequence | set | frozenset):
        return [jsonable(v) for v in value]
    raise ValueError(f"cannot write {type(value).__name__} {value!r} as JSON")


def check_series(series: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Series as 1-D numpy arrays of one length; ValueError naming the odd one out."""
    arrays = {}
    length = None
    for name, values in series.items():
        array = np.asarray(values)
        if array.ndim != 1:
            raise ValueError(f"series {name!r} must be 1-D, got shape {array.shape}")
        if length is None:
            length, first = array.size, name
        elif array.size != length:
            raise ValueError(
                f"series {name!r} has {array.size} values but {first!r} has {length}; all "
                f"series must have one length"
            )
        arrays[str(name)] = array
    return arrays


def result_document(
    summary: Mapping[str, Any],
    series: Mapping[str, Any],
    splits: Sequence[Mapping[str, Any]],
) -> dict[str, Any]:
    """One JSON-ready document: the summary's keys, ``splits`` and ``series``.

    Parameters
    ----------
    summary : mapping
        Scalar results and other JSON-able values (must not use the keys ``splits`` or
        ``series``).
    series : mapping of str to 1-D array_like
        Equal-length time series, keyed by name with unit (``time_s``, ``power_w``).
    splits : sequence of mappings
        Each with at least ``distance_m`` [m] and ``time_s`` [s].

    Returns
    -------
    dict
        ``{**summary, "splits": [...], "series": {...}}`` as plain JSON data.
    """
    for key in ("splits", "series"):
        if key in summary:
            raise ValueError(f"summary must not have the key {key!r}; pass it separately")
    for i, split in enumerate(splits):
        missing = [key for key in ("distance_m", "time_s") if key not in split]
        if missing:
            raise ValueError(f"split {i} has no {', '.join(missing)}: {dict(split)!r}")
    document = jsonable(dict(summary))
    document["splits"] = jsonable(list(splits))
    document["series"] = jsonable(check_series(series))
    return document


def write_json(path: str | os.PathLike, document: Mapping[str, Any]) -> Path:
    """Write a document (see :func:`result_document`) to ``path`` as indented JSON."""
    path = Path(path)
    text = json.dumps(jsonable(document), indent=1, allow_nan=False)
    try:
        path.write_text(text + "\n", encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path


def _cell(value) -> str:
    if isinstance(value, bool | np.bool_):
        return "1" if value else "0"
    if isinstance(value, int | np.integer):
        return str(int(value))
    number = float(value)
    return f"{number:.10g}" if math.isfinite(number) else ""


def write_series_csv(
    path: str | os.PathLike,
    series: Mapping[str, Any],
    *,
    comments: Sequence[str] = (),
) -> Path:
    """Write equal-length series as CSV: ``#`` comment lines, a header of names, one row each.

    Numbers carry 10 significant digits; NaN is an empty cell. A series with ``time_s`` and
    ``power_w`` columns reads back with :func:`pacing.io.power.read_csv`.

    Parameters
    ----------
    path : str or os.PathLike
        File to write.
    series : mapping of str to 1-D array_like
        Columns, in order.
    comments : sequence of str
        Lines written first, each prefixed with ``# ``.
    """
    path = Path(path)
    arrays = check_series(series)
    columns = [array.tolist() for array in arrays.values()]
    try:
        with path.open("w", newline="", encoding="utf-8") as file:
            for line in comments:
                for part in str(line).splitlines():
                    file.write(f"# {part}\n")
            writer = csv.writer(file, lineterminator="\n")
            writer.writerow(arrays)
            for row in zip(*columns, strict=True):
                writer.writerow([_cell(v) for v in row])
    except OSError as exc:
        raise ValueError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path


def clock(seconds: float | None, decimals: int = 3) -> str:
    """``m:ss.sss`` for a time in seconds (``"-"`` for None or NaN)."""
    if seconds is None or not math.isfinite(seconds):
        return "-"
    scale = 10**decimals
    total = round(seconds * scale)
    minutes, rest = divmod(total, 60 * scale)
    width = 3 + decimals if decimals else 2
    return f"{minutes}:{rest / scale:0{width}.{decimals}f}"
