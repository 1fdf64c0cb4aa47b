"""The team sheet a coach holds: the turn plan, the pull-off, W' at the changes, the targets.

One printable page set (A4 portrait: the plan on the first sheet, the half-lap targets on
the second) that also reads on a phone (``schedule.css``, as the single rider's lap schedule).
It renders a team's ride, an optimum or a simulated plan alike
(:func:`pacing.team.sheet.changes`, :func:`pacing.team.sheet.pull_off`).
"""

from __future__ import annotations

from pacing._version import __version__
from pacing.report._html import escape, number, page
from pacing.report.schedule import TOLERANCE_S, page_head, schedule_rows, schedule_table
from pacing.ride import clock
from pacing.team.sheet import changes, pull_off, pull_off_sentence

__all__ = ["team_sheet_html", "turn_table", "w_prime_table"]


def turn_table(ride) -> str:
    """The turn plan as a table: turn, leader, from and to [lap], lead power, the change."""
    head = "".join(
        f'<th scope="col">{name}</th>'
        for name in ("Turn", "Leader", "From (lap)", "To (lap)", "Lead (W)", "Change at")
    )
    off = pull_off(ride)
    rows = []
    for k, turn in enumerate(ride.turns, 1):
        last = k == len(ride.turns)
        end = "finish" if last else clock(turn.to_s, 2)
        if off is not None and k == off.after_turn:
            end += " pulls off"
        rows.append(
            f'<tr class="{"off" if off is not None and k == off.after_turn else "turn"}">'
            f"<td>{k}</td><td>{escape(turn.rider)}</td>"
            f"<td>{number(turn.from_m / _lap(ride), 2)}</td>"
            f"<td>{number(turn.to_m / _lap(ride), 2)}</td>"
            f"<td>{number(turn.lead_power_w, 0)}</td><td>{escape(end)}</td></tr>"
        )
    return (
        f'<table class="turns"><thead><tr>{head}</tr></thead><tbody>{"".join(rows)}</tbody></table>'
    )


def _lap(ride) -> float:
    return ride.problem.velodrome.lap_length_m


def w_prime_table(ride) -> str:
    """Each rider's W' at every change: the balance [J] over its share of their W' [%]."""
    names = [r.name for r in ride.riders]
    head = '<th scope="col">Change (lap)</th><th scope="col">Clock</th>' + "".join(
        f'<th scope="col">{escape(n)}</th>' for n in names
    )
    gone: set[str] = set()
    rows = []
    for change in changes(ride):
        cells = []
        for n in names:
            if n in gone:
                cells.append('<td class="gone">off</td>')
                continue
            cells.append(
                f'<td class="wp">{change.w_prime_j[n]:,.0f}&nbsp;J<br>'
                f"{100 * change.w_prime_share[n]:.0f}&nbsp;%</td>"
            )
        if change.pull_off:
            gone.add(change.leaving)
        rows.append(
            f"<tr><td>{number(change.at_lap, 2)}</td><td>{clock(change.at_s, 2)}</td>"
            f"{''.join(cells)}</tr>"
        )
    return (
        f'<table class="wbal"><thead><tr>{head}</tr></thead><tbody>{"".join(rows)}</tbody></table>'
    )


def team_sheet_html(
    ride, *, title: str | None = None, source: str = "", tolerance_s: float = TOLERANCE_S
) -> str:
    """The team sheet of ``ride`` (a team pursuit's optimum or simulated plan) as a page.

    Parameters
    ----------
    ride : TeamPacing or TeamSimulation
        The team's ride: its turns, riders and half-lap splits are the sheet.
    title : str, optional
        Page heading; default ``"Team sheet: <problem name>"``.
    source : str, optional
        What the times come from; default from the kind of ride.
    tolerance_s : float
        The band a coach signals on [s] (:data:`pacing.report.schedule.TOLERANCE_S`).
    """
    problem = ride.problem
    title = title or f"Team sheet: {problem.name}"
    body = (
        page_head(ride, title, source) + "<h2>Turns</h2>"
        f'<p class="pull">{escape(pull_off_sentence(ride))}</p>'
        f"{turn_table(ride)}"
        "<h2>W' at the changes</h2>"
        "<p class=\"who\">Each rider's W' balance as the leader swings off: joules left, "
        "and the share of their own W'.</p>"
        f"{w_prime_table(ride)}"
        '<h2 class="targets">Half-lap targets</h2>'
        f'<p class="signal">Signal <b>ahead</b> when the team passes more than '
        f"{tolerance_s:g} s before the cumulative target, <b>behind</b> when more than "
        f"{tolerance_s:g} s after it (the band), timed on {escape(ride.finish_rider)}'s "
        "front wheel.</p>"
        f"{schedule_table(schedule_rows(ride, tolerance_s))}"
        '<p class="note">Turns end at a bend exit, where the leader swings up the banking and '
        "rejoins at the back. Lap: laps ridden at the mark (whole laps in bold). Cumulative: "
        "time from the start (m:ss.ss). Power: the leader's mean over the last half lap. "
        f"Made with pacing {escape(__version__)}.</p>"
    )
    return page(title, "schedule.css", body, viewport=True)
