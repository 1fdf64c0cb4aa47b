"""Figures, the HTML report, lap schedules, actual splits and scenario comparison."""

import base64
import csv
import io
import json
import math
import re
import subprocess
import sys
from html.parser import HTMLParser
from types import SimpleNamespace

import matplotlib
import matplotlib.pyplot
import numpy as np
import pytest

from pacing import analysis, plots, report
from pacing import comparison as compare_module
from pacing.changes import Sensitivity
from pacing.cli import main
from pacing.comparison import compare, first_order_difference, problem_changes
from pacing.io import splits as splits_io
from pacing.io.scenarios import load_scenarios
from pacing.optimal.optimizer import PacingOptimizer
from pacing.problem import Problem, with_value
from pacing.ride import Ride
from pacing.simulation import simulate

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
LAP = 250.0
HALF_LAPS = 32  # 4 km on a 250 m track


@pytest.fixture(scope="module")
def optimizer():
    return PacingOptimizer(Problem())


@pytest.fixture(scope="module")
def optimum(optimizer):
    result = optimizer.solve(warm_start=False)
    assert result.success
    return result


@pytest.fixture(scope="module")
def ride():
    """The generic profile ridden by the simulator (a SimulationResult)."""
    return simulate(Problem())


@pytest.fixture(scope="module")
def replay(optimum):
    return analysis.replay_optimum(optimum)


def run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


class _Images(HTMLParser):
    """Collects every src/href and every <img> of a page, and checks tags are balanced."""

    VOID = frozenset({"meta", "img", "br", "hr", "link", "input"})

    def __init__(self):
        super().__init__()
        self.images, self.links, self.tags, self.open, self.unbalanced = [], [], [], [], []

    def handle_endtag(self, tag):
        if self.open and self.open[-1] == tag:
            self.open.pop()
        else:
            self.unbalanced.append(tag)

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.tags.append(tag)
        if tag not in self.VOID:
            self.open.append(tag)
        if tag == "img":
            self.images.append(attrs.get("src", ""))
        for key in ("src", "href"):
            if key in attrs and tag != "img":
                self.links.append(attrs[key])


def _decode_png(src: str) -> bytes:
    prefix = "data:image/png;base64,"
    assert src.startswith(prefix), src[:40]
    data = base64.b64decode(src[len(prefix) :], validate=True)
    assert data[:8] == PNG_SIGNATURE
    return data


# --------------------------------------------------------------------------------------------
# Figures


@pytest.mark.parametrize(
    "draw",
    [
        plots.power_speed_figure,
        plots.lean_w_prime_figure,
        plots.ride_figure,
        plots.simulation_figure,
        plots.lap_figure,
    ],
)
@pytest.mark.parametrize("which", ["optimum", "ride"])
def test_ride_figures_have_units_on_every_axis(draw, which, request):
    result = request.getfixturevalue(which)
    fig = draw(result)
    try:
        assert isinstance(fig, matplotlib.figure.Figure)
        axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
        for ax in axes:
            assert "[" in ax.get_ylabel() and "]" in ax.get_ylabel(), ax.get_ylabel()
        assert any("[m]" in ax.get_xlabel() for ax in axes)
        png = report.figure_png(fig)
        assert png[:8] == PNG_SIGNATURE
    finally:
        matplotlib.pyplot.close(fig)


def test_a_simulation_is_plotted_with_the_problem_it_rode(ride):
    fig = plots.power_speed_figure(ride)  # no problem=: the SimulationResult carries it
    try:
        power = fig.axes[0]
        assert power.get_title().startswith(f"{Problem().name} (simulation, rk4): power and")
        cp = [line for line in power.get_lines() if line.get_label() == "CP"]
        assert len(cp) == 1 and set(cp[0].get_ydata()) == {Problem().rider.cp_w}
        assert power.get_xlim() == pytest.approx((0.0, Problem().event.distance_m))
    finally:
        matplotlib.pyplot.close(fig)


