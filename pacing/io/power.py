"""Measured power files (CSV, FIT) read into a :class:`PowerProfile`.

A profile keeps the raw samples of the file (no resampling), shifted so that the first sample
with power is at t = 0. Between samples, power is interpolated linearly, also across gaps in
the recording; gaps longer than ``max(GAP_MIN_S, GAP_MEDIAN_FACTOR x median interval)`` are
listed in the profile's ``notes`` and reported by one RuntimeWarning per file, so a dropout
cannot go unnoticed.

CSV files
    A header row names the columns (case-insensitive, surrounding quotes and spaces ignored,
    an optional unit in brackets such as ``Time (s)``, ``Power [W]`` or ``Time (min)``).
    Time is the first column named in :data:`TIME_COLUMNS` and power the first named in
    :data:`POWER_COLUMNS`, in that order of preference; other columns are ignored. The
    delimiter (comma, semicolon, tab, or else runs of spaces) is the one found in the header
    row. Leading lines starting with ``#`` and blank lines are skipped; a UTF-8 byte order
    mark, UTF-16 text and Latin-1 text are accepted. Time cells are numbers, ``mm:ss`` or
    ``hh:mm:ss`` (fractional seconds allowed) or ISO 8601 date-times (UTC unless they carry
    an offset). Numbers are plain decimals: a sign, ASCII digits, one decimal point and an
    exponent (``250``, ``-0.5``, ``2.5e2``); with a semicolon, tab or space delimiter a
    decimal comma (``12,5``) is read as a decimal point. Other spellings Python's ``float``
    takes (``5_50``, non-ASCII digits) are refused. An empty power cell (or ``nan``) is a
    gap: the row is dropped and counted in the notes. Times must increase strictly.
FIT files
    Decoded with ``fitdecode``; see :func:`read_fit`.

Power must be finite, >= 0 and within physical bounds (see :func:`read_power_file`).
"""

from __future__ import annotations

import csv
import io
import math
import numbers
import os
import re
import warnings
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import fitdecode
import numpy as np

from pacing.profile import (
    MAX_POWER_W,
    MAX_SUSTAINED_POWER_W,
    SUSTAINED_WINDOW_S,
    PowerProfile,
    highest_mean_power,
)

__all__ = [
    "GAP_MEDIAN_FACTOR",
    "GAP_MIN_S",
    "POWER_COLUMNS",
    "TIME_COLUMNS",
    "PowerProfile",
    "read_csv",
    "read_fit",
    "read_power_file",
]

TIME_COLUMNS: tuple[tuple[str, float], ...] = (
    ("time_s", 1.0),
    ("time", 1.0),
    ("secs", 1.0),
    ("sec", 1.0),
    ("seconds", 1.0),
    ("elapsed_time", 1.0),
    ("t", 1.0),
    ("minutes", 60.0),
    ("min", 60.0),
)
"""Accepted names of the time column and the seconds per unit of each (PowerTap and WKO
exports give time in ``Minutes``). A unit in brackets overrides the name's unit."""

POWER_COLUMNS: tuple[str, ...] = ("power_w", "power", "watts", "watt", "pwr", "p")
"""Accepted names of the power column [W]."""

_TIME_UNITS = {"s": 1.0, "sec": 1.0, "secs": 1.0, "seconds": 1.0, "min": 60.0, "minutes": 60.0}
_POWER_UNITS = {"w": 1.0, "watts": 1.0}
_MISSING = {"", "nan"}

GAP_MIN_S = 5.0
"""Shortest interval between samples reported as a gap [s]."""

GAP_MEDIAN_FACTOR = 5.0
"""An interval longer than this multiple of the median interval (and than GAP_MIN_S) is a
gap."""

_IRREGULAR_TOLERANCE = 0.01
"""Intervals spread by more than this fraction of the median count as irregular sampling."""

_MAX_LISTED_GAPS = 10

_FIT_MAGIC = b".FIT"
_FIT_EPOCH_POSIX_S = 631065600  # 1989-12-31T00:00:00Z, FIT time 0


@dataclass(frozen=True)
class _Bounds:
    """Physical bounds on the power of a file [W] (see :func:`read_power_file`)."""

    max_power_w: float
    max_sustained_power_w: float


