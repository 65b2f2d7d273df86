"""The help of ``tune`` and ``study submit`` names the recommended tuner; BiOA stays the default."""

from __future__ import annotations

import pytest

from drivetune.cli import build_parser
from drivetune.cli.study_cmds import _spec


@pytest.mark.parametrize("argv", [["tune"], ["study", "submit"]])
def test_help_names_auto_as_the_way_to_the_best_gains(
    capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    with pytest.raises(SystemExit):
        build_parser().parse_args([*argv, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "For the best gains use --optimizer auto" in text
    assert "default bioa" in text


def test_bioa_stays_the_default_optimiser() -> None:
    assert build_parser().parse_args(["tune", "--structure", "1"]).optimizer == "bioa"
    argv = ["study", "submit", "--structure", "1", "--max-evals", "40"]
    spec = _spec(build_parser().parse_args(argv))  # the default is applied building the spec
    assert spec["optimizer"]["name"] == "bioa"
