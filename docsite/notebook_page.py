"""The tutorial notebook as a page: its Markdown cells as they are, its code cells as Python."""

from __future__ import annotations

import json
from pathlib import Path


def notebook_markdown(path: Path, download: str) -> str:
    """Markdown of a notebook's cells, with a link to download it (``download``, relative)."""
    notebook = json.loads(path.read_text(encoding="utf-8"))
    parts = []
    for cell in notebook["cells"]:
        source = "".join(cell["source"]).rstrip()
        if not source:
            continue
        if cell["cell_type"] == "markdown":
            parts.append(source)
        elif cell["cell_type"] == "code":
            parts.append(f"```python\n{source}\n```")
    first, *rest = parts
    note = (
        f"Download the notebook: [{path.name}]({download}). The tests run it from top to bottom "
        "(`tests/docs/test_notebook.py`), so it works with the code it ships with."
    )
    return "\n\n".join([first, note, *rest]) + "\n"
