"""``bench repeatability --out DIR`` / ``--format ioh DIR``: a directory that cannot be written is
refused in one line, exit 2, before any run (it failed after the runs, "internal error", exit 1,
losing them)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers.cli import run_cli

ARGV = ["bench", "repeatability", "--structures", "1", "--optimizers", "random", "--runs", "2"]
ARGV += ["--budget", "50", "--no-progress"]


def _no_runs(*args: object, **kwargs: object) -> None:
    raise AssertionError("the runs started before the output directory was checked")


@pytest.mark.parametrize("option", [["--out"], ["--format", "ioh"]])
@pytest.mark.parametrize("kind", ["a file", "under a file"])
def test_an_unwritable_output_directory_is_refused_before_the_runs(
    capsys, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, option: list[str], kind: str
) -> None:
    blocker = tmp_path / "taken"
    blocker.write_text("not a directory")
    target = blocker if kind == "a file" else blocker / "out"
    monkeypatch.setattr("drivetune.cli.bench_cmds.run_benchmark", _no_runs)
    code, out, err = run_cli(capsys, *ARGV, *option, str(target))
    lines = err.strip().splitlines()
    assert code == 2 and out == "", err
    assert len(lines) == 1 and option[0] in lines[0] and str(target) in lines[0], err
    assert "internal error" not in err and "Traceback" not in err


def test_a_new_output_directory_is_created_and_written(capsys, tmp_path: Path) -> None:
    target = tmp_path / "new" / "report"
    code, _, err = run_cli(capsys, *ARGV, "--out", str(target))
    assert code == 0, err
    assert (target / "repeatability.json").is_file()
