"""The ``pacing`` command, run in-process: output, files written, and one-line errors."""

import contextlib
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from interrupted import interrupted_after

from pacing.cli import main

REPO = Path(__file__).resolve().parent.parent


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
        (["optimize", "--intervals", "3"], "argument --intervals: 3 is outside [16, 20000]"),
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


# --------------------------------------------------------------------------------------------
# The error contract: exit 0 done, 1 not there, 2 bad input (one line), 130 interrupted


def one_error_line(err):
    """True if stderr is exactly one "pacing: error:" line."""
    return err.startswith("pacing: error: ") and err.count("\n") == 1


def test_cell_longer_than_the_csv_field_limit_is_bad_input(capsys, tmp_path):
    # csv's default field limit is 131,072 characters; a longer cell raised _csv.Error
    power = tmp_path / "long.csv"
    power.write_text("time_s,power_w\n0," + "1" * 140_000 + "\n")
    splits = tmp_path / "splits.csv"
    splits.write_text("distance_m,time_s\n250," + "1" * 140_000 + "\n")
    status, _, err = run(capsys, "simulate", "--power", str(power))
    assert status == 2 and one_error_line(err), err
    status, _, err = run(capsys, "report", "--splits", str(splits), "--out", str(tmp_path / "r"))
    assert status == 2 and one_error_line(err), err


def test_nested_list_in_set_is_bad_input(capsys):
    status, _, err = run(
        capsys, "simulate", "--set", "profile.power_w=[[1300],[1250],[1],[1],[1],[1]]"
    )
    assert status == 2 and one_error_line(err), err


