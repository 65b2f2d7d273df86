"""The help of ``tune`` and ``study submit`` names the recommended tuner; BiOA stays the default."""

from __future__ import annotations

import pytest

from drivetune.cli import build_parser
from drivetune.cli.study_cmds import _spec
from tests.helpers.cli import run_cli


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


@pytest.mark.parametrize(
    ("argv", "prog"),
    [
        (["study", "submit", "--problem", "x.json"], "drivetune study submit"),
        (["simulate", "--structure", "1", "--gains", "kp=30,ki=155,k1=0.17,k4=0", "--x"],
         "drivetune simulate"),
        (["study", "list", "extra"], "drivetune study list"),
    ],
)  # fmt: skip
def test_an_unknown_argument_is_refused_under_its_commands_name(
    capsys, argv: list[str], prog: str
) -> None:
    # it was "drivetune: error: unrecognized arguments", as if no command had been given
    code, out, err = run_cli(capsys, *argv)
    assert code == 2 and out == "", err
    assert err.startswith(f"{prog}: error: unrecognized arguments: "), err