def test_lap_average_says_which_laps(optimum, ride):
    mean = plots.lap_average(optimum)
    assert mean["label"] == "mean of laps 2-15" and mean["laps"] == list(range(2, 16))
    one = plots.lap_average(ride, lap=8)
    assert one["label"] == "lap 8"
    # The wheels take the outer line in the bends (eq. 11): never slower than the centre of
    # mass, faster in the bend's middle, equal on the straights.
    v = Problem().velodrome
    for m in (mean, one):
        assert np.all(m["speed_wheel_mps"] >= m["speed_com_mps"] - 1e-9)
        bend = np.isclose(v.curvature(m["lap_distance_m"]), 1 / v.bend_radius_m)
        assert bend.sum() > 100
        assert np.mean(m["speed_wheel_mps"][bend] / m["speed_com_mps"][bend]) > 1.01
    with pytest.raises(ValueError, match="lap must be a whole lap ridden, 1 to 16"):
        plots.lap_average(optimum, lap=17)


def test_predicted_times_exact_at_splits_and_between(optimum):
    marks = np.array([s.distance_m for s in optimum.splits])
    times = plots.predicted_times(optimum, marks)
    assert np.array_equal(times, [s.time_s for s in optimum.splits])
    # Between marks the interpolated time lies between its neighbours' times.
    mid = plots.predicted_times(optimum, [187.5])[0]
    assert times[0] < mid < times[1]
    assert math.isnan(plots.predicted_times(optimum, [4100.0])[0])


def _fake_rows(values, metres=False):
    """Sensitivity rows of the given effects: seconds, or metres at the gun."""
    return tuple(
        Sensitivity(
            parameter=f"p{i}",
            label=f"parameter {i}",
            unit="kg",
            value=1.0,
            dT_dp=math.nan if metres else v,
            step=1.0,
            step_unit="kg",
            seconds_per_step=math.nan if metres else v,
            dD_dp=v if metres else None,
            metres_per_step=v if metres else None,
        )
        for i, v in enumerate(values)
    )


def _fake_report(values):
    return SimpleNamespace(
        rows=_fake_rows(values),
        finish_time_s=250.0,
        method="optimum",
        wall_s=0.01,
        baseline_wall_s=1.0,
    )


def test_sensitivity_figure_ranks_bars_by_size():
    fig = plots.sensitivity_figure(_fake_report([0.2, -3.0, 1.0]), top=2)
    try:
        ax = fig.axes[0]
        widths = [patch.get_width() for patch in ax.patches]
        assert widths == [1.0, -3.0]  # largest at the top (last drawn)
        labels = [t.get_text() for t in ax.get_yticklabels()]
        assert labels[-1].startswith("parameter 1")
        assert "[s]" in ax.get_xlabel()
    finally:
        matplotlib.pyplot.close(fig)
    with pytest.raises(ValueError, match="no rows"):
        plots.sensitivity_figure(_fake_report([]))


def test_sensitivity_figure_of_a_time_limited_event_draws_metres_gained_in_blue():
    report = SimpleNamespace(
        rows=_fake_rows([-962.0, 40.0], metres=True),
        finish_time_s=3600.0,
        finish_distance_m=55737.7,
        time_limited=True,
        method="optimum",
    )
    fig = plots.sensitivity_figure(report)
    try:
        ax = fig.axes[0]
        assert [patch.get_width() for patch in ax.patches] == [40.0, -962.0]
        colours = [matplotlib.colors.to_hex(p.get_facecolor()[:3]) for p in ax.patches]
        blue, red = (matplotlib.colors.to_hex(f"C{k}") for k in (0, 3))
        assert colours == [blue, red]  # farther is better: the gain blue, the loss red
        assert "distance at the gun per step [m]" in ax.get_xlabel()
        assert "55,737.7 m at the gun" in ax.get_title()
        assert [t.get_text() for t in ax.texts] == ["+40.00 m", "-962.00 m"]
    finally:
        matplotlib.pyplot.close(fig)