def test_deeply_nested_toml_is_bad_input(capsys, tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text("a = " + "[" * 2000 + "]" * 2000 + "\n")  # tomllib recursed until it broke
    status, _, err = run(capsys, "simulate", "--problem", str(path))
    assert status == 2 and one_error_line(err), err
    assert "Traceback" not in err


def test_absurd_power_reaching_the_plot_is_bad_input(capsys, tmp_path):
    power = tmp_path / "huge.csv"
    power.write_text("time_s,power_w\n0,1e300\n300,1e300\n")
    status, _, err = run(
        capsys, "simulate", "--power", str(power), "--paper", "--plot", str(tmp_path / "huge.png")
    )
    assert status == 2 and one_error_line(err), err


def test_argument_errors_are_one_line_without_the_usage(capsys):
    for argv in (["track", "--bogus"], ["frob"], [], ["simulate", "--tau", "x"]):
        status, out, err = run(capsys, *argv)
        assert status == 2 and one_error_line(err) and out == "", (argv, err)
        assert "usage:" not in err and "--help" in err
    status, out, err = run(capsys, "track", "--help")
    assert status == 0 and out.startswith("usage: pacing track") and err == ""


def test_ctrl_c_in_a_command_is_interrupted_130(capsys, monkeypatch):
    from pacing.cli import simulate

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(simulate, "run", interrupted)
    status, _, err = run(capsys, "simulate")
    assert status == 130 and err == "pacing: interrupted\n"


def test_ctrl_c_while_the_libraries_load_is_interrupted_130(capsys, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def slow_import(name, *args, **kwargs):
        if name == "pacing.io.problems":
            raise KeyboardInterrupt  # as if Ctrl-C came while numpy or CasADi loaded
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", slow_import)
    status, _, err = run(capsys, "track")
    assert status == 130 and err == "pacing: interrupted\n"


def test_ctrl_c_while_the_parser_is_built_is_interrupted_130(capsys, monkeypatch):
    import pacing.cli

    def interrupted():
        raise KeyboardInterrupt

    monkeypatch.setattr(pacing.cli, "build_parser", interrupted)
    status, _, err = run(capsys, "track")
    assert status == 130 and err == "pacing: interrupted\n"


def assert_interrupted(status, err, where):
    assert status == 130, (where, status, err)
    assert err.endswith("\npacing: interrupted\n") or err == "pacing: interrupted\n", (where, err)
    assert err.count("pacing:") == 1, (where, err)  # not a warning nor a result line
    assert "Traceback" not in err and "internal error" not in err, (where, err)


# Measured on a 2-core machine, from the start of `optimize --intervals 1200` (6.4 s in all):
# our code runs from ~0.05 s, numpy and CasADi load until ~0.17 s, the mesh (knot_positions,
# where CasADi's bindings swallowed the KeyboardInterrupt: exit 0) is built from 0.21 to
# 0.45 s, the NLP until ~1.35 s, then IPOPT iterates until the end. The delays count from
# the interpreter's start-up (tests/interrupted.py), ~0.05 s in.
@pytest.mark.parametrize(
    ("delay_s", "where"), [(0.07, "imports"), (0.25, "mesh build"), (1.75, "IPOPT iterations")]
)
def test_a_real_ctrl_c_during_optimize_exits_130(delay_s, where):
    status, err = interrupted_after(delay_s, "optimize", "--intervals", "1200")
    assert_interrupted(status, err, where)


def test_a_real_ctrl_c_during_compare_exits_130():
    # compare default altitude takes ~1.5 s: its imports alone take ~0.2 s and its first
    # solve ~0.7 s, so at 0.6 s the command cannot have finished, however fast the machine.
    status, err = interrupted_after(0.6, "compare", "default", "altitude")
    assert_interrupted(status, err, "compare")


def test_a_ctrl_c_at_the_second_solve_of_compare_stops_it(capsys, monkeypatch):
    # Deterministic: a real SIGINT sent from inside the second solve (the other scenario's).
    from pacing.optimal.optimizer import PacingOptimizer

    real, calls = PacingOptimizer.solve, []

    def solve(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            signal.raise_signal(signal.SIGINT)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(PacingOptimizer, "solve", solve)
    status, out, err = run(capsys, "compare", "default", "altitude")
    assert status == 130 and err == "pacing: interrupted\n"
    assert len(calls) == 2 and "finish:" not in out


def test_an_interrupt_a_library_swallowed_still_exits_130(capsys, monkeypatch):
    import warnings

    from pacing.cli import track

    def swallowed(args):
        warnings.warn("a warning of the run", RuntimeWarning, stacklevel=1)
        with contextlib.suppress(KeyboardInterrupt):  # as CasADi's bindings do
            signal.raise_signal(signal.SIGINT)
        print("carried on")
        return 0

    monkeypatch.setattr(track, "run", swallowed)
    before = signal.getsignal(signal.SIGINT)
    status, _, err = run(capsys, "track")
    assert status == 130 and err == "pacing: interrupted\n"  # and no warning line
    assert signal.getsignal(signal.SIGINT) is before


def test_a_solve_error_after_an_interrupt_is_interrupted(capsys, monkeypatch):
    # CasADi turns a KeyboardInterrupt in a Function call into a RuntimeError.
    from pacing.cli import track

    def wrapped(args):
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:
            raise RuntimeError("Error in Function::call for 'pacing_warm'") from None
        return 0

    monkeypatch.setattr(track, "run", wrapped)
    status, _, err = run(capsys, "track")
    assert status == 130 and err == "pacing: interrupted\n"


def test_the_optimisers_interrupt_handler_chains_to_the_commands():
    # pacing.optimal.interruptible installs its own SIGINT handler around IPOPT: a Ctrl-C there is
    # recorded by the command too, and a RuntimeError CasADi made of it is an interrupt.
    from pacing.cli._boundary import record_interrupts
    from pacing.optimal.interruptible import run_solver as _run

    class Solver:
        def __call__(self, **args):
            try:
                signal.raise_signal(signal.SIGINT)
            except KeyboardInterrupt:
                raise RuntimeError("Error in Function::call for 'pacing_warm'") from None

        def stats(self):
            return {"return_status": "NonIpopt_Exception_Thrown"}

    before = signal.getsignal(signal.SIGINT)
    with (
        record_interrupts() as received,
        pytest.raises(KeyboardInterrupt, match="optimisation interrupted"),
    ):
        _run(Solver(), {})
    assert received == [signal.SIGINT]
    assert signal.getsignal(signal.SIGINT) is before


def test_a_ctrl_c_in_a_callback_python_cannot_raise_from_is_silent():
    # A real SIGINT landing in a weakref callback (as in an import's module lock, seen in a
    # CI run: "Exception ignored in: <function _get_module_lock.<locals>.cb ...>"): Python
    # cannot raise it and would print it with a traceback; the run still ends interrupted.
    code = (
        "import signal, sys, weakref\n"
        "from pacing.cli._boundary import record_interrupts\n"
        "class Lock: pass\n"
        "with record_interrupts() as received:\n"
        "    lock = Lock()\n"
        "    ref = weakref.ref(lock, lambda _: signal.raise_signal(signal.SIGINT))\n"
        "    del lock\n"
        "    weakref.ref(Lock(), lambda _: 1 / 0)  # any other error is still reported\n"
        "print(received == [signal.SIGINT], sys.unraisablehook is sys.__unraisablehook__)\n"
    )
    done = _python(code)
    assert done.stdout.strip() == "True True"
    assert "KeyboardInterrupt" not in done.stderr
    assert "ZeroDivisionError" in done.stderr


def test_importing_the_command_loads_no_heavy_library():
    # Ctrl-C during `import pacing.cli` would fall outside main's boundary: keep it light.
    code = (
        "import sys, pacing.cli\n"
        "heavy = {'numpy', 'casadi', 'matplotlib', 'fitdecode'} & set(sys.modules)\n"
        "print(sorted(heavy))\n"
    )
    done = _python(code)
    assert done.stdout.strip() == "[]"


def _env():
    return {**os.environ, "PYTHONPATH": str(REPO)}


def _python(code: str) -> subprocess.CompletedProcess:
    """``code`` run by a fresh interpreter on this checkout (its output as text)."""
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=_env(), check=True
    )


def test_broken_pipe_is_quiet(tmp_path):
    read_end, write_end = os.pipe()
    os.close(read_end)  # `pacing track | head -0`: nobody reads stdout
    try:
        done = subprocess.run(
            [sys.executable, "-m", "pacing", "track"],
            stdout=write_end,
            stderr=subprocess.PIPE,
            text=True,
            env=_env(),
            timeout=60,
        )
    finally:
        os.close(write_end)
    assert done.stderr == ""
    assert done.returncode == 141  # 128 + SIGPIPE, as a shell reports cat in `cat | head`


def test_broken_pipe_in_process_is_quiet(capsys, monkeypatch):
    class ClosedPipe:
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

        def flush(self):
            raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(sys, "stdout", ClosedPipe())
    status = main(["track"])
    assert status == 141 and capsys.readouterr().err == ""


def test_a_full_disk_on_stdout_is_no_bad_input(capsys, monkeypatch):
    import errno

    class FullDisk:
        def write(self, text):
            raise OSError(errno.ENOSPC, "No space left on device")

        def flush(self):
            pass

    monkeypatch.setattr(sys, "stdout", FullDisk())
    status = main(["track"])
    err = capsys.readouterr().err
    assert (
        status == 1 and err == "pacing: error: cannot write the output: No space left on device\n"
    )


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full (Linux)")
def test_stdout_onto_dev_full_says_so():
    with open("/dev/full", "w") as full:
        done = subprocess.run(
            [sys.executable, "-m", "pacing", "track"],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            env=_env(),
            timeout=60,
        )
    # track's output fits in the buffer: the failure comes with the flush, still inside main
    assert done.returncode == 1, done.stderr
    assert done.stderr == "pacing: error: cannot write the output: No space left on device\n"


def test_a_bug_is_one_internal_error_line(capsys, monkeypatch):
    from pacing.cli import track

    def buggy(args):
        raise ZeroDivisionError("division by zero\n  in a second line")

    monkeypatch.setattr(track, "run", buggy)
    monkeypatch.delenv("PACING_TRACEBACK", raising=False)
    status, _, err = run(capsys, "track")
    assert status == 1
    assert err == (
        "pacing: internal error: ZeroDivisionError: division by zero in a second line "
        "(run with PACING_TRACEBACK=1 for details)\n"
    )
    monkeypatch.setenv("PACING_TRACEBACK", "1")
    status, _, err = run(capsys, "track")
    assert status == 1 and "Traceback" in err and "buggy" in err
    assert err.splitlines()[-1].startswith("pacing: internal error: ZeroDivisionError")


def test_error_messages_are_folded_to_one_line(capsys, monkeypatch):
    from pacing.cli import track

    def multi_line(args):
        raise ValueError("first line\nsecond line")

    monkeypatch.setattr(track, "run", multi_line)
    status, _, err = run(capsys, "track")
    assert status == 2 and err == "pacing: error: first line second line\n"


def test_warnings_come_after_the_output_and_not_with_bad_input(capsys, monkeypatch):
    import warnings

    from pacing.cli import track

    def warns(args):
        warnings.warn("first\nwarning", RuntimeWarning, stacklevel=1)
        warnings.warn("first\nwarning", RuntimeWarning, stacklevel=1)
        if args.velodrome:
            raise ValueError("refused")
        print("done")
        return 0

    monkeypatch.setattr(track, "run", warns)
    status, out, err = run(capsys, "track")
    assert status == 0 and out == "done\n" and err == "pacing: warning: first warning\n"
    status, out, err = run(capsys, "track", "--velodrome", "milton")
    assert status == 2 and err == "pacing: error: refused\n"


def test_unfinished_ride_exits_1_in_every_command(capsys, tmp_path):
    from pacing.io.power import read_power_file
    from pacing.io.problems import load_problem
    from pacing.ride import reached_text
    from pacing.simulation import simulate

    path = tmp_path / "short.csv"
    path.write_text("time_s,power_w\n0,900\n20,600\n40,600\n")
    with pytest.warns(RuntimeWarning, match="power profile ends at 40.0 s"):
        reached = simulate(load_problem("default"), read_power_file(path)).distance_reached_m
    # 40 s from rest at 600-900 W: between 7.5 and 17 m/s on average
    assert 300.0 < reached < 680.0
    expected = f"pacing: error: the ride ends after {reached_text(reached, 4000.0)}"
    for argv in (
        ["simulate", "--power", str(path)],
        ["sensitivity", "--power", str(path)],
        ["report", "--power", str(path), "--out", str(tmp_path / "r")],
    ):
        status, _, err = run(capsys, *argv)
        assert status == 1, (argv, err)
        assert err.splitlines()[-1].startswith(expected), (argv, err)


def test_sensitivity_of_an_unfinished_file_simulates_it_once(capsys, tmp_path, monkeypatch):
    import pacing.sensitivity

    calls = []
    real = pacing.sensitivity.simulate

    def counted(*args, **kwargs):
        calls.append(kwargs.get("dt"))
        return real(*args, **kwargs)

    monkeypatch.setattr(pacing.sensitivity, "simulate", counted)
    path = tmp_path / "short.csv"
    path.write_text("time_s,power_w\n0,900\n20,600\n40,600\n")
    status, out, err = run(capsys, "sensitivity", "--power", str(path))
    assert status == 1 and out == "" and len(calls) == 1, (calls, err)
    assert err.splitlines()[-1].startswith("pacing: error: the ride ends after ")
    assert " m of 4,000 m " in err.splitlines()[-1]
    assert err.splitlines()[-1].endswith(
        "(no finish time to differentiate; --continue-generic rides on)"
    )


def test_unfinished_ride_is_one_line_and_no_traceback(capsys, monkeypatch):
    from pacing.cli import track
    from pacing.ride import UnfinishedRide

    def unfinished(args):
        raise UnfinishedRide(3999.96, 4000.0, "why")

    monkeypatch.setattr(track, "run", unfinished)
    monkeypatch.setenv("PACING_TRACEBACK", "1")  # an outcome, not an error of the program
    status, out, err = run(capsys, "track")
    assert (status, out) == (1, "")
    assert err == "pacing: error: the ride ends after 3,999.96 m of 4,000 m (why)\n"


# --------------------------------------------------------------------------------------------
# Output paths


def test_plot_writes_exactly_the_path_given(capsys, tmp_path):
    plot = tmp_path / "lap.pdf"
    status, out, err = run(capsys, "track", "--plot", str(plot))
    assert status == 0, err
    assert plot.read_bytes()[:5] == b"%PDF-" and f"wrote {plot}" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lap.pdf"]


@pytest.mark.parametrize("name", ["lap", "lap.txt", "lap.toml"])
def test_plot_without_an_image_suffix_is_refused(capsys, tmp_path, name):
    status, out, err = run(capsys, "track", "--plot", str(tmp_path / name))
    assert status == 2 and one_error_line(err) and out == ""
    assert "--plot" in err and ".png" in err and ".pdf" in err and ".svg" in err
    assert list(tmp_path.iterdir()) == []


def test_output_onto_an_input_is_refused_before_any_work(capsys, tmp_path, monkeypatch):
    import pacing.simulation

    def no_work(*args, **kwargs):
        raise AssertionError("ran the simulation before checking the output paths")

    monkeypatch.setattr(pacing.simulation, "simulate", no_work)
    power = tmp_path / "ride.csv"
    power.write_text("time_s,power_w\n0,900\n20,600\n300,600\n")
    problem = tmp_path / "mine.toml"
    problem.write_text("[rider]\n")
    cases = [
        (["simulate", "--power", str(power), "--csv", str(power)], "--csv"),
        # the same file by another spelling of its path
        (
            ["simulate", "--power", str(power), "--json", str(tmp_path / "x" / ".." / "ride.csv")],
            "--json",
        ),
        (["optimize", "--problem", str(problem), "--json", str(problem)], "--json"),
        (["simulate", "--json", str(tmp_path / "a"), "--csv", str(tmp_path / "a")], "both write"),
        (["simulate", "--json", str(tmp_path / "missing" / "a.json")], "no directory"),
        (["simulate", "--json", str(tmp_path)], "is a directory"),
    ]
    (tmp_path / "x").mkdir()
    for argv, message in cases:
        status, _, err = run(capsys, *argv)
        assert status == 2 and one_error_line(err) and message in err, (argv, err)
    assert power.read_text().startswith("time_s,power_w\n0,900")
    assert problem.read_text() == "[rider]\n"


def test_report_directory_holding_an_input_is_refused(capsys, tmp_path):
    splits = tmp_path / "lap_schedule.csv"
    splits.write_text("distance_m,time_s\n250,21.9\n4000,253.1\n")
    status, _, err = run(capsys, "report", "--splits", str(splits), "--out", str(tmp_path))
    assert status == 2 and one_error_line(err) and "--out" in err and "--splits" in err
    assert splits.read_text().startswith("distance_m,time_s\n250,21.9")


def _no_work(*args, **kwargs):
    raise AssertionError("did the work before checking the paths")


def test_output_onto_a_built_in_problem_is_refused(capsys, tmp_path, monkeypatch):
    # `--problem altitude --json <package>/problems/altitude.toml` overwrote the built-in file.
    import shutil

    import pacing.io.problems
    import pacing.optimal.optimizer

    builtin = tmp_path / "problems"  # a copy, so the package's own files are never at risk
    shutil.copytree(REPO / "problems", builtin)
    monkeypatch.setattr(
        pacing.io.problems, "_builtin_dir", lambda kind="": builtin / kind if kind else builtin
    )
    monkeypatch.setattr(pacing.optimal.optimizer.PacingOptimizer, "solve", _no_work)
    altitude, default = (builtin / "altitude.toml").read_text(), (builtin / "default.toml")
    cases = [
        (
            ["optimize", "--problem", "altitude", "--json", str(builtin / "altitude.toml")],
            "altitude",
        ),
        (["optimize", "--csv", str(default)], "the default problem"),
        (
            [
                "track",
                "--velodrome",
                "milton",
                "--plot",
                str(builtin / "velodromes" / "milton.toml"),
            ],
            "milton",
        ),
    ]
    for argv, named in cases:
        status, _, err = run(capsys, *argv)
        assert status == 2 and one_error_line(err) and "refusing to overwrite" in err, err
        assert named in err
    assert (builtin / "altitude.toml").read_text() == altitude
    assert default.read_text() == (REPO / "problems" / "default.toml").read_text()


def test_report_out_empty_is_refused_not_the_current_directory(capsys, tmp_path, monkeypatch):
    import pacing.analysis

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(pacing.analysis, "analyse", _no_work)
    Path("lap_schedule.csv").write_text("distance_m,time_s\n250,21.9\n4000,253.1\n")
    status, _, err = run(capsys, "report", "--splits", "lap_schedule.csv", "--out", "")
    assert status == 2 and one_error_line(err) and "--out ''" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lap_schedule.csv"]


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["simulate", "--power", ""], "--power"),
        (["simulate", "--problem", ""], "--problem"),
        (["track", "--velodrome", ""], "--velodrome"),
        (["simulate", "--json", ""], "--json"),
        (["compare", ""], "BASE"),
        (["compare", "default", ""], "OTHER"),
    ],
)
def test_a_path_given_as_an_empty_string_is_bad_input(capsys, monkeypatch, argv, flag):
    import pacing.comparison
    import pacing.simulation

    monkeypatch.setattr(pacing.simulation, "simulate", _no_work)
    monkeypatch.setattr(pacing.comparison, "compare", _no_work)
    status, out, err = run(capsys, *argv)
    assert status == 2 and one_error_line(err) and out == "", err
    assert f"{flag} '': an empty string names no file" in err


