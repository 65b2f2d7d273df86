"""``python -m drivetune.cli``: the same as the ``drivetune`` console script."""

from __future__ import annotations

from drivetune.cli import run

run()
