"""Reports for coaches and analysts: one self-contained HTML page, PNG figures, lap schedules.

The report renders; it computes nothing of its own. :func:`pacing.analysis.analyse` runs
the optimiser or the simulator (and the sensitivities) and returns an
:class:`~pacing.analysis.Analysis`; :func:`render_analysis` (or :func:`render_report`, from
the results themselves) turns it into a :class:`Report` of strings and bytes, section by
section (:mod:`pacing.report.sections`); :func:`write_report` writes it into a directory.
The page's style sheets are package data (``report.css``, ``schedule.css``).

Ridden split times are read by :func:`pacing.io.splits.read_splits`.
"""

from pacing.report.figures import FIGURE_CAPTIONS, figure_png
from pacing.report.page import (
    CITATION,
    REPORT_FILES,
    Report,
    build_report,
    render_analysis,
    render_report,
)
from pacing.report.schedule import SCHEDULE_COLUMNS, schedule_csv, schedule_html, schedule_rows
from pacing.report.write import write_report

__all__ = [
    "CITATION",
    "FIGURE_CAPTIONS",
    "REPORT_FILES",
    "SCHEDULE_COLUMNS",
    "Report",
    "build_report",
    "figure_png",
    "render_analysis",
    "render_report",
    "schedule_csv",
    "schedule_html",
    "schedule_rows",
    "write_report",
]