# --------------------------------------------------------------------------------------------
# Lap schedule


def test_schedule_rows_and_csv_match_the_optimum(optimum):
    rows = report.schedule_rows(optimum)
    own = optimum.lap_table()
    assert len(rows) == HALF_LAPS == len(own)
    for mine, theirs in zip(rows, own, strict=True):
        for key in ("distance_m", "half_lap_s", "cumulative_s"):
            assert mine[key] == pytest.approx(theirs[key], abs=1e-12)
    table = list(csv.DictReader(io.StringIO(report.schedule_csv(optimum))))
    assert list(table[0]) == list(report.SCHEDULE_COLUMNS)
    assert [float(r["distance_m"]) for r in table] == [125.0 * k for k in range(1, 33)]
    assert float(table[-1]["cumulative_s"]) == pytest.approx(optimum.finish_time_s, abs=5e-4)
    laps = [float(r["lap_s"]) for r in table if r["lap_s"]]
    assert len(laps) == 16 and sum(laps) == pytest.approx(optimum.finish_time_s, abs=1e-2)
    halves = [float(r["half_lap_s"]) for r in table]
    assert sum(halves) == pytest.approx(optimum.finish_time_s, abs=2e-2)
    assert table[-1]["cumulative"] == plots.clock(optimum.finish_time_s, 2)


@pytest.mark.parametrize("which", ["optimum", "ride"])
def test_schedule_of_any_ride_is_its_lap_table_at_the_half_lap_marks(which, request):
    result = request.getfixturevalue(which)
    rows = report.schedule_rows(result)  # no lap length: the ride carries its problem
    own = result.lap_table()
    assert [r["half_lap"] for r in rows] == list(range(1, HALF_LAPS + 1))
    assert [r["distance_m"] for r in rows] == [125.0 * k for k in range(1, HALF_LAPS + 1)]
    assert [r["lap"] for r in rows] == [k / 2 for k in range(1, HALF_LAPS + 1)]
    assert [r["cumulative_s"] for r in rows] == [s.time_s for s in result.splits]
    for mine, theirs in zip(rows, own, strict=True):
        assert {k: mine[k] for k in theirs} == pytest.approx(theirs, nan_ok=True)
        assert mine["mean_speed_kmh"] == pytest.approx(3.6 * 125.0 / mine["half_lap_s"])
    # Whole laps carry the lap time of the ride's own laps; half laps none.
    whole = [r["lap_s"] for r in rows if r["half_lap"] % 2 == 0]
    assert whole == pytest.approx([lap.lap_time_s for lap in result.laps], abs=1e-9)
    assert all(math.isnan(r["lap_s"]) for r in rows if r["half_lap"] % 2)
    assert rows[-1]["cumulative_s"] == pytest.approx(result.finish_time_s, abs=1e-9)
    table = list(csv.DictReader(io.StringIO(report.schedule_csv(result))))
    assert [float(r["cumulative_s"]) for r in table] == pytest.approx(
        [s.time_s for s in result.splits], abs=5e-4
    )


def test_printable_schedule_page(optimum):
    page = report.schedule_html(optimum)
    assert "@media print" in page and "@page" in page
    parser = _Images()
    parser.feed(page)
    assert parser.tags.count("tr") == HALF_LAPS + 1
    assert not parser.open and not parser.unbalanced
    assert not parser.links and not parser.images
    assert plots.clock(optimum.finish_time_s, 2) in page


def test_the_schedule_page_is_made_for_a_phone(optimum):
    page = report.schedule_html(optimum)
    assert '<meta name="viewport" content="width=device-width, initial-scale=1">' in page
    # A real table: a header row of column headers, one per column of every row.
    head = re.search(r"<thead><tr>(.*?)</tr></thead>", page).group(1)
    assert re.findall(r"<th[^>]*>", head) == ['<th scope="col">'] * 8
    assert page.count('<td class="band">') == HALF_LAPS


