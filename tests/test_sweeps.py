"""Sweeps: grids, samples, rows equal to the solves they stand for, on workers and on Dask."""

import contextlib
import csv
import itertools
import json
import math
import re
import sys
import time

import numpy as np
import pytest

from pacing.cli import main
from pacing.io.problems import load_problem
from pacing.io.scenarios import read_scenario_table
from pacing.optimal.optimizer import PacingOptimizer
from pacing.problem import with_value
from pacing.profile import PowerProfile
from pacing.simulation import simulate
from pacing.sweeps import (
    Axis,
    grid_scenarios,
    parse_axis,
    sample_scenarios,
    solve_chunk,
    spread_summary,
    sweep,
)

CDA = {"rider.cda_m2": [0.185, 0.19, 0.195]}


def test_parse_axis():
    assert parse_axis("rider.cda_m2=0.17:0.23:4").values == pytest.approx((0.17, 0.19, 0.21, 0.23))
    assert parse_axis("bike.chainring_teeth=58,60,62") == Axis("bike.chainring_teeth", (58, 60, 62))
    assert parse_axis("rider.cp_w=450:450:1").values == (450.0,)
    for bad, message in [
        ("rider.cda_m2", r"must be KEY=START:STOP:N"),
        ("rider.cda_m2=0.1:0.2", r"a range is START:STOP:N"),
        ("rider.cda_m2=0.1:0.2:0", r"N must be a whole number from 1 to 10000"),
        ("rider.cda_m2=a,b", r"'a' is not a number"),
        ("rider.cda_m2=nan,0.2", r"'nan' is not a finite number"),
    ]:
        with pytest.raises(ValueError, match=message):
            parse_axis(bad)


def test_grid_is_a_snake_of_every_combination():
    axes = [parse_axis("a.x=1:3:3"), parse_axis("b.y=10,20"), parse_axis("c.z=5,6")]
    points = grid_scenarios(axes)
    assert len(points) == 12
    assert len({tuple(p.values()) for p in points}) == 12
    for one, two in itertools.pairwise(points):
        assert sum(one[k] != two[k] for k in one) == 1  # neighbours differ in one key
    with pytest.raises(ValueError, match="a key is given twice"):
        grid_scenarios([axes[0], axes[0]])


def test_rows_are_the_solves_they_stand_for_and_failures_are_rows():
    problem = load_problem()
    rows = sweep(problem, {**CDA, "rider.cp_w": [460, 5000]}, workers=1, as_frame=False)
    assert len(rows) == 6 and [r["scenario"] for r in rows] == list(range(6))
    cold = PacingOptimizer(problem)
    for row in rows:
        if row["rider.cp_w"] == 5000:
            assert not row["success"] and math.isnan(row["finish_time_s"])
            assert row["status"] == "invalid: rider.cp_w must be in [50, 1000], got 5000"
            continue
        alone = cold.solve(
            with_value(problem, "rider.cda_m2", row["rider.cda_m2"]), warm_start=False
        )
        assert row["success"] and row["status"] == "Solve_Succeeded"
        assert row["finish_time_s"] == pytest.approx(alone.finish_time_s, abs=1e-6)
        assert row["iterations"] > 0 and row["seconds"] > 0


def test_a_failed_solve_is_a_row(monkeypatch):
    from pacing import sweeps

    def broken(*_):
        raise RuntimeError("the solver fell over")

    monkeypatch.setattr(sweeps, "_solve_one", broken)
    (row,) = solve_chunk(load_problem(), [(0, {"rider.cda_m2": 0.2})])
    assert row["status"] == "error: RuntimeError: the solver fell over" and not row["success"]


def test_replay_mode_rides_the_power_in_each_scenario():
    problem = load_problem()
    t = np.arange(0.0, 400.0)
    power = PowerProfile.from_points(t, np.where(t < 20, 900.0, 520.0))
    rows = sweep(problem, CDA, power=power, workers=1, as_frame=False)
    for row in rows:
        alone = simulate(with_value(problem, "rider.cda_m2", row["rider.cda_m2"]), power)
        assert row["finish_time_s"] == alone.finish_time_s
        assert row["status"] == "finished" and row["iterations"] == -1


