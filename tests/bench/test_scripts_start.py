"""Every benchmark with a command line starts as ``scripts/bench-all`` runs it — ``python
bench/NAME.py``, from another directory, with nothing on ``PYTHONPATH`` — and prints its usage.
(``bench/load.py`` imported ``testsupport``, which is outside the wheel, without putting the
checkout on ``sys.path``; the import failed only when the script ran.)"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench"
SCRIPTS = sorted(p.name for p in BENCH.glob("*.py") if "argparse" in p.read_text("utf-8"))


@pytest.mark.slow
@pytest.mark.parametrize("name", SCRIPTS)
def test_the_benchmark_starts_from_anywhere(name: str, tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run(
        [sys.executable, str(BENCH / name), "--help"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "usage:" in done.stdout


def test_the_benchmarks_with_a_command_line_are_found() -> None:
    assert {"load.py", "scenario_sets.py", "auto_tuner.py", "engine.py"} <= set(SCRIPTS)