def test_clock():
    assert plots.clock(250.68111) == "4:10.681"
    assert plots.clock(59.9999, 2) == "1:00.00"
    assert plots.clock(None) == "-" and plots.clock(math.nan) == "-"


# --------------------------------------------------------------------------------------------
# Actual splits


def test_parse_splits_accepts_seconds_and_clock_times():
    text = "# ridden\ndistance_m,time_s\n250,21.5\n\n500 , 0:37.0\n1000,1:07.9\n"
    got = splits_io.parse_splits(text, "s.csv")
    assert np.array_equal(got.distance_m, [250.0, 500.0, 1000.0])
    assert got.time_s == pytest.approx([21.5, 37.0, 67.9])
    assert got.source == "s.csv"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("distance,time\n250,21\n", "s.csv, line 1: the header must name"),
        ("distance_m,time_s\n250,abc\n", "s.csv, line 2: expected a distance"),
        ("distance_m,time_s\n250,21\n250,30\n", "s.csv, line 3: distance and time must increase"),
        ("distance_m,time_s\n250,21\n500,20\n", "s.csv, line 3: distance and time must increase"),
        ("distance_m,time_s\n-5,21\n", "s.csv, line 2: distance and time must be > 0"),
        ("distance_m,time_s\n250,1:75\n", "s.csv, line 2: expected a distance"),
        ("distance_m,time_s\n", "s.csv: no split rows"),
        ("", "s.csv: no header"),
    ],
)
def test_bad_splits_are_one_line_errors(text, message):
    with pytest.raises(ValueError, match=message) as info:
        splits_io.parse_splits(text, "s.csv")
    assert "\n" not in str(info.value)


def test_read_splits_names_a_missing_file(tmp_path):
    with pytest.raises(ValueError, match=r"nope\.csv: no such file"):
        splits_io.read_splits(tmp_path / "nope.csv")


def test_split_comparison_is_predicted_minus_ridden(optimum):
    marks = np.array([250.0, 1000.0, 4000.0])
    predicted = plots.predicted_times(optimum, marks)
    actual = analysis.ActualSplits(marks, predicted + np.array([0.5, -0.2, 1.0]), "hand")
    rows = analysis.split_comparison_rows(optimum, actual)
    assert [r["difference_s"] for r in rows] == pytest.approx([-0.5, 0.2, -1.0])
    assert [r["interval_difference_s"] for r in rows] == pytest.approx([-0.5, 0.7, -1.2])
    fig = plots.splits_figure(optimum, actual)
    try:
        assert "ridden" in fig.axes[0].get_ylabel() and "[s]" in fig.axes[0].get_ylabel()
    finally:
        matplotlib.pyplot.close(fig)


# --------------------------------------------------------------------------------------------
# The report


@pytest.fixture(scope="module")
def written_report(tmp_path_factory):
    """``pacing report --splits --sensitivity`` for the default problem, run once."""
    out = tmp_path_factory.mktemp("report")
    splits = out / "ridden.csv"
    splits.write_text("distance_m,time_s\n250,21.9\n1000,68.0\n2000,129.4\n4000,253.1\n")
    capture = io.StringIO()
    import contextlib

    with contextlib.redirect_stdout(capture):
        status = main(
            ["report", "--splits", str(splits), "--sensitivity", "--out", str(out / "site")]
        )
    return status, capture.getvalue(), out / "site"


