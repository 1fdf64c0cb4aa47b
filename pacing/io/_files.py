"""Reading a file whole, every failure a one-line ValueError naming it.

A private module of :mod:`pacing.io`: the readers of power files, problems and splits call
it so that a missing or unreadable file reads the same whichever reader met it.
"""

from __future__ import annotations

from pathlib import Path


def read_bytes(path: Path) -> bytes:
    """The file's bytes; a ValueError naming it if it cannot be read."""
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ValueError(f"{path} is a directory, not a power file") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot be read ({exc.strerror or exc})") from None


def read_text(path: Path, what: str, encoding: str = "utf-8") -> str:
    """The file's text; a ValueError naming it if it cannot be read or decoded.

    Parameters
    ----------
    path : Path
        The file.
    what : str
        What the file should be, for the message (``"TOML text file"``).
    encoding : str
        Its encoding (``"utf-8-sig"`` also skips a byte order mark).
    """
    try:
        return path.read_text(encoding=encoding)
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot be read as a {what} ({exc})") from None
