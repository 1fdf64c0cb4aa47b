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
    an offset). With a semicolon, tab or space delimiter a decimal comma (``12,5``) is read
    as a decimal point. An empty power cell (or ``nan``) is a gap: the row is dropped and
    counted in the notes. Times must increase strictly.
FIT files
    Decoded with ``fitdecode``; see :func:`read_fit`.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
import warnings
from datetime import UTC, datetime
from pathlib import Path

import fitdecode
import numpy as np

from pacing.profile import PowerProfile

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


def _finish(path, time_s, power_w, notes, channels=None):
    """Shift to t = 0, analyse the sampling, build the profile; return it and its warnings."""
    time_s = np.asarray(time_s, dtype=float)
    power_w = np.asarray(power_w, dtype=float)
    if time_s[0] != 0:
        notes.append(f"time shifted by {-time_s[0]:g} s so that the first sample is t = 0")
        time_s = time_s - time_s[0]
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


_DECIMAL_COMMA = re.compile(r"[+-]?\d+,\d+")


def _to_number(cell: str, decimal_comma: bool) -> float:
    if decimal_comma and _DECIMAL_COMMA.fullmatch(cell):
        cell = cell.replace(",", ".")
    return float(cell)


def _parse_time(cell: str, decimal_comma: bool) -> float:
    """Seconds from a number, ``mm:ss``, ``hh:mm:ss`` or an ISO 8601 date-time."""
    try:
        return _to_number(cell, decimal_comma)
    except ValueError:
        pass
    parts = cell.split(":")
    if len(parts) in (2, 3) and all(re.fullmatch(r"\d+", p) for p in parts[:-1]):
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


def _read_csv(path) -> tuple[PowerProfile, list[str]]:
    path = Path(path)
    text = _decode_text(path, path.read_bytes())
    lines = text.splitlines()
    header_index = next(
        (i for i, line in enumerate(lines) if line.strip() and not line.lstrip().startswith("#")),
        None,
    )
    if header_index is None:
        raise ValueError(f"{path} is empty (no header row)")
    delimiter = _sniff_delimiter(lines[header_index])
    decimal_comma = delimiter != ","
    if delimiter is None:
        rows = (line.split() for line in lines[header_index:])
    else:
        rows = csv.reader(lines[header_index:], delimiter=delimiter)
    headers = next(rows)
    time_col, time_scale = _find_time_column(headers)
    power_col = _find_power_column(headers)
    found = ", ".join(repr(h.strip()) for h in headers)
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
    time_name, power_name = headers[time_col].strip(), headers[power_col].strip()

    times, powers = [], []
    dropped = 0
    previous = None  # (time, line number) of the previous row with a time
    for offset, row in enumerate(rows, start=1):
        lineno = header_index + 1 + offset
        cells = [c.strip() for c in row]
        if not any(cells):
            continue
        time_cell = cells[time_col] if time_col < len(cells) else ""
        power_cell = cells[power_col] if power_col < len(cells) else ""
        if not time_cell:
            raise ValueError(f"{path}, line {lineno}: empty time cell in column '{time_name}'")
        try:
            t = _parse_time(time_cell, decimal_comma) * time_scale
        except ValueError:
            raise ValueError(
                f"{path}, line {lineno}, column '{time_name}': cannot read {time_cell!r} as a "
                f"time (seconds, mm:ss, hh:mm:ss or ISO 8601 date-time)"
            ) from None
        if not math.isfinite(t):
            raise ValueError(
                f"{path}, line {lineno}, column '{time_name}': time {time_cell!r} is not finite"
            )
        if previous is not None and t <= previous[0]:
            raise ValueError(
                f"{path}, line {lineno}: time {time_cell} is not after the time on line "
                f"{previous[1]}; times must increase strictly"
            )
        previous = (t, lineno)
        if power_cell.lower() in _MISSING:
            dropped += 1
            continue
        try:
            p = _to_number(power_cell, decimal_comma)
        except ValueError:
            raise ValueError(
                f"{path}, line {lineno}, column '{power_name}': {power_cell!r} is not a number"
            ) from None
        if not math.isfinite(p):
            raise ValueError(
                f"{path}, line {lineno}, column '{power_name}': power {power_cell!r} is not finite"
            )
        if p < 0:
            raise ValueError(
                f"{path}, line {lineno}, column '{power_name}': negative power {p:g} W"
            )
        times.append(t)
        powers.append(p)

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
    return _finish(path, times, powers, notes)


def read_csv(path: str | os.PathLike) -> PowerProfile:
    """Read a CSV (or delimited text) power file.

    See the module's documentation for the accepted layout.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    PowerProfile
        The raw samples with power, time shifted to start at 0.

    Raises
    ------
    ValueError
        One line naming the file and the problem: empty or binary file; no time or power
        column (with the columns found and the names accepted); a cell that is not a
        number or time (line, column, value); negative power (line, value); time not
        increasing (line); fewer than 2 samples.

    Warns
    -----
    RuntimeWarning
        If the samples have gaps (see the module's documentation).
    """
    profile, found = _read_csv(path)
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


