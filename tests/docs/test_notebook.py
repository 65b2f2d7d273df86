"""The tutorial notebook runs from top to bottom and shows what it says it shows (slow)."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from tests.helpers.doc_examples import DOCS

pytestmark = pytest.mark.slow

NOTEBOOK = DOCS / "notebooks" / "tutorial.ipynb"


def test_the_notebook_tunes_plots_compares_and_exports(tmp_path: Path) -> None:
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(
        notebook, timeout=600, kernel_name="python3", resources={"metadata": {"path": tmp_path}}
    ).execute()
    code = [cell for cell in notebook.cells if cell.cell_type == "code"]
    errors = [o for cell in code for o in cell.outputs if o.output_type == "error"]
    assert errors == []
    images = [
        o for cell in code for o in cell.outputs if "image/png" in o.get("data", {})
    ]  # the responses and the convergence
    assert len(images) == 2
    text = "".join(
        o.get("text", "") for cell in code for o in cell.outputs if o.output_type == "stream"
    )
    assert "auto vs bioa" in text and "preferred gains" in text and "ok" in text


def test_the_committed_notebook_carries_no_outputs() -> None:
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(notebook)
    assert all(not c.get("outputs") for c in notebook.cells if c.cell_type == "code")