# --------------------------------------------------------------------------------------------
# Numeric options: the message names the option the user typed, its value and the range


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["simulate", "--tau-s", "-5"], "argument --tau-s: -5 s: must be finite and > 0 s"),
        (["simulate", "--tau-s", "nan"], "argument --tau-s: nan s: must be finite and > 0 s"),
        (["simulate", "--tau-s", "inf"], "argument --tau-s: inf s: must be finite and > 0 s"),
        (["simulate", "--max-power", "nan"], "argument --max-power: nan W: must be > 0 W"),
        (["report", "--out", "r", "--max-power", "0"], "argument --max-power: 0 W: must be > 0"),
        (["sensitivity", "--max-sustained-power", "-1"], "--max-sustained-power: -1 W: must be"),
        (["optimize", "--intervals", "8"], "argument --intervals: 8 is outside [16, 20000]"),
        (["optimize", "--intervals", "1e3"], "argument --intervals: '1e3' is not a whole number"),
        (["optimize", "--degree", "10"], "argument --degree: 10 is outside [1, 9]"),
        (["optimize", "--block-laps", "-1"], "argument --block-laps: -1 is outside [0, 10000]"),
        (["cache", "build", "--block-laps", "x"], "argument --block-laps: 'x' is not a whole"),
        (["optimize", "--max-iterations", "-1"], "argument --max-iterations: -1 is outside [1, "),
    ],
)
def test_numeric_options_are_checked_by_the_command(capsys, argv, message):
    status, out, err = run(capsys, *argv)
    assert status == 2 and one_error_line(err) and out == "", err
    assert message in err
    for core_name in ("tau_s", "max_power_w", "collocation.", "ipopt."):
        assert core_name not in err


