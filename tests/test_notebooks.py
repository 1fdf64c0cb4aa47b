"""The worked examples in notebooks/ run top to bottom, quickly and cleanly.

Each notebook is executed in a fresh kernel in a temporary directory. A cell that raises
fails the test, and so does anything written to stderr that looks like a warning or an
error: the notebooks handle the warnings they expect. Their stored outputs must be empty
(the repository keeps them stripped).
"""

import importlib.util
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
TIMEOUT_S = 240
"""Per-cell limit [s]; each notebook should take well under its budget in all."""
BUDGET_S = 30.0
"""Whole-notebook limit [s], kernel start included."""
BUDGETS_S = {"06_team_pursuit.ipynb": 240.0}
"""Notebooks with a limit of their own [s]: the team pursuit's searches 17 plans of a
four-rider NLP, compiled on its first use (about 30 s, once) or expanded for the VM (15 s)."""
NEEDS = {"03_equipment_sensitivity.ipynb": "pacing.sensitivity"}
"""Modules a notebook needs beyond the core package."""


def _notebooks():
    return sorted(NOTEBOOKS.glob("*.ipynb"))


def test_there_are_notebooks():
    names = [p.name for p in _notebooks()]
    assert {"01_paper_findings.ipynb", "02_optimal_pacing.ipynb"} <= set(names)


@pytest.mark.parametrize("path", _notebooks(), ids=lambda p: p.stem)
def test_outputs_are_stripped(path):
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, path.name


@pytest.mark.parametrize("path", _notebooks(), ids=lambda p: p.stem)
def test_notebook_runs(path, tmp_path, monkeypatch):
    # The kernel runs in tmp_path; notebooks that read the repository's test data find it here.
    monkeypatch.setenv("PACING_TEST_DATA", str(Path(__file__).resolve().parent / "data"))
    needed = NEEDS.get(path.name)
    if needed and importlib.util.find_spec(needed) is None:
        pytest.skip(f"{path.name} needs {needed}, which is not importable yet")
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        timeout=TIMEOUT_S,
        kernel_name="python3",
        resources={"metadata": {"path": str(tmp_path)}},
    )
    started = time.perf_counter()
    client.execute()  # raises CellExecutionError naming the cell on any error
    elapsed = time.perf_counter() - started
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        for output in cell.outputs:
            if output.output_type == "error":
                pytest.fail(f"{path.name} cell {index}: {output.ename}: {output.evalue}")
            if output.output_type == "stream" and output.name == "stderr":
                text = output.text
                if "Warning" in text or "Error" in text:
                    pytest.fail(f"{path.name} cell {index} wrote to stderr: {text.strip()}")
    budget = BUDGETS_S.get(path.name, BUDGET_S)
    assert elapsed < budget, f"{path.name} took {elapsed:.1f} s (budget {budget:g} s)"
