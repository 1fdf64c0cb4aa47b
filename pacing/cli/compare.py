"""``pacing compare``: optimise two scenarios and show them side by side, lap by lap."""

from __future__ import annotations

import json
import math
import numbers

from pacing.cli._common import CommandError


def _row(cells, widths) -> str:
    return "  " + "".join(f"{c:>{w}}" for c, w in zip(cells, widths, strict=True))


DERIVED = {
    "rider.drag_area_m2": ("drag area CdA used", "m^2", "eq. 15"),
    "environment.air_pressure_pa": ("air pressure used", "Pa", "eq. 14"),
}
"""Derived quantities that :func:`pacing.comparison.problem_changes` lists: label, unit, source."""


def toml_value(value) -> str:
    """A problem value as a problem file spells it (``(not set)`` for None)."""
    if value is None:
        return "(not set)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, tuple | list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return str(value)


def _print_changes(changes) -> None:
    """The problem-file keys that differ, then the derived quantities they change."""
    if not changes:
        print("  the two problems are the same")
    for key, a, b in changes:
        if key not in DERIVED:
            print(f"  {key}: {toml_value(a)} -> {toml_value(b)}")
    for key, a, b in changes:
        if key in DERIVED:
            label, unit, source = DERIVED[key]
            print(f"  so the {label}: {float(a):.6g} -> {float(b):.6g} {unit} ({source})")


def run(args) -> int:
    """Optimise two scenarios and print the difference in finish and lap times."""
    from pacing.cli._common import clock
    from pacing.comparison import compare, first_order_difference
    from pacing.io.scenarios import load_scenarios

    base, other, base_label, other_label = load_scenarios(args.base, args.other, args.overrides)
    result = compare(base, other, base_label=base_label, other_label=other_label)
    print(f"Compare  base: {result.base_label}")
    print(f"        other: {result.other_label}")
    _print_changes(result.changes)
    how = (
        "one optimiser, the other warm-started from the base"
        if result.shared_optimizer
        else "two optimisers (different race structure)"
    )
    print(
        f"  solved with {how}: {result.base.solver.iterations} and "
        f"{result.other.solver.iterations} iterations, {result.wall_s:.1f} s in all"
    )
    print()
    if result.same_laps():
        widths = (5, 10, 10, 10, 9, 12, 12, 9)
        print(_row(("lap", "distance", "base", "other", "diff", "base", "other", "diff"), widths))
        print(_row(("", "[m]", "lap [s]", "lap [s]", "[s]", "cum.", "cum.", "[s]"), widths))
        for row in result.lap_rows():
            print(
                _row(
                    (
                        row["lap"],
                        f"{row['distance_m']:.0f}",
                        f"{row['base_lap_s']:.3f}",
                        f"{row['other_lap_s']:.3f}",
                        f"{row['difference_s']:+.3f}",
                        clock(row["base_cumulative_s"], 2),
                        clock(row["other_cumulative_s"], 2),
                        f"{row['cumulative_difference_s']:+.3f}",
                    ),
                    widths,
                )
            )
        print()
    diff = result.finish_difference_s
    print(
        f"  finish: base {clock(result.base.finish_time_s)}, other "
        f"{clock(result.other.finish_time_s)}: {diff:+.3f} s "
        f"({'faster' if diff < 0 else 'slower' if diff > 0 else 'the same'}, "
        f"{100 * diff / result.base.finish_time_s:+.2f} %)"
    )
    estimate = None
    if args.first_order:
        try:
            estimate = first_order_difference(result)
        except ValueError as exc:
            print(f"  first-order estimate: not available ({exc})")
        else:
            terms = ", ".join(
                f"dT/d({key}) = {d:+.4g} s per unit" for key, (d, _, _) in estimate["terms"].items()
            )
            print(
                f"  first-order estimate from the base's gradient: "
                f"{estimate['estimate_s']:+.3f} s ({terms})"
            )
    for note in result.notes:
        print(f"  note: {note}")
    for label, side in (("base", result.base), ("other", result.other)):
        for warning in side.warnings:
            print(f"  warning ({label}): {warning}")
    if args.json:
        from pacing.io.results import write_json

        document = result.to_dict()
        if estimate is not None:
            document["first_order"] = {
                "estimate_s": estimate["estimate_s"],
                "terms": {k: list(v) for k, v in estimate["terms"].items()},
            }
        print(f"  wrote {write_json(args.json, document)}")
    if args.plot:
        from pacing import plots

        if result.same_laps():
            print(f"  wrote {plots.save(plots.comparison_figure(result), args.plot)}")
        else:
            print("  no plot: the two scenarios have different laps")
    if not result.success:
        failed = [
            f"{label}: {side.solver.status}"
            for label, side in (("base", result.base), ("other", result.other))
            if not side.success
        ]
        raise CommandError("optimisation failed (" + "; ".join(failed) + ")")
    if not math.isfinite(diff):
        raise CommandError("the finish-time difference is not a number")
    return 0


def register(sub) -> None:
    """Add the sub-command to the ``pacing`` command's subparsers."""
    p = sub.add_parser(
        "compare",
        help="optimise two scenarios and show the difference in finish and lap times",
        description="OTHER defaults to BASE with the --set overrides applied; with OTHER "
        "given, the overrides apply to OTHER.",
    )
    p.add_argument("base", metavar="BASE", help="problem TOML file or built-in name")
    p.add_argument("other", metavar="OTHER", nargs="?", help="problem TOML file or built-in name")
    p.add_argument(
        "--set",
        dest="overrides",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="change one value of the other scenario, e.g. --set rider.cda_m2=0.18 (repeatable)",
    )
    p.add_argument(
        "--first-order",
        action="store_true",
        help="also estimate the difference from the base's gradient (finite differences)",
    )
    p.add_argument("--json", metavar="OUT", help="write the comparison as JSON")
    p.add_argument("--plot", metavar="OUT.png", help="draw lap times and the gap lap by lap")
    p.set_defaults(func=run)
