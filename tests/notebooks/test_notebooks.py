"""The notebooks run top to bottom (fast mode), are committed without outputs and define nothing;
run headless, their progress reaches the terminal."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).resolve().parents[2] / "notebooks"


@pytest.mark.parametrize("name", ["01_reproduce_paper.ipynb", "02_lifetime.ipynb"])
def test_notebook_runs(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture
) -> None:
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(not c.outputs and c.execution_count is None for c in code), "commit without outputs"
    assert not any(
        line.lstrip().startswith(("def ", "class ")) for c in code for line in c.source.splitlines()
    ), "notebooks import the library and define nothing"
    monkeypatch.setenv("WSNSIM_NOTEBOOK_FAST", "1")
    monkeypatch.setenv("WSNSIM_RUNS", str(tmp_path))
    monkeypatch.setenv("WSNSIM_PROGRESS_S", "0.5")  # progress lines even in the short fast runs
    NotebookClient(nb, timeout=300, resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()
    errors = [o for c in code for o in c.outputs if o.output_type == "error"]
    assert not errors
    assert any(
        o.output_type == "display_data" and "image/png" in o.data for c in code for o in c.outputs
    )
    if name == "02_lifetime.ipynb":  # headless, progress reaches the terminal (the kernel's stderr)
        assert "wsnsim: sleep power sweep: " in capfd.readouterr().err
