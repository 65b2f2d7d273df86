"""``bench/scenario_sets.py`` runs end to end on the typed run outcomes (its limits part read a
run's metrics by key after they became :class:`~drivetune.jobs.outcome.RunMetrics`, and crashed
when ``scripts/bench-all --all`` reached it)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "bench" / "scenario_sets.py"
OPTIMIZERS = ("auto", "cmaes", "bioa", "pso", "gwo", "de")


@pytest.mark.slow
def test_the_limits_part_counts_feasible_runs_and_reports_the_unreachable_limit() -> None:
    done = subprocess.run(
        [sys.executable, str(SCRIPT), "--part", "limits", "--runs", "1"],
        capture_output=True,
        text=True,
        check=False,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    rows = {
        line.split()[0]: line
        for line in done.stdout.splitlines()
        if line.split() and line.split()[0] in OPTIMIZERS
    }
    assert set(rows) == set(OPTIMIZERS)
    for name, row in rows.items():
        fields = row.split()
        assert fields[1] in ("0/1", "1/1") and fields[3] in ("0/1", "1/1"), row
        assert "CRASH" not in row and "no feasible gains" in row, (name, row)