def test_numeric_option_ranges_are_the_cores():
    from pacing.cli import optimize
    from pacing.optimal.collocation import Collocation
    from pacing.optimal.optimizer import IpoptSettings

    for name, (low, high), make in (
        ("intervals", optimize.INTERVALS, lambda n: Collocation(intervals=n)),
        ("degree", optimize.DEGREES, lambda n: Collocation(degree=n)),
        ("max_iterations", optimize.ITERATIONS, lambda n: IpoptSettings(max_iterations=n)),
    ):
        make(low), make(high)
        for outside in (low - 1, high + 1):
            with pytest.raises(ValueError, match=name):
                make(outside)


def test_infinite_power_bound_turns_it_off(capsys, tmp_path):
    path = tmp_path / "sprint.csv"
    path.write_text("secs,watts\n" + "".join(f"{t},{5000 if t == 3 else 400}\n" for t in range(9)))
    status, _, err = run(capsys, "simulate", "--power", str(path), "--max-power", "inf")
    assert status == 1 and "the ride ends after" in err  # read, not refused; then too short


# --------------------------------------------------------------------------------------------
# track applies --problem and --set; simulate's --dt has a floor


def test_track_applies_set_to_the_velodrome_given(capsys):
    status, out, err = run(
        capsys, "track", "--velodrome", "milton", "--set", "velodrome.bend_radius_m=25"
    )
    assert status == 0, err
    assert "Velodrome milton" in out and "bend radius 25 m" in out