def _bounds(function: str, max_power_w, max_sustained_power_w) -> _Bounds:
    """Check the bounds given to a reader; TypeError or ValueError naming the argument."""
    for name, value in (
        ("max_power_w", max_power_w),
        ("max_sustained_power_w", max_sustained_power_w),
    ):
        if not isinstance(value, numbers.Real) or isinstance(value, bool):
            raise TypeError(
                f"{function}: {name} must be a number [W], got {type(value).__name__} {value!r}"
            )
        if not value > 0:
            raise ValueError(
                f"{function}: {name} must be > 0 W (math.inf turns the bound off), got {value!r}"
            )
    return _Bounds(float(max_power_w), float(max_sustained_power_w))


def _check_power(path, time_s, power_w, bounds: _Bounds, lines=None) -> None:
    """Refuse negative power and power above the bounds, naming the time (and line)."""

    def place(i):
        return f"t = {time_s[i]:g} s" + ("" if lines is None else f" (line {lines[i]})")

    bad = np.flatnonzero(power_w < 0)
    if bad.size:
        raise ValueError(f"{path}: negative power {power_w[bad[0]]:g} W at {place(bad[0])}")
    bad = np.flatnonzero(power_w > bounds.max_power_w)
    if bad.size:
        raise ValueError(
            f"{path}: power {power_w[bad[0]]:g} W at {place(bad[0])} is above the "
            f"{bounds.max_power_w:g} W bound on any sample; if the file is right, read it with "
            f"a higher max_power_w (read_power_file(path, max_power_w=...))"
        )
    mean, start = highest_mean_power(time_s, power_w, SUSTAINED_WINDOW_S)
    if mean > bounds.max_sustained_power_w:
        first = int(np.searchsorted(time_s, start))
        raise ValueError(
            f"{path}: mean power {mean:.0f} W over the {SUSTAINED_WINDOW_S:g} s from "
            f"{place(first) if time_s[first] == start else f't = {start:g} s'} is above the "
            f"{bounds.max_sustained_power_w:g} W sustained bound; if the file is right, read it "
            f"with a higher max_sustained_power_w (read_power_file(path, "
            f"max_sustained_power_w=...))"
        )


def _finish(path, time_s, power_w, notes, bounds: _Bounds, channels=None, lines=None):
    """Shift to t = 0, check the power, analyse the sampling, build the profile.

    Returns the profile and its warnings. ``lines`` are the samples' line numbers, for
    messages.
    """
    time_s = np.asarray(time_s, dtype=float)
    power_w = np.asarray(power_w, dtype=float)
    if time_s[0] != 0:
        notes.append(f"time shifted by {-time_s[0]:g} s so that the first sample is t = 0")
        time_s = time_s - time_s[0]
    _check_power(path, time_s, power_w, bounds, lines)
    step = np.diff(time_s)
    median = float(np.median(step))
    threshold = max(GAP_MIN_S, GAP_MEDIAN_FACTOR * median)
    found = []
    if step.max() - step.min() > _IRREGULAR_TOLERANCE * median:
        notes.append(
            f"irregular sampling: median interval {median:.3g} s, min {step.min():.3g} s, "
            f"max {step.max():.3g} s"
        )
    else:
        notes.append(f"regular sampling every {median:.3g} s")
    gaps = np.flatnonzero(step > threshold)
    if gaps.size:
        total = float(step[gaps].sum())
        longest = gaps[np.argmax(step[gaps])]
        notes.append(
            f"{gaps.size} gap(s) longer than {threshold:g} s, {total:g} s in all; power is "
            f"interpolated linearly across them"
        )
        for i in gaps[:_MAX_LISTED_GAPS]:
            notes.append(f"gap of {step[i]:g} s from t = {time_s[i]:g} s to {time_s[i + 1]:g} s")
        if gaps.size > _MAX_LISTED_GAPS:
            notes.append(f"... and {gaps.size - _MAX_LISTED_GAPS} more gaps")
        found.append(
            f"{path}: {gaps.size} gap(s) longer than {threshold:g} s in the power samples "
            f"({total:g} s in all, longest {step[longest]:g} s at t = {time_s[longest]:g} s); "
            f"power is interpolated linearly across them"
        )
    profile = PowerProfile(time_s, power_w, str(path), tuple(notes), **(channels or {}))
    return profile, found


def _warn_all(messages):
    for message in messages:
        warnings.warn(message, RuntimeWarning, stacklevel=3)