def test_samples_and_their_spread():
    problem = load_problem()
    draws = sample_scenarios(
        problem, {"rider.cda_m2": 0.005, "bike.chainring_teeth": 2}, 4000, seed=3
    )
    assert draws == sample_scenarios(
        problem, {"rider.cda_m2": 0.005, "bike.chainring_teeth": 2}, 4000, seed=3
    )
    cda = np.array([d["rider.cda_m2"] for d in draws])
    assert abs(cda.mean() - 0.19) < 4 * 0.005 / math.sqrt(4000)
    assert cda.std() == pytest.approx(0.005, rel=0.05)
    assert all(isinstance(d["bike.chainring_teeth"], int) for d in draws)
    with pytest.raises(ValueError, match=r"unknown key 'rider\.cda'"):
        sample_scenarios(problem, {"rider.cda": 0.01}, 3)
    rows = [
        {"success": True, "finish_time_s": t, "splits_s": [t / 2, t]} for t in (250.0, 252.0, 254.0)
    ] + [{"success": False, "finish_time_s": math.nan}]
    summary = spread_summary(rows)
    assert (summary["count"], summary["finished"]) == (4, 3)
    assert summary["finish_time_s"]["mean"] == 252.0 and summary["finish_time_s"]["std"] == 2.0
    assert summary["splits"][0]["mean_s"] == 126.0 and summary["splits"][0]["std_s"] == 1.0


