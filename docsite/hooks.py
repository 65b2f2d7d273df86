"""mkdocs hooks (``mkdocs.yml``: ``hooks``): add the generated pages to the site's files.

Each page is generated when the site is built, from the code or from committed outputs
(:mod:`docsite`); none is stored in ``docs/``.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # mkdocs loads this file by path, not as a package
    sys.path.insert(0, str(ROOT))

from mkdocs.structure.files import File, Files  # noqa: E402

from docsite.cli_reference import cli_reference_markdown  # noqa: E402
from docsite.http_reference import (  # noqa: E402
    http_reference_markdown,
    openapi_document,
    openapi_json,
)
from docsite.notebook_page import notebook_markdown  # noqa: E402
from docsite.results_pages import PAGES, assets, index_markdown, page_markdown  # noqa: E402
from docsite.settings_reference import settings_markdown  # noqa: E402

NOTEBOOK = "notebooks/tutorial.ipynb"


def generated_pages(docs_dir: Path) -> dict[str, str]:
    """Site path → content of every generated text page."""
    document = openapi_document()
    pages = {
        "reference/cli.md": cli_reference_markdown(),
        "reference/http-api.md": http_reference_markdown(document),
        "reference/openapi.json": openapi_json(document),
        "operations/settings.md": settings_markdown(),
        "tutorials/notebook.md": notebook_markdown(docs_dir / NOTEBOOK, f"../{NOTEBOOK}"),
        "results/index.md": index_markdown(),
    }
    for page in PAGES:
        pages[f"results/{page.slug}.md"] = page_markdown(page)
    return pages


def on_files(files: Files, config: Any) -> Files:
    """Add the generated pages and the figures the results pages show."""
    for uri, content in generated_pages(Path(config["docs_dir"])).items():
        files.append(File.generated(config, uri, content=content))
    for page in PAGES:
        for asset in assets(page):
            files.append(File.generated(config, f"results/{asset.name}", abs_src_path=str(asset)))
    return files
