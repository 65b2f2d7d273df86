# The documentation site: `.venv/bin/mkdocs build --strict` (scripts/test runs it, so a broken
# link or a missing page fails CI); `.venv/bin/mkdocs serve` to read it locally. The reference
# and results pages are generated at build time (docsite/hooks.py).
site_name: drivetune
site_description: Tune the speed controller of a two-mass electrical drive (Kahsay et al., Energies 2026)
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
    - search.suggest
hooks:
  - docsite/hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            separate_signature: true
            show_signature_annotations: true
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details
  # Committed benchmark outputs are shown as they are (`--8<-- "bench/results/FILE"`), never
  # retyped; a missing file fails the strict build.
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The dashboard: dashboard.md
  - Tutorials:
      - Tune your own drive: tutorials/own-drive.md
      - Compare optimisers: tutorials/compare-optimizers.md
      - Put the controller on a drive: tutorials/controller-on-a-drive.md
      - Tune on the bench (bench studies): bench-studies.md
      - Reproduce the paper: tutorials/reproduce-the-paper.md
      - "Notebook: tune, plot, compare": tutorials/notebook.md
  - How it works:
      - The model: how-it-works/model.md
      - The engine: how-it-works/engine.md
      - The optimisers: how-it-works/optimizers.md
      - "The recommended tuner, auto": auto.md
      - The queue: how-it-works/queue.md
      - "Realism: bench effects, scenario sets, limits": realism.md
      - "Trade-offs: Pareto fronts": pareto.md
      - Architecture: architecture.md
  - Reference:
      - CLI: reference/cli.md
      - HTTP API: reference/http-api.md
      - Python API: reference/python.md
      - Controller export: export.md
      - Optimiser plugins: plugins.md
  - Operations:
      - Deployment: deployment.md
      - Settings: operations/settings.md
      - Scaling: operations/scaling.md
  - Results:
      - results/index.md
      - Engine throughput: results/engine.md
      - Vector width A/B: results/vector-width.md
      - The machine: results/machine.md
      - Repeatability of the optimisers: results/repeatability.md
      - The recommended tuner: results/auto-tuner.md
      - "The tuner on S1, S3, re-measured": results/auto-tuner-s1-s3.md
      - Reproduction of the paper: results/reproduction.md
      - API responsiveness: results/api-load.md
      - Stopping long work: results/stop-latency.md
      - Worker memory: results/worker-memory.md
      - Controller export agreement: results/export-agreement.md