def _as_path(function: str, path) -> Path:
    """``path`` as a Path; TypeError saying what was expected otherwise."""
    if not isinstance(path, str | os.PathLike):
        raise TypeError(
            f"{function}: path must be a str or os.PathLike naming a FIT or CSV power file, "
            f"got {type(path).__name__} {path!r}"
        )
    return Path(path)


def _read_bytes(path: Path) -> bytes:
    """The file's bytes; a ValueError naming it if it cannot be read."""
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ValueError(f"{path} is a directory, not a power file") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot be read ({exc.strerror or exc})") from None


# --------------------------------------------------------------------------------------------
# CSV


def _decode_text(path: Path, data: bytes) -> str:
    """Decode a text file's bytes, rejecting binary content."""
    if not data.strip():
        raise ValueError(f"{path} is empty")
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        try:
            return data.decode("utf-16")
        except UnicodeDecodeError as exc:
            raise ValueError(f"{path} is not readable UTF-16 text ({exc.reason})") from None
    if b"\x00" in data[:65536]:
        hint = (
            "; it looks like a FIT file, read it with read_fit" if data[8:12] == _FIT_MAGIC else ""
        )
        raise ValueError(f"{path} is not a text CSV file: it holds binary data{hint}")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _split_unit(header: str) -> tuple[str, str | None]:
    """Split ``'Power (W)'`` into ``('power', 'w')``; names are lower-cased and stripped."""
    name = header.strip().strip("\"'").strip().lower()
    match = re.fullmatch(r"(.*?)\s*[\(\[]\s*([^\)\]]*?)\s*[\)\]]", name)
    if match:
        return match.group(1), match.group(2)
    return name, None


def _find_time_column(headers):
    parsed = [_split_unit(h) for h in headers]
    for alias, scale in TIME_COLUMNS:
        for i, (name, unit) in enumerate(parsed):
            if name != alias:
                continue
            if unit is None:
                return i, scale
            if unit in _TIME_UNITS:
                return i, _TIME_UNITS[unit]
    return None, None


def _find_power_column(headers):
    parsed = [_split_unit(h) for h in headers]
    for alias in POWER_COLUMNS:
        for i, (name, unit) in enumerate(parsed):
            if name == alias and (unit is None or unit in _POWER_UNITS):
                return i
    return None


def _sniff_delimiter(header_line: str) -> str | None:
    """The most frequent of comma, semicolon and tab in the header; None means whitespace."""
    counts = {d: header_line.count(d) for d in (",", ";", "\t")}
    delimiter = max(counts, key=counts.get)
    return delimiter if counts[delimiter] else None


_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
"""A plain decimal number: sign, ASCII digits, one decimal point, exponent."""
_DECIMAL_COMMA = re.compile(r"[+-]?[0-9]+,[0-9]+")
_NON_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
_SHOWN_CHARACTERS = 40


def _to_number(cell: str, decimal_comma: bool) -> float:
    """A cell's number; ValueError unless it is a plain decimal number.

    Plain means :data:`_NUMBER` (or ``12,5`` with a decimal comma). ``nan``, ``inf`` and
    ``infinity`` give non-finite values for the caller to refuse by name; Python's other
    spellings (``5_50``, non-ASCII digits) are not numbers here.
    """
    if decimal_comma and _DECIMAL_COMMA.fullmatch(cell):
        return float(cell.replace(",", "."))
    if _NUMBER.fullmatch(cell) or _NON_FINITE.fullmatch(cell):
        return float(cell)
    raise ValueError(cell)


def _shown(cell: str, quoted: bool = True) -> str:
    """A cell for a message: its repr (or itself), shortened if long."""
    if len(cell) <= _SHOWN_CHARACTERS:
        return repr(cell) if quoted else cell
    return f"{cell[: _SHOWN_CHARACTERS // 2]!r}... ({len(cell)} characters)"


def _parse_time(cell: str, decimal_comma: bool) -> float:
    """Seconds from a number, ``mm:ss``, ``hh:mm:ss`` or an ISO 8601 date-time."""
    try:
        return _to_number(cell, decimal_comma)
    except ValueError:
        pass
    parts = cell.split(":")
    if len(parts) in (2, 3) and all(re.fullmatch(r"[0-9]+", p) for p in parts[:-1]):
        try:
            seconds = _to_number(parts[-1], decimal_comma)
        except ValueError:
            seconds = math.nan
        if 0 <= seconds < 60 and (len(parts) == 2 or int(parts[1]) < 60):
            whole = [int(p) for p in parts[:-1]]
            if len(whole) == 1:
                return 60.0 * whole[0] + seconds
            return 3600.0 * whole[0] + 60.0 * whole[1] + seconds
    try:
        stamp = datetime.fromisoformat(cell)
    except ValueError:
        raise ValueError(cell) from None
    if stamp.tzinfo is None:
        stamp = stamp.replace(tzinfo=UTC)
    return stamp.timestamp()