def test_local_workers_and_a_dask_cluster_give_the_same_rows():
    distributed = pytest.importorskip("distributed")
    problem = load_problem()
    local = sweep(problem, CDA, workers=2, as_frame=False)
    with (
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        remote = sweep(problem, CDA, client=client, as_frame=False)
    assert [r["scenario"] for r in remote] == [r["scenario"] for r in local]
    for a, b in zip(local, remote, strict=True):
        assert a["rider.cda_m2"] == b["rider.cda_m2"] and a["status"] == b["status"]
        # Warm starts depend on which worker solved what before: equal to the solver's tolerance.
        assert a["finish_time_s"] == pytest.approx(b["finish_time_s"], abs=1e-6)


def test_scenario_table(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text(
        "# squad\nrider.cda_m2,rider.cp_w,bike.chainring_teeth\n0.19,460,60\n0.2,450.5,62\n"
    )
    assert read_scenario_table(path) == [
        {"rider.cda_m2": 0.19, "rider.cp_w": 460, "bike.chainring_teeth": 60},
        {"rider.cda_m2": 0.2, "rider.cp_w": 450.5, "bike.chainring_teeth": 62},
    ]
    for text, message in [
        ("", r"no header row"),
        ("cda\n0.2\n", r"line 1: 'cda' is not a problem key"),
        ("rider.cda_m2\n", r"no scenarios after the header"),
        ("rider.cda_m2,rider.cp_w\n0.2\n", r"line 2: 1 cells for the 2 keys"),
        ("rider.cda_m2\nfast\n", r"line 2: rider.cda_m2 = 'fast' is not a number"),
    ]:
        path.write_text(text)
        with pytest.raises(ValueError, match=message):
            read_scenario_table(path)


def test_scenario_table_refuses_a_column_twice(tmp_path, capsys):
    # issue 28: a key given twice took the last column's values without a word
    path = tmp_path / "scenarios.csv"
    path.write_text(
        "rider.cda_m2,rider.cp_w,bike.chainring_teeth,x.y,rider.cda_m2\n0.19,460,60,1,0.2\n"
    )
    message = f"{path}: column 'rider.cda_m2' appears twice (columns 1 and 5)"
    with pytest.raises(ValueError, match=re.escape(message)):
        read_scenario_table(path)
    status = main(["sweep", "--scenarios", str(path)])
    err = capsys.readouterr().err
    assert status == 2 and err == f"pacing: error: {message}\n"


def test_cli_sweep_writes_rows_and_marks_the_impossible(tmp_path, capsys):
    out, png = tmp_path / "rows.csv", tmp_path / "rows.png"
    argv = [
        "sweep",
        "--grid",
        "rider.cda_m2=0.19,0.2",
        "--grid",
        "rider.cp_w=460,5000",
        "--workers",
        "1",
        "--csv",
        str(out),
        "--plot",
        str(png),
        "--json",
        str(tmp_path / "r.json"),
    ]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "4 scenarios in" in captured.out and "2 failed" in captured.out
    assert "pacing sweep: 4/4 scenarios" in captured.err
    lines = out.read_text().splitlines()
    table = list(csv.DictReader(line for line in lines if not line.startswith("#")))
    assert [r["rider.cp_w"] for r in table] == ["460", "5000", "5000", "460"]
    assert [r["success"] for r in table] == ["1", "0", "0", "1"]
    assert png.stat().st_size > 5000
    assert len(json.loads((tmp_path / "r.json").read_text())["rows"]) == 4


def test_cli_sample_reports_the_spread_of_the_schedule(capsys):
    argv = ["sweep", "--sample", "3", "--spread", "rider.cda_m2=0.003", "--workers", "1"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "finish:" in out and "± " in out and "half lap" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["sweep"], "needs one of --grid KEY=..., --scenarios FILE.csv or --sample N"),
        (
            ["sweep", "--grid", "rider.cda_m2=0.2", "--spread", "rider.cda_m2=0.1"],
            "--spread needs --sample N",
        ),
        (["sweep", "--sample", "5"], "--sample N needs at least one --spread KEY=SD"),
        (["sweep", "--grid", "rider.cda_m2=1:2"], "a range is START:STOP:N"),
        (["sweep", "--sample", "2", "--spread", "rider.cda_m2=-1"], "is not KEY=SD with SD > 0"),
        (
            ["sweep", "--grid", "a.b=1", "--grid", "c.d=1", "--grid", "e.f=1", "--plot", "x.png"],
            "--plot draws one or two swept keys",
        ),
    ],
)
def test_cli_sweep_bad_input(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_cli_scheduler_needs_dask(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)
    assert main(["sweep", "--grid", "rider.cda_m2=0.2", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "pip install 'track-pacing[dask]'" in capsys.readouterr().err


# --------------------------------------------------------------------------------------------
# Unknown keys: refused before any solve


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--grid", "foo.bar=1:2:2"], "unknown key 'foo.bar' in --grid: the sections are rider, "),
        (["--grid", "rider.nokey=1,2"], "unknown key 'rider.nokey' in --grid: rider has mass_kg, "),
        (["--grid", "team.change_m=1,2"], "unknown key 'team.change_m' in --grid: the sections"),
        (["--sample", "3", "--spread", "rider.zzz=1"], "unknown key 'rider.zzz' in --spread: "),
        (["--scenarios", "SCENARIOS"], "unknown key 'bike.nokey' in --scenarios "),
    ],
)
def test_cli_unknown_keys_are_bad_input_before_any_solve(
    argv, message, capsys, monkeypatch, tmp_path
):
    def no_solve(*args, **kwargs):
        raise AssertionError("an optimiser was built")

    monkeypatch.setattr(PacingOptimizer, "__init__", no_solve)
    table = tmp_path / "s.csv"
    table.write_text("rider.cda_m2,bike.nokey\n0.2,1\n")
    argv = [str(table) if a == "SCENARIOS" else a for a in argv]
    assert main(["sweep", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pacing: error: ") and message in err and err.count("\n") == 1, err


def test_sweep_refuses_an_unknown_key_before_any_solve(monkeypatch):
    def no_solve(*args, **kwargs):
        raise AssertionError("an optimiser was built")

    monkeypatch.setattr(PacingOptimizer, "__init__", no_solve)
    problem = load_problem()
    with pytest.raises(
        ValueError,
        match=r"unknown key 'rider.nokey' in the sweep's scenarios: rider has mass_kg, cda_m2",
    ):
        sweep(problem, scenarios=[{"rider.cda_m2": 0.2}, {"rider.nokey": 1}], workers=1)


# --------------------------------------------------------------------------------------------
# A Dask scheduler that does not answer


class _Blocked:
    """A call that blocks, as a scheduler that accepts and never answers makes Dask's do
    (for at most 20 s: the code before this test's fix failed instead of hanging)."""

    def __init__(self):
        import threading

        self.event = threading.Event()

    def __call__(self, *args, **kwargs):
        if not self.event.wait(20):
            raise RuntimeError("blocked for 20 s")


def _fake_distributed(client_class, wait=None):
    import types

    module = types.ModuleType("distributed")
    module.Client = client_class
    module.wait = wait
    return module


def test_cli_a_silent_scheduler_is_bad_input_within_the_timeout(monkeypatch, capsys):
    import pacing.cluster

    blocked = _Blocked()
    monkeypatch.setitem(sys.modules, "distributed", _fake_distributed(blocked))
    monkeypatch.setattr(pacing.cluster, "SCHEDULER_TIMEOUT_S", 0.5)
    try:
        argv = ["sweep", "--grid", "rider.cda_m2=0.2", "--scheduler", "tcp://10.0.0.9:8786"]
        assert main(argv) == 2
    finally:
        blocked.event.set()
    err = capsys.readouterr().err
    assert err == "pacing: error: --scheduler tcp://10.0.0.9:8786: no answer within 0.5 s\n"


class _FakeFuture:
    def __init__(self, rows):
        self.rows = rows

    def result(self):
        return self.rows


class _FakeClient:
    """A client whose scheduler answers (or not) and whose chunks come after one wait."""

    def __init__(self, scheduler_answers):
        import types

        self.scheduler = types.SimpleNamespace(address="tcp://10.0.0.9:8786")
        self.blocked = _Blocked()
        self.scheduler_info = (lambda: {}) if scheduler_answers else self.blocked
        self.waits = 0

    def nthreads(self):
        return {"worker": 1}

    def map(self, function, bases, chunks, *rest, pure):
        rows = [[{"scenario": i, "values": v} for i, v in chunk] for chunk in chunks]
        return [_FakeFuture(r) for r in rows]

    def wait(self, pending, timeout, return_when):
        self.waits += 1
        if self.waits == 1:  # nothing done within the timeout, as distributed.wait says
            time.sleep(timeout)
            raise TimeoutError
        return set(pending[:1]), set(pending[1:])


@pytest.mark.parametrize("answers", [True, False])
def test_waits_on_the_workers_end_when_the_scheduler_is_silent(monkeypatch, answers):
    client = _FakeClient(answers)
    monkeypatch.setitem(sys.modules, "distributed", _fake_distributed(None, client.wait))
    problem = load_problem()
    try:
        if answers:  # a long chunk is waited for
            rows = sweep(problem, CDA, client=client, as_frame=False, compile="no", timeout_s=0.3)
            assert [row["scenario"] for row in rows] == [0, 1, 2] and client.waits == 4
        else:
            with pytest.raises(
                TimeoutError, match=r"^scheduler tcp://10.0.0.9:8786: no answer within 0.3 s$"
            ):
                sweep(problem, CDA, client=client, as_frame=False, compile="no", timeout_s=0.3)
    finally:
        client.blocked.event.set()


def test_cli_a_real_scheduler_address_that_never_answers(monkeypatch, capsys):
    pytest.importorskip("distributed")
    import socket
    import threading

    import pacing.cluster

    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    accepted = []

    def accept():  # accepts every connection and never answers
        with contextlib.suppress(OSError):
            while True:
                accepted.append(listener.accept()[0])

    threading.Thread(target=accept, daemon=True).start()
    monkeypatch.setattr(pacing.cluster, "SCHEDULER_TIMEOUT_S", 1.0)
    address = f"tcp://127.0.0.1:{listener.getsockname()[1]}"
    try:
        assert main(["sweep", "--grid", "rider.cda_m2=0.2", "--scheduler", address]) == 2
    finally:
        listener.close()
        for connection in accepted:
            connection.close()
    assert accepted  # Dask did connect
    err = capsys.readouterr().err
    assert err == f"pacing: error: --scheduler {address}: no answer within 1 s\n"


def test_a_scenario_starts_only_from_solutions_of_its_own_nlp():
    # Two hours whose race ends a lap apart have NLPs of one size (their blocks of laps
    # moved by a lap) but not one NLP: a start is taken from the same structure only.
    import dataclasses

    import numpy as np

    from pacing.io.problems import load_problem
    from pacing.optimal.optimizer import PacingOptimizer
    from pacing.optimal.settings import IpoptSettings
    from pacing.sweeps import _start

    hour = load_problem("hour")
    faster = dataclasses.replace(hour, rider=dataclasses.replace(hour.rider, cp_w=446.0))
    a, b = (PacingOptimizer(p, solver=IpoptSettings(compile="no")) for p in (hour, faster))
    assert a.transcription.nlp["x"].numel() == b.transcription.nlp["x"].numel()
    assert a.structure != b.structure
    solution = {k: np.zeros(3) for k in ("x", "lam_x", "lam_g")}
    history = [(np.array([0.0]), {**solution, "structure": a.structure})]
    assert _start(np.array([1.0]), history, b.structure) is None
    assert _start(np.array([1.0]), history, a.structure) is not None
