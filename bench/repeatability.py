"""The repeatability benchmark of the optimisers: ``drivetune bench repeatability`` as a script.

    .venv/bin/python bench/repeatability.py                       # bench/results/repeatability.md
    .venv/bin/python bench/repeatability.py --runs 6 --budget 1000 --out /tmp/rep

Every option of ``drivetune bench repeatability --help`` applies; the CI gate is
``scripts/bench-gate``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from drivetune.cli import main

if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench.provenance import measured

    raise SystemExit(measured(lambda: main(["bench", "repeatability", *sys.argv[1:]])))
