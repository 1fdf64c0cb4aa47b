"""The ``pacing`` command, run in-process: output, files written, and one-line errors."""

import json

import pytest

from pacing.cli import main


def run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_track_prints_regions_and_plots(capsys, tmp_path):
    status, out, err = run(
        capsys, "track", "--velodrome", "saint-quentin", "--plot", str(tmp_path / "t.png")
    )
    assert status == 0 and err == ""
    assert "bend radius 22.5 m" in out and "back straight" in out
    assert (tmp_path / "t.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_optimize_default_writes_json(capsys, tmp_path):
    out_json = tmp_path / "o.json"
    status, out, err = run(capsys, "optimize", "--json", str(out_json))
    assert status == 0, err
    assert "finish 4:" in out and "Solve_Succeeded" in out
    doc = json.loads(out_json.read_text())
    assert doc["finish_time_s"] == pytest.approx(doc["splits"][-1]["time_s"])
    assert [s["distance_m"] for s in doc["splits"]] == [250.0 * k for k in range(1, 17)]
    series = doc["series"]
    keys = (
        "distance_m",
        "time_s",
        "power_w",
        "speed_com_mps",
        "speed_wheel_mps",
        "lean_deg",
        "w_prime_balance_j",
    )
    assert all(k in series for k in keys)
    assert len({len(series[k]) for k in keys}) == 1
    assert doc["solver"]["status"] == "Solve_Succeeded"
    assert doc["solver"]["iterations"] > 0 and doc["solver"]["wall_s"] > 0


def test_optimize_what_if(capsys, tmp_path):
    base = tmp_path / "a.json"
    other = tmp_path / "b.json"
    assert run(capsys, "optimize", "--json", str(base))[0] == 0
    assert run(capsys, "optimize", "--set", "rider.cda_m2=0.18", "--json", str(other))[0] == 0
    t0 = json.loads(base.read_text())["finish_time_s"]
    t1 = json.loads(other.read_text())["finish_time_s"]
    assert 2.0 < t0 - t1 < 6.0  # 0.01 m^2 of CdA is worth seconds over 4 km


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["optimize", "--set", "rider.cda=0.2"], "unknown key 'rider.cda'"),
        (["optimize", "--problem", "nowhere.toml"], "nowhere.toml: no such file"),
        (["optimize", "--intervals", "3"], "collocation.intervals must be in"),
        (["track", "--velodrome", "atlantis"], "no built-in velodrome named 'atlantis'"),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys, argv, message):
    status, _, err = run(capsys, *argv)
    assert status == 2
    assert message in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_failed_solve_exits_1(capsys, tmp_path):
    out_json = tmp_path / "fail.json"
    status, _, err = run(capsys, "optimize", "--max-iterations", "3", "--json", str(out_json))
    assert status == 1
    assert "optimisation failed" in err and "Maximum_Iterations_Exceeded" in err
    assert err.count("pacing: error:") == 1
    assert json.loads(out_json.read_text())["solver"]["success"] is False