def _read_fit(path) -> tuple[PowerProfile, list[str]]:
    path = Path(path)
    data = path.read_bytes()
    if not data:
        raise ValueError(f"{path} is empty")
    if len(data) < 12 or data[8:12] != _FIT_MAGIC:
        raise ValueError(f"{path} is not a FIT file (no '.FIT' signature at bytes 8-11)")

    n_records = 0
    no_time = 0
    no_power = 0
    rows = []  # (timestamp [s], power, speed, cadence, distance)
    stopped = None  # why decoding stopped early, if it did
    crc_failed = False
    with warnings.catch_warnings(record=True) as decoder_warnings:
        warnings.simplefilter("always")
        try:
            with fitdecode.FitReader(
                io.BytesIO(data),
                check_crc=fitdecode.CrcCheck.RAISE,
                error_handling=fitdecode.ErrorHandling.WARN,
            ) as reader:
                for frame in reader:
                    if not isinstance(frame, fitdecode.FitDataMessage) or frame.name != "record":
                        continue
                    n_records += 1
                    stamp = _fit_seconds(frame.get_value("timestamp", fallback=None))
                    if stamp is None:
                        no_time += 1
                        continue
                    power = _fit_number(frame, "power")
                    if power is None:
                        no_power += 1
                        continue
                    speed = _fit_number(frame, "enhanced_speed")
                    if speed is None:
                        speed = _fit_number(frame, "speed")
                    cadence = _fit_number(frame, "cadence")
                    fraction = _fit_number(frame, "fractional_cadence")
                    if cadence is not None and fraction is not None:
                        cadence += fraction
                    distance = _fit_number(frame, "distance")
                    rows.append((stamp, power, speed, cadence, distance))
        except fitdecode.FitCRCError as exc:
            stopped, crc_failed = f"FitCRCError: {exc}", True
        except fitdecode.FitError as exc:
            stopped = f"{type(exc).__name__}: {exc}"
    decoder_notes = [f"decoder warning: {w.message}" for w in decoder_warnings]

    if not rows:
        if n_records == 0 and stopped is not None:
            raise ValueError(f"{path} is not a readable FIT file ({stopped})")
        reason = f"; decoding stopped early ({stopped})" if stopped else ""
        if n_records == 0:
            raise ValueError(f"{path} has no record messages{reason}")
        what = "power" if no_power else "timestamps"
        raise ValueError(f"{path} has no {what} in its {n_records} record messages{reason}")
    if len(rows) < 2:
        raise ValueError(
            f"{path} has only 1 record with power and a timestamp (of {n_records}); at least 2 "
            f"are needed"
        )

    table = np.array([[math.nan if v is None else v for v in row] for row in rows], dtype=float)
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
        f"FIT: {len(rows)} samples from {n_records} record messages; time is seconds since "
        f"the first record with power ({first})"
    ]
    if no_power:
        notes.append(f"{no_power} record(s) without power skipped")
    if no_time:
        notes.append(f"{no_time} record(s) without a timestamp skipped")
    unique, start, counts = np.unique(stamps, return_index=True, return_counts=True)
    if unique.size < stamps.size:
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
                f"{path}: all {len(rows)} records with power share one timestamp; at least 2 "
                f"distinct times are needed"
            )
    notes.extend(decoder_notes)
    channels = {}
    for name, column in (("speed_mps", 2), ("cadence_rpm", 3), ("distance_m", 4)):
        values = table[:, column]
        channels[name] = None if np.all(np.isnan(values)) else values
    if stopped:
        notes.append(f"decoding stopped early: {stopped}")
    profile, found = _finish(path, table[:, 0] - table[0, 0], table[:, 1], notes, channels)
    if stopped:
        n, duration = profile.time_s.size, profile.duration_s
        if crc_failed:
            found.append(
                f"{path}: CRC check failed ({stopped}); kept {n} records ({duration:.0f} s), "
                f"some values may be corrupt"
            )
        else:
            found.append(
                f"{path}: file ends early ({stopped}); kept {n} records ({duration:.0f} s)"
            )
    return profile, found


def read_fit(path: str | os.PathLike) -> PowerProfile:
    """Read a FIT activity file's ``record`` messages.

    Each record with a timestamp and a power becomes a sample; time is the seconds since
    the first such record. Records without power (or without timestamp) are skipped and
    counted in the notes. Records sharing a timestamp (FIT times are whole seconds; some
    devices write two records a second) are merged by averaging their values. Speed
    (``enhanced_speed``, else ``speed``), cadence (plus ``fractional_cadence``) and
    distance are kept where present (NaN where a record lacks them; None if no record has
    them). ``accumulated_power`` is not used.

    CRCs are checked. A file that decodes for a while and then fails (truncated, corrupt
    header of a following segment, CRC mismatch) keeps the records read before the
    failure, with a RuntimeWarning. Decoder warnings about malformed definitions go to the
    notes.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    PowerProfile
        The samples, time starting at 0.

    Raises
    ------
    ValueError
        One line: the file is empty or not FIT; it has no record messages, or none with
        power (or only one); its timestamps go backwards.

    Warns
    -----
    RuntimeWarning
        If decoding stopped early or the CRC failed (``"<path>: file ends early (<reason>);
        kept <n> records (<duration> s)"``), and if the samples have gaps.
    """
    profile, found = _read_fit(path)
    _warn_all(found)
    return profile


def read_power_file(path: str | os.PathLike) -> PowerProfile:
    """Read a power file, FIT or CSV.

    ``.fit`` files are read by :func:`read_fit`, ``.csv`` and ``.txt`` files by
    :func:`read_csv` (extensions are case-insensitive). For any other extension a file whose
    bytes 8-11 are the FIT signature ``.FIT`` is read as FIT, else as CSV.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    PowerProfile
        The samples, time starting at 0.

    Raises
    ------
    ValueError
        If the file cannot be read (see :func:`read_fit` and :func:`read_csv`).

    Warns
    -----
    RuntimeWarning
        As :func:`read_fit` and :func:`read_csv`.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".fit":
        is_fit = True
    elif suffix in (".csv", ".txt"):
        is_fit = False
    else:
        with path.open("rb") as file:
            is_fit = file.read(12)[8:12] == _FIT_MAGIC
    profile, found = _read_fit(path) if is_fit else _read_csv(path)
    _warn_all(found)
    return profile
