"""Writing a rendered report into a directory: the thin output step of ``pacing report``."""

from __future__ import annotations

from pathlib import Path

from pacing.report.page import REPORT_FILES, Report

__all__ = ["write_report"]


def write_report(report: Report, out_dir: str | Path) -> dict[str, Path]:
    """Write the report into ``out_dir`` (created if needed).

    Files: ``report.html`` (self-contained), one ``<figure>.png`` per figure,
    ``lap_schedule.csv`` and ``lap_schedule.html`` (printable).

    Returns
    -------
    dict
        Path of each file by name (``"html"``, ``"csv"``, ``"schedule"`` and the figure
        names).

    Raises
    ------
    ValueError
        One line naming the directory if a file cannot be written.
    """
    out = Path(out_dir)
    texts = {"html": report.html, "csv": report.schedule_csv, "schedule": report.schedule_html}
    written = {}
    try:
        out.mkdir(parents=True, exist_ok=True)
        for key, text in texts.items():
            written[key] = out / REPORT_FILES[key]
            written[key].write_text(text, encoding="utf-8")
        for name, png in report.figures.items():
            written[name] = out / f"{name}.png"
            written[name].write_bytes(png)
    except OSError as exc:
        raise ValueError(f"cannot write the report to {out}: {exc.strerror or exc}") from None
    return written