def test_report_page_embeds_every_figure_as_png(written_report):
    status, _, site = written_report
    assert status == 0
    page = (site / "report.html").read_text(encoding="utf-8")
    parser = _Images()
    parser.feed(page)
    pngs = sorted(p.name for p in site.glob("*.png"))
    assert pngs == sorted(
        f"{n}.png"
        for n in ("power_speed", "lean_w_prime", "lap", "replay_check", "splits", "sensitivity")
    )
    assert not parser.open and not parser.unbalanced  # every element closed, in order
    assert len(parser.images) == len(pngs)
    embedded = {_decode_png(src) for src in parser.images}
    assert embedded == {(site / name).read_bytes() for name in pngs}
    # Self-contained: no scripts, style sheets or images from elsewhere.
    assert "link" not in parser.tags and "script" not in parser.tags
    assert all(not link.startswith(("http:", "https:", "//")) for link in parser.links)
    assert "Replay finish" in page and "Predicted against ridden splits" in page
    assert "What each parameter is worth" in page and "drag area CdA" in page
    assert "doi:10.1177/1754337111433242" in page


def test_report_csv_and_printable_schedule(written_report, optimum):
    _, out, site = written_report
    text = (site / "lap_schedule.csv").read_text(encoding="utf-8")
    rows = list(csv.DictReader(io.StringIO(text)))
    assert len(rows) == HALF_LAPS
    assert [float(r["distance_m"]) for r in rows] == [125.0 * k for k in range(1, 33)]
    cumulative = [float(r["cumulative_s"]) for r in rows]
    assert cumulative == pytest.approx([s.time_s for s in optimum.splits], abs=5e-4)
    assert "@media print" in (site / "lap_schedule.html").read_text(encoding="utf-8")
    assert "replayed by the simulator" in out and "against 4 ridden splits" in out


def test_replay_of_the_optimum_agrees(optimum, replay):
    # Two integrations of one model (collocation in distance, RK4 in time) of one power
    # profile: they agree to a few ms over four minutes (the profile is sampled within each
    # collocation interval, so the rest is the two discretisations' error).
    assert replay.finished
    assert replay.finish_time_s == pytest.approx(optimum.finish_time_s, abs=0.01)
    agreement = analysis.agreement(optimum, replay)
    assert agreement["max_split_difference_s"] < 0.01


def test_report_of_a_power_file(capsys, tmp_path, optimum):
    # The optimum's power, resampled at 2 Hz, written as a power file and replayed.
    t, p = optimum.power_against_time()
    grid = np.arange(0.0, 262.0, 0.5)
    path = tmp_path / "ride.csv"
    path.write_text(
        "time_s,power_w\n"
        + "".join(f"{a:g},{b:.1f}\n" for a, b in zip(grid, np.interp(grid, t, p), strict=True))
    )
    status, out, err = run(capsys, "report", "--power", str(path), "--out", str(tmp_path / "r"))
    assert status == 0, err
    assert out.startswith("Simulated ride: default")
    pngs = {p.stem for p in (tmp_path / "r").glob("*.png")}
    assert pngs == {"power_speed", "lean_w_prime", "lap"}
    page = (tmp_path / "r" / "report.html").read_text(encoding="utf-8")
    assert str(path) in page
    # 2 Hz sampling of the start costs a little: the replay lands within 0.5 s of the optimum.
    finish = float(out.split("(")[1].split(" s)")[0])
    assert finish == pytest.approx(optimum.finish_time_s, abs=0.5)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["report", "--out", "{tmp}/x", "--splits", "{tmp}/none.csv"], "none.csv: no such file"),
        (["report", "--out", "{tmp}/x", "--set", "rider.cda=1"], "unknown key 'rider.cda'"),
        (["compare", "default"], "needs OTHER.toml or at least one --set"),
        (["compare", "default", "nowhere.toml"], "nowhere.toml: no such file"),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys, tmp_path, argv, message):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    status, _, err = run(capsys, *argv)
    assert status == 2
    assert message in err and err.count("\n") == 1


def test_write_report_into_a_file_is_an_error(tmp_path, optimum):
    rendered = report.Report("t", "<html></html>", {}, "", "")
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(ValueError, match="cannot write the report"):
        report.write_report(rendered, blocker / "out")


# --------------------------------------------------------------------------------------------
# Scenario comparison


