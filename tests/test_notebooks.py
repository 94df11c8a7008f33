"""The notebooks run end to end from a clean kernel (at small size).

Each notebook reads ``IBMDEM_NOTEBOOK_SMALL=1`` and shrinks its grids,
sweeps and iteration counts; everything else (imports, figures, fits) runs
as a user would run it. Executed with nbclient in a fresh ``python3``
kernel; a cell that raises fails the test.
"""

import pathlib

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOKS = pathlib.Path(__file__).resolve().parents[1] / "notebooks"


@pytest.mark.slow  # minutes: two fits and a resolved restitution curve
@pytest.mark.parametrize("name", ["fit_restitution.ipynb"])
def test_notebook_executes(name, tmp_path, monkeypatch):
    monkeypatch.setenv("IBMDEM_NOTEBOOK_SMALL", "1")
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=900, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()
    errors = [
        o
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
        if o.get("output_type") == "error"
    ]
    assert not errors
    images = [
        o
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
        if "image/png" in o.get("data", {})
    ]
    assert len(images) >= 3  # restitution curve, fitted trajectories, loss history