def test_track_shows_the_problems_velodrome(capsys, tmp_path):
    problem = tmp_path / "sqy.toml"
    default = (REPO / "problems" / "default.toml").read_text()
    problem.write_text(default.replace('preset = "generic-250"', 'preset = "saint-quentin"'))
    status, out, _ = run(capsys, "track", "--problem", str(problem))
    assert status == 0 and "Velodrome saint-quentin" in out and "bend radius 22.5 m" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--velodrome", "milton", "--problem", "default"], "give one of them"),
        (["--set", "rider.mass_kg=70"], "only velodrome.* keys"),
        (["--velodrome", "milton", "--set", "velodrome.bend_radius_m=-3"], "bend_radius_m"),
        (["--velodrome", "milton", "--set", "velodrome.preset=berlin"], "once"),
    ],
)
def test_track_refuses_what_it_cannot_apply(capsys, argv, message):
    status, _, err = run(capsys, "track", *argv)
    assert status == 2 and one_error_line(err) and message in err, err


@pytest.mark.parametrize("dt", ["1e-5", "0.0009", "2", "nan", "inf", "-0.05"])
def test_simulate_dt_outside_its_range_is_refused(capsys, monkeypatch, dt):
    import pacing.simulation

    def no_work(*args, **kwargs):
        raise AssertionError("simulated with a step below the floor")

    monkeypatch.setattr(pacing.simulation, "simulate", no_work)
    status, _, err = run(capsys, "simulate", "--dt", dt)
    assert status == 2 and one_error_line(err), err
    assert f"--dt: {dt} s is outside [0.001, 1] s" in err