def _rows(path, lines: list[str], start: int, delimiter: str | None):
    """``(line number, cells)`` for the lines from index ``start`` on.

    A line the csv module cannot read (a cell over its 131,072-character limit) is a
    ValueError naming it.
    """
    if delimiter is None:
        for lineno, line in enumerate(lines[start:], start=start + 1):
            yield lineno, line.split()
        return
    reader = csv.reader(lines[start:], delimiter=delimiter)
    while True:
        try:
            row = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            raise ValueError(
                f"{path}, line {start + reader.line_num}: cannot read the row ({exc})"
            ) from None
        yield start + reader.line_num, row


def _csv_columns(path, headers):
    """Time column, its seconds per unit, power column; ValueError if one is missing."""
    time_col, time_scale = _find_time_column(headers)
    power_col = _find_power_column(headers)
    found = ", ".join(_shown(h.strip()) for h in headers)
    if time_col is None:
        accepted = ", ".join(alias for alias, _ in TIME_COLUMNS)
        raise ValueError(
            f"{path}: no time column; found columns {found}; accepted names "
            f"(case-insensitive): {accepted}"
        )
    if power_col is None:
        raise ValueError(
            f"{path}: no power column; found columns {found}; accepted names "
            f"(case-insensitive): {', '.join(POWER_COLUMNS)}"
        )
    return time_col, time_scale, power_col


def _csv_time(where: str, cell: str, decimal_comma: bool) -> float:
    """A time cell's value [its unit]; ValueError (prefixed by ``where``) unless finite."""
    try:
        t = _parse_time(cell, decimal_comma)
    except ValueError:
        raise ValueError(
            f"{where}: cannot read {_shown(cell)} as a time (seconds, mm:ss, hh:mm:ss or ISO "
            f"8601 date-time)"
        ) from None
    if not math.isfinite(t):
        raise ValueError(f"{where}: time {_shown(cell)} is not finite")
    return t


def _csv_power(where: str, cell: str, decimal_comma: bool) -> float:
    """A power cell's value [W]; ValueError (prefixed by ``where``) unless finite, >= 0."""
    try:
        p = _to_number(cell, decimal_comma)
    except ValueError:
        comma = ", or 250,5" if decimal_comma else ""
        raise ValueError(
            f"{where}: {_shown(cell)} is not a number (power cells hold plain decimal numbers "
            f"such as 250, 250.5 or 2.5e2{comma})"
        ) from None
    if not math.isfinite(p):
        raise ValueError(f"{where}: power {_shown(cell)} is not finite")
    if p < 0:
        raise ValueError(f"{where}: negative power {p:g} W")
    return p


def _read_csv(path: Path, data: bytes, bounds: _Bounds) -> tuple[PowerProfile, list[str]]:
    lines = _decode_text(path, data).splitlines()
    header_index = next(
        (i for i, line in enumerate(lines) if line.strip() and not line.lstrip().startswith("#")),
        None,
    )
    if header_index is None:
        raise ValueError(f"{path} is empty (no header row)")
    delimiter = _sniff_delimiter(lines[header_index])
    decimal_comma = delimiter != ","
    rows = _rows(path, lines, header_index, delimiter)
    headers = next(rows)[1]
    time_col, time_scale, power_col = _csv_columns(path, headers)
    time_name, power_name = headers[time_col].strip(), headers[power_col].strip()

    times, powers, sample_lines = [], [], []
    dropped = 0
    previous = None  # (time, line number) of the previous row with a time
    for lineno, row in rows:
        cells = [c.strip() for c in row]
        if not any(cells):
            continue
        time_cell = cells[time_col] if time_col < len(cells) else ""
        power_cell = cells[power_col] if power_col < len(cells) else ""
        if not time_cell:
            raise ValueError(f"{path}, line {lineno}: empty time cell in column '{time_name}'")
        where = f"{path}, line {lineno}, column '{time_name}'"
        t = _csv_time(where, time_cell, decimal_comma) * time_scale
        if previous is not None and t <= previous[0]:
            raise ValueError(
                f"{path}, line {lineno}: time {_shown(time_cell, False)} is not after the time "
                f"on line {previous[1]}; times must increase strictly"
            )
        previous = (t, lineno)
        if power_cell.lower() in _MISSING:
            dropped += 1
            continue
        powers.append(
            _csv_power(f"{path}, line {lineno}, column '{power_name}'", power_cell, decimal_comma)
        )
        times.append(t)
        sample_lines.append(lineno)

    if len(times) < 2:
        extra = f" ({dropped} rows with an empty power cell)" if dropped else ""
        raise ValueError(
            f"{path}: {len(times)} power sample(s) found{extra}; at least 2 are needed"
        )
    unit = "s" if time_scale == 1 else f"{time_scale:g} s"
    notes = [
        f"CSV: time from column '{time_name}' [{unit}], power from column '{power_name}' [W], "
        f"delimiter {delimiter or 'whitespace'!r}; {len(times)} samples"
    ]
    if dropped:
        notes.append(f"{dropped} row(s) with an empty power cell dropped (treated as gaps)")
    return _finish(path, times, powers, notes, bounds, lines=sample_lines)


