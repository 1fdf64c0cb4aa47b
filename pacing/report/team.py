"""The report's team-pursuit section: the turn plan and each rider's W', as HTML tables."""

from __future__ import annotations

from pacing.report._html import escape, number

__all__ = ["squad_table", "team_section"]


def squad_table(problem) -> str:
    """Every team rider's inputs as a table: name, mass, CdA, CP, W', peak power, gear.

    The values each rider rides with (their own, where the problem sets them); the reference
    rider, whom the race distance is measured with and the riders' values start from, is the
    row of the inputs table above it. Empty for a single rider's problem.
    """
    team = problem.team
    if team is None:
        return ""
    head = "".join(
        f'<th scope="col">{name}</th>'
        for name in (
            "Rider",
            "Mass (kg)",
            "CdA (m²)",
            "CP (W)",
            "W' (J)",
            "Peak (W)",
            "Gear",
            "Bike (kg)",
        )
    )
    body = "".join(
        f'<tr><th class="text">{escape(t.name)}</th><td>{t.rider.mass_kg:g}</td>'
        f"<td>{t.rider.drag_area_m2:.4f}</td><td>{t.rider.cp_w:g}</td>"
        f"<td>{t.rider.w_prime_j:,.0f}</td><td>{t.rider.peak_power_w:g}</td>"
        f"<td>{t.bike.chainring_teeth}x{t.bike.sprocket_teeth}</td><td>{t.bike.mass_kg:g}</td></tr>"
        for t in team.riders
    )
    return (
        f"<h3>The squad</h3><p>Each rider's own values, as ridden in the team "
        f"({len(team.riders)} riders, the time on rider {team.finishers}).</p>"
        f'<table class="squad"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'
    )


def _turn_rows(ride) -> str:
    lap = ride.problem.velodrome.lap_length_m
    return "".join(
        f"<tr><td>{k}</td><td>{escape(t.rider)}</td><td>{number(t.from_m / lap, 2)}</td>"
        f"<td>{number(t.to_m / lap, 2)}</td><td>{number(t.to_s, 2)}</td>"
        f"<td>{number(t.lead_power_w, 0)}</td>"
        f"<td>{escape(', '.join(f'{n} {p:.0f}' for n, p in t.follower_power_w.items()))}</td>"
        "</tr>"
        for k, t in enumerate(ride.turns, 1)
    )


def _rider_rows(ride) -> str:
    rows = []
    for r in ride.riders:
        out = "&ndash;" if r.empty_at_m is None else f"at {r.empty_at_m:.0f} m"
        role = "finishes" if r.finishes else f"pulls off at {r.pulled_off_at_m:.0f} m"
        rows.append(
            f"<tr><td>{escape(r.name)}</td><td>{number(r.w_prime_j, 0)}</td>"
            f"<td>{number(float(r.w_prime_balance_j[-1]), 0)}</td>"
            f"<td>{number(r.w_prime_min_j, 0)}</td><td>{out}</td><td>{role}</td></tr>"
        )
    return "".join(rows)


def team_section(ride) -> str:
    """The "Team" section of a team pursuit's ride (empty for a single rider's).

    The turn plan (leader, from and to in laps, the clock at the change, the leader's and
    each follower's mean power) and each rider's W': their own, what is left at the finish
    (or the pull-off), the lowest, where it ran out and whether they finish.
    """
    if not getattr(ride, "turns", None):
        return ""
    turns = (
        "<table><thead><tr><th>Turn</th><th>Leader</th><th>From (lap)</th><th>To (lap)</th>"
        "<th>Clock at the change (s)</th><th>Lead (W)</th><th>Followers (W)</th></tr>"
        f"</thead><tbody>{_turn_rows(ride)}</tbody></table>"
    )
    riders = (
        "<table><thead><tr><th>Rider</th><th>W' (J)</th><th>Left (J)</th><th>Lowest (J)</th>"
        "<th>Ran out</th><th></th></tr>"
        f"</thead><tbody>{_rider_rows(ride)}</tbody></table>"
    )
    from pacing.report.sheet import w_prime_table
    from pacing.team.sheet import pull_off_sentence

    return (
        f"<h2>Team</h2><p>The time is taken on {escape(ride.finish_rider)}'s front wheel. "
        "Each turn ends at a bend exit, where the leader swings up the banking and rejoins "
        f"at the back. {escape(pull_off_sentence(ride))}</p>{turns}{riders}"
        "<h3>W' at the changes</h3><p>Each rider's W' balance as the leader swings off "
        f"(joules left over the share of their own W').</p>{w_prime_table(ride)}"
    )
