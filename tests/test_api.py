"""The package's own vocabulary: ``import pacing`` is light and every exported name works."""

import subprocess
import sys
from pathlib import Path

import pytest

import pacing

DATA = Path(__file__).resolve().parent / "data"


def test_import_pacing_loads_nothing_heavy():
    # the exports load on first use, so the command line starts without CasADi or numpy
    code = (
        "import sys, pacing; "
        "print(sorted(m for m in ('casadi', 'numpy', 'matplotlib') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_all_lists_every_export():
    assert set(pacing.__all__) == {"__version__", *pacing._EXPORTS}


@pytest.mark.parametrize("name", pacing.__all__)
def test_every_export_resolves(name):
    assert getattr(pacing, name) is not None
    assert name in dir(pacing)


def test_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'simulat'"):
        pacing.simulat  # noqa: B018


def test_verbs_are_functions_even_after_their_modules_load():
    import pacing.comparison
    import pacing.optimization
    import pacing.simulation

    assert callable(pacing.simulate) and callable(pacing.optimize) and callable(pacing.compare)
    assert pacing.optimize is pacing.optimization.optimize


def test_simulate_reads_a_power_file_by_its_path():
    problem = pacing.load_problem("default")
    path = DATA / "golden_cheetah.csv"
    by_path = pacing.simulate(problem, path, continue_with_generic=True)
    by_profile = pacing.simulate(problem, pacing.read_power_file(path), continue_with_generic=True)
    assert by_path.finished and by_path.finish_time_s == by_profile.finish_time_s
    assert by_path.power_source == by_profile.power_source


def test_core_simulate_refuses_a_path():
    from pacing.simulation import simulate

    with pytest.raises(TypeError, match="read_power_file"):
        simulate(pacing.load_problem("default"), str(DATA / "golden_cheetah.csv"))


def test_both_kinds_of_ride_carry_the_common_series():
    from pacing.ride import SERIES_NAMES

    problem = pacing.load_problem("default", ["event.distance_m=1000"])
    plan = pacing.optimize(problem, pacing.Collocation(intervals=60))
    ride = pacing.simulate(problem)
    for result in (plan, ride):
        assert isinstance(result, pacing.Ride)
        assert set(SERIES_NAMES) <= set(result.series)
    pytest.importorskip("pandas", reason="pandas is an optional extra (pacing[pandas])")
    for result in (plan, ride):
        frame = result.to_dataframe()
        assert (
            set(SERIES_NAMES) <= set(frame.columns) and len(frame) == result.series["time_s"].size
        )