def read_csv(
    path: str | os.PathLike,
    *,
    max_power_w: float = MAX_POWER_W,
    max_sustained_power_w: float = MAX_SUSTAINED_POWER_W,
) -> PowerProfile:
    """Read a CSV (or delimited text) power file.

    See the module's documentation for the accepted layout and :func:`read_power_file`
    for the bounds on power.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    max_power_w, max_sustained_power_w : float
        Bounds on power [W], as for :func:`read_power_file`.

    Returns
    -------
    PowerProfile
        The raw samples with power, time shifted to start at 0.

    Raises
    ------
    TypeError
        If ``path`` is not a str or os.PathLike, or a bound not a number.
    ValueError
        One line naming the file and the problem: no such file; empty or binary file; no
        time or power column (with the columns found and the names accepted); a row the
        csv module cannot read (line); a cell that is not a number or time (line, column,
        value); negative, non-finite or too high power (line, value, bound); time not
        increasing (line); fewer than 2 samples.

    Warns
    -----
    RuntimeWarning
        If the samples have gaps (see the module's documentation).
    """
    bounds = _bounds("read_csv", max_power_w, max_sustained_power_w)
    path = _as_path("read_csv", path)
    profile, found = _read_csv(path, _read_bytes(path), bounds)
    _warn_all(found)
    return profile


# --------------------------------------------------------------------------------------------
# FIT


def _fit_number(message, name):
    """A record field's value as a float, or None if absent, invalid or not a number."""
    value = message.get_value(name, fallback=None)
    if value is None or isinstance(value, (bool, str, tuple, list)):
        return None
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _fit_seconds(stamp) -> float | None:
    """A FIT timestamp in seconds: POSIX time, or device seconds for values below 0x10000000.

    fitdecode renders FIT times from 0x10000000 on as datetimes and leaves smaller ones (the
    seconds since the device was powered up, FIT "system time") as integers; either gives
    the right time differences.
    """
    if isinstance(stamp, datetime):
        return stamp.timestamp()
    if isinstance(stamp, int) and not isinstance(stamp, bool):
        return float(stamp)
    return None


@dataclass
class _FitRecords:
    """What decoding a FIT file's record messages gave."""

    rows: list = field(default_factory=list)
    """(timestamp [s], power, speed, cadence, distance) of each record with both."""
    n_records: int = 0
    no_time: int = 0
    no_power: int = 0
    stopped: str | None = None
    """Why decoding stopped early, if it did: the file is damaged."""
    crc_failed: bool = False
    truncated: bool = False
    decoder_notes: list = field(default_factory=list)


def _record_row(frame, decoded: _FitRecords) -> None:
    """Count a record message and append its row if it has a timestamp and power."""
    decoded.n_records += 1
    stamp = _fit_seconds(frame.get_value("timestamp", fallback=None))
    if stamp is None:
        decoded.no_time += 1
        return
    power = _fit_number(frame, "power")
    if power is None:
        decoded.no_power += 1
        return
    speed = _fit_number(frame, "enhanced_speed")
    if speed is None:
        speed = _fit_number(frame, "speed")
    cadence = _fit_number(frame, "cadence")
    fraction = _fit_number(frame, "fractional_cadence")
    if cadence is not None and fraction is not None:
        cadence += fraction
    distance = _fit_number(frame, "distance")
    decoded.rows.append((stamp, power, speed, cadence, distance))