# --------------------------------------------------------------------------------------------
# Project basics


def test_python_dash_m_pacing(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "pacing", "--version"],
        capture_output=True,
        text=True,
        env=_env(),
        check=False,
    )
    assert done.returncode == 0 and done.stdout.startswith("pacing ")
    done = subprocess.run(
        [sys.executable, "-m", "pacing", "track", "--bogus"],
        capture_output=True,
        text=True,
        env=_env(),
        check=False,
    )
    assert done.returncode == 2 and one_error_line(done.stderr)


def test_compare_prints_problem_file_keys_and_plain_numbers(capsys):
    from pacing.cli.compare import _print_changes
    from pacing.comparison import problem_changes
    from pacing.io.problems import load_problem

    changes = problem_changes(load_problem("default"), load_problem("altitude"))
    numbers = [c for c in changes if c[0] != "environment.aerobic_altitude_model"]
    assert all(type(a) is float and type(b) is float for _, a, b in numbers)
    _print_changes(changes)
    lines = capsys.readouterr().out.splitlines()
    # default.toml and altitude.toml spell the key and its values so
    assert lines[0] == "  environment.altitude_m: 35.0 -> 1887.0"
    assert lines[1] == '  environment.aerobic_altitude_model: "none" -> "bassett-acclimatised"'
    # the standard atmosphere at 35 m and 1,887 m: 101325 (1 - 0.0065 H / 288.15)^5.255877
    # with H = 6356766 h / (6356766 + h): 100,905.2 and 80,622.5 Pa (eq. 14 gave 99,481.4
    # and 75,554.1 Pa)
    assert (
        lines[2] == "  so the air pressure used: 100905 -> 80622.5 Pa (environment.pressure_model)"
    )
    assert lines[3].startswith("  so the CP at the venue: 460 -> 425.")
    assert not any("np." in line or "air_pressure_pa" in line for line in lines)


