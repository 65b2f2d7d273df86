"""``python -m drivetune``: the same as the ``drivetune`` console script."""

from __future__ import annotations

from drivetune.cli import run

run()