def _decode_fit(data: bytes) -> _FitRecords:
    """Decode the record messages, stopping (and saying why) at the first decoding error."""
    decoded = _FitRecords()
    with warnings.catch_warnings(record=True) as decoder_warnings:
        warnings.simplefilter("always")
        with fitdecode.FitReader(
            io.BytesIO(data),
            check_crc=fitdecode.CrcCheck.RAISE,
            error_handling=fitdecode.ErrorHandling.WARN,
        ) as reader:
            frames = iter(reader)
            while decoded.stopped is None:
                try:
                    frame = next(frames)
                except StopIteration:
                    break
                except fitdecode.FitCRCError as exc:
                    decoded.stopped, decoded.crc_failed = f"FitCRCError: {exc}", True
                except fitdecode.FitEOFError as exc:
                    decoded.stopped, decoded.truncated = f"FitEOFError: {exc}", True
                except Exception as exc:
                    # fitdecode's own errors, and the TypeErrors, ValueErrors, ... its field
                    # processors raise on bytes that decode to values of the wrong type:
                    # either way these bytes are not a readable FIT message.
                    decoded.stopped = f"{type(exc).__name__}: {exc}"
                else:
                    if isinstance(frame, fitdecode.FitDataMessage) and frame.name == "record":
                        _record_row(frame, decoded)
    decoded.decoder_notes = [f"decoder warning: {w.message}" for w in decoder_warnings]
    return decoded


_FIT_MAX_JUMP_S = 86400.0
"""In a damaged file, a record more than a day after the one before it is corrupt [s]."""


def _first_corrupt_record(stamps, power, bounds: _Bounds) -> tuple[int, str] | None:
    """Index and description of the first record of a damaged file that cannot be right.

    A record is corrupt if its power is above ``bounds.max_power_w``, if it is more than
    :data:`_FIT_MAX_JUMP_S` after the record before it, or where time goes backwards: the
    record before the step if it stands out alone (the next one is after the one before
    it), else the record after the step.
    """
    found = []  # (index, why), the first found first
    step = np.diff(stamps)
    back = np.flatnonzero(step < 0)
    if back.size:
        i = back[0] + 1
        if i >= 2 and stamps[i] >= stamps[i - 2]:
            ahead, behind = step[i - 2], -step[i - 1]
            why = f"after the record before it and {behind:.0f} s after the one after it"
            found.append((i - 1, f"its timestamp is {ahead:.0f} s {why}"))
        else:
            why = f"its timestamp is {-step[i - 1]:.0f} s before the record before it"
            found.append((i, why))
    jump = np.flatnonzero(step > _FIT_MAX_JUMP_S)
    if jump.size:
        why = f"its timestamp is {step[jump[0]]:.0f} s after the record before it"
        found.append((jump[0] + 1, why))
    high = np.flatnonzero(power > bounds.max_power_w)
    if high.size:
        why = f"its power {power[high[0]]:g} W is above max_power_w = {bounds.max_power_w:g} W"
        found.append((high[0], why))
    return min(found, key=lambda item: item[0]) if found else None


def _damage(path, decoded: _FitRecords) -> str:
    """What is wrong with a damaged file, for messages."""
    if decoded.crc_failed:
        what = "CRC check failed"
    elif decoded.truncated:
        what = "file ends early"
    else:
        what = "decoding stopped early"
    return f"{path}: {what} ({decoded.stopped})"


def _keep_good_prefix(path, table, decoded: _FitRecords, bounds: _Bounds):
    """The rows of a damaged file before its first corrupt record, and what was cut.

    What was cut is None if no record is corrupt.
    """
    corrupt = _first_corrupt_record(table[:, 0], table[:, 1], bounds)
    if corrupt is None:
        return table, None
    i, reason = corrupt
    n = table.shape[0]
    where = f"record {i + 1} of the {n} with power is corrupt ({reason})"
    if i < 2:
        raise ValueError(f"{_damage(path, decoded)} and {where}; fewer than 2 records before it")
    duration = table[i - 1, 0] - table[0, 0]
    return table[
        :i
    ], f"{where}: kept the {i} records before it ({duration:.0f} s) and dropped {n - i}"