@pytest.mark.parametrize(
    ("diff_s", "shown"),
    [
        (-0.0000004, "0.000 s (the same to the millisecond)"),  # was "-0.000 s (faster, -0.00 %)"
        (0.0004, "0.000 s (the same to the millisecond)"),
        (-2.5, "-2.500 s (faster, -1.00 %)"),  # 2.5 s of 250 s
        (0.0006, "+0.001 s (slower, 0.00 %)"),  # 0.00024 %
    ],
)
def test_compare_finish_difference_that_rounds_to_zero_has_no_direction(capsys, diff_s, shown):
    from types import SimpleNamespace

    from pacing.cli.compare import _print_finish

    side = SimpleNamespace(finish_time_s=250.0)
    _print_finish(SimpleNamespace(finish_difference_s=diff_s, base=side, other=side))
    assert capsys.readouterr().out.rstrip("\n").endswith(f": {shown}")


def test_a_fit_file_named_csv_says_to_rename_it(capsys, tmp_path):
    import shutil

    fitas = tmp_path / "fitas.csv"
    shutil.copy(REPO / "tests" / "data" / "fit" / "indoor-trainer-power.fit", fitas)
    status, out, err = run(capsys, "simulate", "--power", str(fitas))
    assert status == 2 and one_error_line(err) and out == "", err
    assert err.rstrip().endswith(
        "it looks like a FIT file: give it a .fit suffix (or call read_fit)"
    )


def test_project_files():
    assert "MIT License" in (REPO / "LICENSE").read_text()
    citation = (REPO / "CITATION.cff").read_text()
    assert "cff-version: 1.2.0" in citation and "doi: 10.1177/1754337111433242" in citation
    assert "type: software" in citation and "preferred-citation:" in citation
    assert (REPO / "pacing" / "py.typed").exists()
    assert '"py.typed"' in (REPO / "pyproject.toml").read_text()


def test_power_bounds_are_options_of_the_command(capsys, tmp_path):
    # 4,200 W for 2 s: above the 4,000 W peak bound, within the 3,000 W mean over 10 s
    path = tmp_path / "sprint.csv"
    rows = "".join(f"{t},{4200 if t in (3, 4) else 400}\n" for t in range(300))
    path.write_text("secs,watts\n" + rows)
    status, out, err = run(capsys, "simulate", "--power", str(path))
    assert status == 2 and out == "" and err.count("\n") == 1
    assert "4200 W at t = 3 s (line 5) is above the 4000 W bound" in err and "--max-power" in err
    status, out, err = run(capsys, "simulate", "--power", str(path), "--max-power", "4500")
    assert status == 0, err
    assert "finish" in out
    status, _, err = run(
        capsys,
        "simulate",
        "--power",
        str(path),
        "--max-power",
        "4500",
        "--max-sustained-power",
        "300",
    )
    assert status == 2 and "above the 300 W sustained bound" in err