@pytest.fixture(scope="module")
def cda_comparison(optimizer):
    base, other, base_label, other_label = load_scenarios("default", None, ["rider.cda_m2=0.18"])
    return compare(base, other, base_label=base_label, other_label=other_label, optimizer=optimizer)


def test_compare_cda_saves_seconds(cda_comparison):
    c = cda_comparison
    assert c.success and c.shared_optimizer
    assert c.changes == (("rider.cda_m2", 0.19, 0.18),)
    # At constant power a drag-dominated ride's time scales as CdA^(1/3): 0.18 instead of
    # 0.19 would save T (1 - (18/19)^(1/3)) = 4.5 s over 250.7 s. Rolling resistance and
    # the start (neither helped by CdA) take a share, so the saving is less, but not much.
    bound = c.base.finish_time_s * (1 - (0.18 / 0.19) ** (1 / 3))
    assert -bound < c.finish_difference_s < -0.8 * bound
    rows = c.lap_rows()
    assert len(rows) == 16
    assert sum(r["difference_s"] for r in rows) == pytest.approx(c.finish_difference_s)
    assert rows[-1]["cumulative_difference_s"] == pytest.approx(c.finish_difference_s)
    assert all(r["difference_s"] < 0 for r in rows)  # faster on every lap


def test_compare_agrees_with_first_order_estimate(cda_comparison, optimizer):
    estimate = first_order_difference(cda_comparison, optimizer=optimizer)
    # T(CdA) is concave like CdA^(1/3): a tangent at 0.19 misses the 0.01 change by about
    # (1/2)(2/3)(0.01/0.19) = 1.8 %, so a few % is the tolerance.
    assert estimate["estimate_s"] == pytest.approx(cda_comparison.finish_difference_s, rel=0.03)
    # A concave function lies below its tangent: the exact saving exceeds the estimate.
    assert cda_comparison.finish_difference_s < estimate["estimate_s"] < 0


def test_compare_agrees_with_sensitivity_module(cda_comparison, optimizer):
    pytest.importorskip("pacing.sensitivity")
    from pacing.sensitivity import optimum_sensitivities

    row = optimum_sensitivities(Problem(), optimizer).row("cda_m2")
    first_order = row.dT_dp * (0.18 - 0.19)
    assert first_order == pytest.approx(cda_comparison.finish_difference_s, rel=0.03)


def test_compare_cli_prints_and_writes_json(capsys, tmp_path):
    out_json = tmp_path / "c.json"
    status, out, err = run(
        capsys,
        "compare",
        "default",
        "--set",
        "rider.cda_m2=0.18",
        "--json",
        str(out_json),
        "--plot",
        str(tmp_path / "c.png"),
    )
    assert status == 0, err
    assert "rider.cda_m2: 0.19 -> 0.18" in out and "warm-started" in out
    assert "finish: base 4:" in out and "faster" in out
    doc = json.loads(out_json.read_text())
    assert -5 < doc["finish_difference_s"] < -3
    assert len(doc["laps"]) == 16 and doc["shared_optimizer"] is True
    assert doc["other"]["finish_time_s"] - doc["base"]["finish_time_s"] == pytest.approx(
        doc["finish_difference_s"]
    )
    assert (tmp_path / "c.png").read_bytes()[:8] == PNG_SIGNATURE


def test_problem_changes_lists_derived_quantities():
    base, other, _, _ = load_scenarios("default", None, ["environment.altitude_m=1000"])
    keys = [key for key, _, _ in problem_changes(base, other)]
    assert "environment.altitude_m" in keys and "environment.air_pressure_pa" in keys
    assert problem_changes(base, base) == ()


# --------------------------------------------------------------------------------------------
# Any Ride, and broken input