def _fit_table_errors(path, decoded: _FitRecords) -> None:
    """Raise the ValueError of a file with fewer than 2 usable records."""
    rows, n_records, stopped = decoded.rows, decoded.n_records, decoded.stopped
    if not rows:
        if n_records == 0 and stopped is not None:
            raise ValueError(f"{path} is not a readable FIT file ({stopped})")
        reason = f"; decoding stopped early ({stopped})" if stopped else ""
        if n_records == 0:
            raise ValueError(f"{path} has no record messages{reason}")
        what = "power" if decoded.no_power else "timestamps"
        raise ValueError(f"{path} has no {what} in its {n_records} record messages{reason}")
    if len(rows) < 2:
        raise ValueError(
            f"{path} has only 1 record with power and a timestamp (of {n_records}); at least 2 "
            f"are needed"
        )


def _merge_shared_stamps(path, table, notes):
    """Average records sharing a timestamp (FIT times are whole seconds)."""
    stamps = table[:, 0]
    unique, start, counts = np.unique(stamps, return_index=True, return_counts=True)
    if unique.size == stamps.size:
        return table
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN groups stay NaN
        groups = zip(start, counts, strict=True)
        table = np.array([np.nanmean(table[s : s + c], axis=0) for s, c in groups])
    notes.append(
        f"{stamps.size - unique.size} record(s) sharing a timestamp with another merged: "
        f"values averaged over each second"
    )
    if table.shape[0] < 2:
        raise ValueError(
            f"{path}: all {stamps.size} records with power share one timestamp; at least 2 "
            f"distinct times are needed"
        )
    return table


def _read_fit(path: Path, data: bytes, bounds: _Bounds) -> tuple[PowerProfile, list[str]]:
    if not data:
        raise ValueError(f"{path} is empty")
    if len(data) < 12 or data[8:12] != _FIT_MAGIC:
        raise ValueError(f"{path} is not a FIT file (no '.FIT' signature at bytes 8-11)")
    decoded = _decode_fit(data)
    _fit_table_errors(path, decoded)
    rows = decoded.rows
    table = np.array([[math.nan if v is None else v for v in row] for row in rows], dtype=float)
    cut = None
    if decoded.stopped:
        table, cut = _keep_good_prefix(path, table, decoded, bounds)
    stamps = table[:, 0]
    back = np.flatnonzero(np.diff(stamps) < 0)
    if back.size:
        i = back[0] + 1
        raise ValueError(
            f"{path}: record timestamps go backwards by {stamps[i - 1] - stamps[i]:g} s at "
            f"record {i + 1} of those with power; cannot place the samples in time"
        )
    first = (
        datetime.fromtimestamp(stamps[0], UTC).isoformat()
        if stamps[0] >= _FIT_EPOCH_POSIX_S + 0x10000000
        else f"device time {stamps[0]:g} s"
    )
    notes = [
        f"FIT: {table.shape[0]} samples from {decoded.n_records} record messages; time is "
        f"seconds since the first record with power ({first})"
    ]
    if decoded.no_power:
        notes.append(f"{decoded.no_power} record(s) without power skipped")
    if decoded.no_time:
        notes.append(f"{decoded.no_time} record(s) without a timestamp skipped")
    if cut:
        notes.append(f"damaged file: {cut}")
    table = _merge_shared_stamps(path, table, notes)
    notes.extend(decoded.decoder_notes)
    channels = {}
    for name, column in (("speed_mps", 2), ("cadence_rpm", 3), ("distance_m", 4)):
        values = table[:, column]
        channels[name] = None if np.all(np.isnan(values)) else values
    if decoded.stopped:
        notes.append(f"decoding stopped early: {decoded.stopped}")
    profile, found = _finish(path, table[:, 0] - table[0, 0], table[:, 1], notes, bounds, channels)
    n, duration = profile.time_s.size, profile.duration_s
    if cut:
        found.append(f"{_damage(path, decoded)}; {cut}")
    elif decoded.crc_failed:
        found.append(
            f"{_damage(path, decoded)}; kept {n} records ({duration:.0f} s), some values may "
            f"be corrupt"
        )
    elif decoded.stopped:
        found.append(f"{_damage(path, decoded)}; kept {n} records ({duration:.0f} s)")
    return profile, found