def test_a_swallowed_interrupt_writes_no_files(capsys, tmp_path, monkeypatch):
    # CasADi's bindings can swallow the KeyboardInterrupt of a Ctrl-C (during the mesh build,
    # say); the command then returns normally, but must neither write its files nor exit 0.
    import contextlib
    import os
    import signal

    import pacing.simulation

    real = pacing.simulation.simulate

    def swallowed(*args, **kwargs):
        with contextlib.suppress(KeyboardInterrupt):  # what a swallowing library does
            os.kill(os.getpid(), signal.SIGINT)
        return real(*args, **kwargs)

    monkeypatch.setattr(pacing.simulation, "simulate", swallowed)
    out_json = tmp_path / "ride.json"
    status, _, err = run(capsys, "simulate", "--json", str(out_json))
    assert status == 130 and err == "pacing: interrupted\n"
    assert not out_json.exists()


def test_track_takes_source_notes_as_a_problem_file_does(capsys):
    status, out, err = run(
        capsys,
        "track",
        "--velodrome",
        "milton",
        "--set",
        "velodrome.bend_radius_m=30",
        "--set",
        "velodrome.bend_radius_m_source=measured by us",
    )
    assert status == 0, err
    assert "bend radius 30 m" in out
    status, _, err = run(
        capsys, "track", "--velodrome", "milton", "--set", "velodrome.foo_source=x"
    )
    assert status == 2 and "unknown key 'velodrome.foo_source'" in err and err.count("\n") == 1


def test_the_air_line_says_where_the_pressure_comes_from(capsys, tmp_path):
    from pacing.cli._common import print_problem_header
    from pacing.io.problems import load_problem

    # altitude.toml: 1,887 m, 18 degC, 30 % RH. By hand (eq. 12-13, s h = 0.0048761):
    # standard atmosphere 80622.5 Pa -> 80622.5/291.15 * 0.0034772 = 0.96287 kg/m^3;
    # eq. 14, 10^(5 - 1887/15500) = 75554.1 Pa -> 0.90234 kg/m^3; measured 101300 Pa -> 1.20982.
    print_problem_header(load_problem("altitude"))
    out = capsys.readouterr().out
    assert "  air 0.9629 kg/m^3 (18 degC, 30 % RH, 806.2 hPa from 1,887 m by the standard " in out
    # the paper's procedure rides the paper's air, and says so, also in the JSON
    path = tmp_path / "ride.json"
    status, out, err = run(
        capsys, "simulate", "--problem", "altitude", "--paper", "--json", str(path)
    )
    assert status == 0 and err == ""
    assert "(18 degC, 30 % RH, 755.5 hPa from 1,887 m by eq. 14 of Lukes et al. 2012)" in out
    assert "air density 0.9023 kg/m^3" in out
    doc = json.loads(path.read_text())
    assert doc["air_pressure_source"] == "lukes-2012-eq14"
    assert doc["air_pressure_pa"] == pytest.approx(75554.1, abs=0.1)
    # a measured pressure wins, in the paper's procedure too
    status, out, err = run(
        capsys, "simulate", "--problem", "altitude", "--paper", "--set",
        "environment.pressure_pa=101300", "--json", str(path),
    )  # fmt: skip
    assert status == 0 and err == ""
    assert "air density 1.2098 kg/m^3 (18 degC, 30 % RH, measured 1,013.0 hPa)" in out
    assert json.loads(path.read_text())["air_pressure_source"] == "measured"


def test_printing_a_teams_pull_off_loads_no_plotting_library():
    # the terminal's pull-off line once came from the report, which loads matplotlib (1.2 s)
    code = (
        "import sys, types\n"
        "from pacing.cli.team import _pull_off_line\n"
        "rider = types.SimpleNamespace(finishes=True, pulled_off_at_m=None)\n"
        "print(_pull_off_line(types.SimpleNamespace(riders=[rider] * 4)))\n"
        "print(sorted({'matplotlib', 'pacing.report'} & set(sys.modules)))\n"
    )
    done = _python(code)
    assert done.stdout.splitlines() == ["Nobody pulls off: all 4 riders finish.", "[]"]
