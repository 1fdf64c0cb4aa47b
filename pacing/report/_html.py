"""Small HTML pieces shared by the report's sections: escaping, numbers, tables, styles."""

from __future__ import annotations

import base64
import functools
import html
import math
from importlib import resources
from typing import Any


def escape(text: Any) -> str:
    """``text`` as HTML text or attribute value."""
    return html.escape(str(text), quote=True)


def number(value: float, decimals: int) -> str:
    """``value`` to ``decimals`` places; empty for NaN or an infinity."""
    return f"{value:.{decimals}f}" if math.isfinite(value) else ""


def key_value_table(rows: list[tuple[str, str]]) -> str:
    """A two-column table: a heading cell and a value cell per row."""
    body = "".join(
        f'<tr><th class="text">{escape(k)}</th><td>{escape(v)}</td></tr>' for k, v in rows
    )
    return f"<table>{body}</table>"


def data_uri(png: bytes) -> str:
    """PNG bytes as a ``data:`` URI for an ``<img>``."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


@functools.cache
def stylesheet(name: str) -> str:
    """The package's style sheet ``name`` (``"report.css"`` or ``"schedule.css"``)."""
    return resources.files(__package__).joinpath(name).read_text(encoding="utf-8")


def page(title: str, css: str, body: str, *, viewport: bool = False) -> str:
    """A whole HTML page with its style sheet inline."""
    meta = (
        '<meta name="viewport" content="width=device-width, initial-scale=1">' if viewport else ""
    )
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">{meta}'
        f"<title>{escape(title)}</title><style>\n{stylesheet(css)}</style></head><body>"
        f"{body}</body></html>\n"
    )