def read_fit(
    path: str | os.PathLike,
    *,
    max_power_w: float = MAX_POWER_W,
    max_sustained_power_w: float = MAX_SUSTAINED_POWER_W,
) -> PowerProfile:
    """Read a FIT activity file's ``record`` messages.

    Each record with a timestamp and a power becomes a sample; time is the seconds since
    the first such record. Records without power (or without timestamp, or with FIT's
    invalid power 65535) are skipped and counted in the notes. Records sharing a timestamp
    (FIT times are whole seconds; some devices write two records a second) are merged by
    averaging their values. Speed (``enhanced_speed``, else ``speed``), cadence (plus
    ``fractional_cadence``) and distance are kept where present (NaN where a record lacks
    them; None if no record has them). ``accumulated_power`` is not used.

    CRCs are checked. A damaged file, one that decodes for a while and then fails
    (truncated, corrupt header of a following segment, CRC mismatch), keeps the records
    read before the failure, with a RuntimeWarning. If one of those records cannot be
    right (power above ``max_power_w``, a timestamp that goes backwards or jumps more than
    a day ahead), only the records before it are kept, and the warning says which record
    it is and how many records were kept and dropped. Decoder warnings about malformed
    definitions go to the notes.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    max_power_w, max_sustained_power_w : float
        Bounds on power [W], as for :func:`read_power_file`.

    Returns
    -------
    PowerProfile
        The samples, time starting at 0.

    Raises
    ------
    TypeError
        If ``path`` is not a str or os.PathLike, or a bound not a number.
    ValueError
        One line: no such file; the file is empty or not FIT; it has no record messages, or
        none with power (or only one); in an undamaged file, timestamps that go backwards or
        power above a bound (with the time, the value, the bound and the argument that sets
        it); in a damaged file, fewer than 2 records before the first corrupt one.

    Warns
    -----
    RuntimeWarning
        If decoding stopped early or the CRC failed (``"<path>: file ends early (<reason>);
        kept <n> records (<duration> s)"``, or ``"...; record <i> of the <n> with power is
        corrupt (<why>): kept the <i - 1> records before it (<duration> s) and dropped
        <n - i + 1>"``), and if the samples have gaps.
    """
    bounds = _bounds("read_fit", max_power_w, max_sustained_power_w)
    path = _as_path("read_fit", path)
    profile, found = _read_fit(path, _read_bytes(path), bounds)
    _warn_all(found)
    return profile


def read_power_file(
    path: str | os.PathLike,
    *,
    max_power_w: float = MAX_POWER_W,
    max_sustained_power_w: float = MAX_SUSTAINED_POWER_W,
) -> PowerProfile:
    """Read a power file, FIT or CSV.

    ``.fit`` files are read by :func:`read_fit`, ``.csv`` and ``.txt`` files by
    :func:`read_csv` (extensions are case-insensitive). For any other extension a file whose
    bytes 8-11 are the FIT signature ``.FIT`` is read as FIT, else as CSV.

    Power must be physically possible: no sample above ``max_power_w`` (peak) and no mean
    above ``max_sustained_power_w`` over any :data:`~pacing.problem.SUSTAINED_WINDOW_S`
    (10 s) window that starts or ends at a sample (power interpolated linearly between
    samples; a file shorter than the window has only the peak bound). Negative and
    non-finite power are refused too.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    max_power_w : float
        Highest power of any sample [W], > 0 (``math.inf`` turns the bound off); default
        :data:`~pacing.problem.MAX_POWER_W` (4,000 W).
    max_sustained_power_w : float
        Highest mean power over 10 s [W], > 0; default
        :data:`~pacing.problem.MAX_SUSTAINED_POWER_W` (3,000 W).

    Returns
    -------
    PowerProfile
        The samples, time starting at 0.

    Raises
    ------
    TypeError
        If ``path`` is not a str or os.PathLike, or a bound not a number.
    ValueError
        If the file does not exist or cannot be read (see :func:`read_fit` and
        :func:`read_csv`), one line naming it.

    Warns
    -----
    RuntimeWarning
        As :func:`read_fit` and :func:`read_csv`.
    """
    bounds = _bounds("read_power_file", max_power_w, max_sustained_power_w)
    path = _as_path("read_power_file", path)
    data = _read_bytes(path)
    suffix = path.suffix.lower()
    if suffix == ".fit":
        is_fit = True
    elif suffix in (".csv", ".txt"):
        is_fit = False
    else:
        is_fit = data[8:12] == _FIT_MAGIC
    profile, found = (_read_fit if is_fit else _read_csv)(path, data, bounds)
    _warn_all(found)
    return profile
