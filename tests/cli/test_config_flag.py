"""``--config`` given more than once: every occurrence counts (it kept the last one and
silently dropped the others), and a key given twice across them is refused."""

from __future__ import annotations

import pytest

from tests.helpers.cli import run_cli

TUNE = ["tune", "--structure", "1", "--optimizer", "cmaes", "--runs", "1", "--budget", "16"]
SUBMIT = ["study", "submit", "--server", "http://127.0.0.1:1", "--structure", "1"]
SUBMIT += ["--optimizer", "cmaes", "--max-evals", "16"]


@pytest.mark.parametrize("command", [TUNE, SUBMIT], ids=["tune", "study submit"])
def test_an_earlier_config_is_not_dropped(capsys, command: list[str]) -> None:
    code, out, err = run_cli(capsys, *command, "--config", "bogus=1", "--config", "population=8")
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1, err
    assert "bogus" in err


@pytest.mark.parametrize("command", [TUNE, SUBMIT], ids=["tune", "study submit"])
def test_a_key_repeated_across_configs_is_refused(capsys, command: list[str]) -> None:
    code, out, err = run_cli(
        capsys, *command, "--config", "population=8", "--config", "population=12"
    )
    assert code == 2 and out == "" and "population given twice" in err, err


def test_configs_given_apart_act_together(capsys) -> None:
    """Two occurrences give the same study as one comma-separated --config."""
    together = run_cli(capsys, *TUNE, "--config", "population=6,sigma0=0.2", "--json")
    apart = run_cli(capsys, *TUNE, "--config", "population=6", "--config", "sigma0=0.2", "--json")
    alone = run_cli(capsys, *TUNE, "--config", "sigma0=0.2", "--json")
    assert together[0] == apart[0] == 0
    assert apart[1] == together[1] != alone[1]