def _as_plain_ride(ride, **changes):
    """The simulated ride as a plain Ride (not a SimulationResult), with ``changes``."""
    fields = {
        "problem": Problem(),
        "finish_time_s": ride.finish_time_s,
        "splits": ride.splits,
        "laps": ride.laps,
        "series": dict(ride.series),
        "warnings": (),
        "notes": (),
    }
    return Ride(**{**fields, **changes})


def test_a_plain_ride_is_plotted_with_its_own_problem(ride):
    fig = plots.power_speed_figure(_as_plain_ride(ride))
    assert fig.axes[0].get_title().startswith("default (ride): power and speed")
    assert report.schedule_rows(_as_plain_ride(ride))[-1]["cumulative_s"] == ride.finish_time_s


def test_report_keeps_the_callers_notes_and_lists_each_warning_once(ride):
    slip = "tyre slips at s = 112 m: side/normal force 1.08 &gt; 0.9"  # '>' as HTML writes it
    own = "power: a hand-made profile"
    left_out = "sensitivities left out: the ride does not finish"
    plain = _as_plain_ride(ride, warnings=(slip.replace("&gt;", ">"),), notes=(own,))
    page = report.render_report(plain, notes=[left_out]).html
    assert page.count(slip) == 1 and f'<li class="warn">{slip}</li>' in page
    assert page.count(own) == 1 and f"<li>{own}</li>" in page
    assert page.count(left_out) == 1 and f"<li>{left_out}</li>" in page


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("power_w", 1e300, "cannot plot power_w: 1e+300 W is beyond"),
        ("speed_wheel_mps", math.inf, "cannot plot speed_wheel_mps: 1 of its values are not"),
        ("w_prime_balance_j", math.nan, "cannot plot w_prime_balance_j: 1 of its values"),
    ],
)
@pytest.mark.parametrize("draw", [plots.simulation_figure, plots.ride_figure, plots.lap_figure])
def test_plots_refuse_broken_series_in_one_line(ride, draw, name, value, message):
    series = dict(ride.series)
    series[name] = np.array(series[name], dtype=float)
    series[name][len(series[name]) // 2] = value
    with pytest.raises(ValueError, match=re.escape(message)) as info:
        draw(_as_plain_ride(ride, series=series))
    assert "\n" not in str(info.value)


def test_importing_plots_leaves_the_backend_alone():
    # A notebook's backend is its own: importing the figures selects none and needs no pyplot.
    code = (
        "import sys, matplotlib; matplotlib.use('svg'); import pacing.plots, pacing.report; "
        "assert matplotlib.get_backend() == 'svg', matplotlib.get_backend(); "
        "assert 'matplotlib.pyplot' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_a_split_cell_longer_than_the_csv_limit_is_a_one_line_error(capsys, tmp_path):
    huge = "1" * 200_000  # beyond the csv module's 131,072-character field limit
    with pytest.raises(ValueError, match=r"s\.csv, line 3: not a CSV line") as info:
        splits_io.parse_splits(f"distance_m,time_s\n250,21.5\n500,{huge}\n", "s.csv")
    assert "\n" not in str(info.value) and len(str(info.value)) < 200
    # Below the limit the cell is read, refused as a number, and the message stays short.
    with pytest.raises(ValueError, match=r"s\.csv, line 2: expected a distance") as info:
        splits_io.parse_splits(f"distance_m,time_s\n250,{'x' * 100_000}\n", "s.csv")
    assert len(str(info.value)) < 200
    path = tmp_path / "long.csv"
    path.write_text(f"distance_m,time_s\n250,{huge}\n")
    status, _, err = run(capsys, "report", "--out", str(tmp_path / "x"), "--splits", str(path))
    assert status == 2 and "long.csv, line 2: not a CSV line" in err and err.count("\n") == 1


def test_simulate_plot_of_absurd_power_is_bad_input(capsys, tmp_path):
    power = tmp_path / "absurd.csv"
    power.write_text("time_s,power_w\n0,1e300\n300,1e300\n")
    status, _, err = run(
        capsys, "simulate", "--paper", "--power", str(power), "--plot", str(tmp_path / "p.png")
    )
    assert status == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "p.png").exists()


def test_with_value_is_the_one_way_to_change_a_value():
    changed = with_value(Problem(), "rider.cda_m2", 0.18)
    assert changed.rider.cda_m2 == 0.18 and Problem().rider.cda_m2 == 0.19
    assert compare_module.with_value is with_value
    with pytest.raises(ValueError, match=r"unknown key 'rider\.cda'"):
        with_value(Problem(), "rider.cda", 0.18)
    with pytest.raises(ValueError, match="unknown section 'ryder'"):
        with_value(Problem(), "ryder.cda_m2", 0.18)


def test_each_kind_of_ride_says_what_it_is(optimum, ride):
    assert (optimum.kind, optimum.label, optimum.success) == ("optimum", "optimum", True)
    assert (ride.kind, ride.label, ride.success) == ("simulation", "simulation, rk4", True)
    assert "Times from the optimal pacing." in report.schedule_html(optimum)
    assert "Times from the simulated ride." in report.schedule_html(ride)


def test_schedule_for_the_line_has_laps_to_go_band_and_power(optimum):
    rows = report.schedule_rows(optimum, tolerance_s=0.3)
    assert [r["laps_to_go"] for r in rows] == [16 - k / 2 for k in range(1, HALF_LAPS + 1)]
    for row in rows:
        assert row["ahead_if_under_s"] == pytest.approx(row["cumulative_s"] - 0.3, abs=1e-12)
        assert row["behind_if_over_s"] == pytest.approx(row["cumulative_s"] + 0.3, abs=1e-12)
        assert row["power_w_per_kg"] == pytest.approx(row["mean_power_w"] / 80.0)
    table = list(csv.DictReader(io.StringIO(report.schedule_csv(optimum, 0.3))))
    assert float(table[0]["laps_to_go"]) == 15.5 and float(table[-1]["laps_to_go"]) == 0
    assert float(table[3]["behind_if_over_s"]) == pytest.approx(
        rows[3]["cumulative_s"] + 0.3, abs=1e-3
    )
    assert float(table[3]["power_w"]) == pytest.approx(rows[3]["mean_power_w"], abs=0.5)
    page = report.schedule_html(optimum, tolerance_s=0.3)
    assert "more than 0.3 s before" in page and "Power (W)" in page and "[S]" not in page.upper()
    with pytest.raises(ValueError, match=r"tolerance must be in \[0, 10\] s, got -1"):
        report.schedule_rows(optimum, tolerance_s=-1)


def test_ridden_splits_far_from_the_prediction_warn(tmp_path, capsys):
    from pacing.cli import main

    splits = tmp_path / "ridden.csv"
    splits.write_text("distance_m,time_s\n1000,70.0\n2000,131.0\n4000,417.7\n")  # 167 s late
    assert main(["report", "--splits", str(splits), "--out", str(tmp_path / "r")]) == 0
    err = capsys.readouterr().err
    assert "predicted and ridden splits part by -16" in err and "at 4000 m" in err
    page = (tmp_path / "r" / "report.html").read_text()
    assert '<p class="warn">Warning: predicted and ridden splits part by' in page
    close = tmp_path / "close.csv"
    close.write_text("distance_m,time_s\n4000,251.5\n")
    assert main(["report", "--splits", str(close), "--out", str(tmp_path / "c")]) == 0
    assert "part by" not in capsys.readouterr().err


@pytest.mark.parametrize(
    ("end_m", "step_m"),
    [(250.0, 100.0), (1000.0, 100.0), (4000.0, 500.0), (12000.0, 1000.0), (55761.0, 5000.0)],
)
def test_a_distance_axis_labels_at_most_twelve_ticks(end_m, step_m):
    from pacing.plots._base import distance_step

    assert distance_step(end_m) == step_m and end_m / step_m <= 12
