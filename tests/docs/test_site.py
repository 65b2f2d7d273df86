"""The documentation site: its generated pages cover the code, and ``mkdocs build --strict``
passes on the tree and fails on a broken link (the build is slow)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from docsite.cli_reference import cli_reference_markdown
from docsite.http_reference import http_reference_markdown, openapi_document
from docsite.notebook_page import notebook_markdown
from docsite.results_pages import PAGES, index_markdown, page_markdown, provenance_block
from docsite.settings_reference import SETTINGS, attribute_descriptions, settings_markdown
from drivetune.cli import COMMANDS
from tests.helpers.doc_examples import DOCS, ROOT

MKDOCS = ROOT / ".venv" / "bin" / "mkdocs"


def test_the_cli_reference_has_every_command_and_subcommand() -> None:
    text = cli_reference_markdown()
    for command in COMMANDS:
        assert f"`drivetune {command}`" in text, command
    assert "`drivetune study submit`" in text and "`drivetune bench repeatability`" in text
    assert "--optimizer" in text and "usage: drivetune tune" in text


def test_the_http_reference_has_every_route_and_schema() -> None:
    document = openapi_document()
    text = http_reference_markdown(document)
    for path, operations in document["paths"].items():
        for method in operations:
            assert f"`{method.upper()} {path}`" in text
    for name in document["components"]["schemas"]:
        assert f"### `{name}`" in text


def test_the_settings_page_has_every_variable_with_its_meaning() -> None:
    text = settings_markdown()
    for _, cls in SETTINGS:
        documented = attribute_descriptions(cls)
        for name in cls.model_fields:
            assert f"`DRIVETUNE_{name.upper()}`" in text
            assert documented.get(name), f"{cls.__name__}.{name} has no description"


def test_the_notebook_page_shows_every_code_cell() -> None:
    path = DOCS / "notebooks" / "tutorial.ipynb"
    text = notebook_markdown(path, "../notebooks/tutorial.ipynb")
    cells = json.loads(path.read_text())["cells"]
    assert text.count("```python") == sum(c["cell_type"] == "code" for c in cells) > 5
    assert "drivetune.compare(result, bioa)" in text


def test_a_results_page_shows_the_output_under_its_provenance() -> None:
    with_block = "# provenance: bench/x.py\n#   machine: AMD EPYC\n#   load: 1.0\n\nfigure 1\n"
    block = provenance_block(with_block)
    assert block == "# provenance: bench/x.py\n#   machine: AMD EPYC\n#   load: 1.0"
    assert provenance_block("figure 1\n") is None
    index = index_markdown()
    for page in PAGES:
        assert f"({page.slug}.md)" in index
        text = page_markdown(page)
        assert page.command in text
        if (ROOT / "bench" / "results" / page.source).exists():
            assert f"bench/results/{page.source}" in text


def _build(docs_root: Path, site: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(MKDOCS), "build", "--strict", "--site-dir", str(site)],
        cwd=docs_root,
        capture_output=True,
        text=True,
        timeout=600,
        env={"NO_MKDOCS_2_WARNING": "1", "PATH": "/usr/bin:/bin"},
    )


@pytest.mark.slow
def test_the_site_builds_strictly(tmp_path: Path) -> None:
    done = _build(ROOT, tmp_path / "site")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "site" / "reference" / "python" / "index.html").exists()
    api = (tmp_path / "site" / "reference" / "python" / "index.html").read_text()
    assert "TuneResult" in api and "plot_responses" in api


@pytest.mark.slow
def test_a_broken_link_fails_the_build(tmp_path: Path) -> None:
    copy = tmp_path / "tree"
    copy.mkdir()
    for name in ("mkdocs.yml", "docsite", "docs", "bench", "drivetune"):
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, copy / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy(source, copy / name)
    page = copy / "docs" / "getting-started.md"
    page.write_text(page.read_text() + "\n[gone](no-such-page.md)\n")
    done = _build(copy, tmp_path / "site")
    assert done.returncode != 0
    assert "no-such-page.md" in done.stderr
