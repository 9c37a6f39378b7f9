"""Every notebook in notebooks/ is stored without outputs and runs from top to bottom.

Each is executed with nbclient in a fresh kernel, from the notebooks folder (as a user who
opens it in Jupyter would), with the parameter values it is stored with; a notebook that
fails shows the cell and the error. The notebooks keep their stored sizes under two minutes
on two cores (the heavier ones take their size from a cell tagged ``parameters``).
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
PATHS = sorted(NOTEBOOKS.glob("*.ipynb"))
#: Wall-time budget of one notebook (s): the issue's two minutes, on two cores.
BUDGET_S = 120.0


def test_there_are_notebooks():
    names = {p.name for p in PATHS}
    assert names >= {
        "01_quickstart.ipynb", "02_hazard_map.ipynb", "03_accuracy_vs_cost.ipynb",
        "04_landlab_coupling.ipynb",
    }  # fmt: skip


@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_stored_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            assert cell.outputs == [], f"{path.name} cell {i} has stored outputs"
            assert cell.execution_count is None, f"{path.name} cell {i} has an execution count"
    tagged = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) <= 1, f"{path.name}: at most one cell tagged 'parameters'"


@pytest.mark.timeout(BUDGET_S + 60)
@pytest.mark.parametrize("path", PATHS, ids=[p.stem for p in PATHS])
def test_runs(path, monkeypatch):
    # the kernel inherits the environment: pictures are made off-screen, without a display
    monkeypatch.delenv("DISPLAY", raising=False)
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        timeout=int(BUDGET_S),
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOKS)}},
    )
    t0 = time.perf_counter()
    client.execute()
    wall = time.perf_counter() - t0
    errors = [
        (i, out)
        for i, cell in enumerate(nb.cells)
        for out in cell.get("outputs", [])
        if out.get("output_type") == "error"
    ]
    assert not errors, errors
    # a notebook that shows nothing has failed in spirit: the plots are its point
    images = sum(
        "image/png" in out.get("data", {}) for cell in nb.cells for out in cell.get("outputs", [])
    )
    assert images >= 2, f"{path.name} drew {images} figures"
    assert wall < BUDGET_S, f"{path.name} took {wall:.0f} s (budget {BUDGET_S:.0f} s)"


def test_notebooks_point_at_the_user_commands_not_at_benchmark_scripts():
    # a reader of a notebook has the installed `lavahazard` command, not always the clone's
    # benchmarks/ folder: `lavahazard bench accuracy` writes what notebook 03 plots
    for path in sorted(NOTEBOOKS.glob("*.ipynb")):
        text = path.read_text()
        assert "benchmarks/" not in text, f"{path.name} points at a benchmarks/ script"
    assert (
        "lavahazard bench accuracy --out docs"
        in (NOTEBOOKS / "03_accuracy_vs_cost.ipynb").read_text()
    )
