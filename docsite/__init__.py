"""The documentation site's generated pages (mkdocs hooks and the generators they call).

``mkdocs build --strict`` (``scripts/test``) runs :mod:`docsite.hooks`, which adds pages written
from the code and from committed outputs, so they cannot drift from either: the CLI reference
from the argparse parser (:mod:`.cli_reference`), the HTTP reference from the OpenAPI document
(:mod:`.http_reference`), the settings from the pydantic settings classes
(:mod:`.settings_reference`), the tutorial notebook as a page (:mod:`.notebook_page`) and the
results pages from ``bench/results`` (:mod:`.results_pages`).
"""
