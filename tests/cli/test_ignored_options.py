"""An option that would do nothing is refused naming it, exit 2 — it was silently ignored:
Structure 3's ``--delay`` on Structures 1 and 2, ``--observer-omega`` with ``--ideal-feedback``
(no observer runs), ``--float`` with an export that is not C (the HTTP route answers 422)."""

from __future__ import annotations

import pytest

from tests.helpers.cli import run_cli

S1 = ["--structure", "1", "--gains", "kp=30,ki=155.1082,k1=0.1748,k4=0.00057"]


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["simulate", *S1, "--delay", "transport"], "--delay"),
        (["objective", *S1, "--delay", "lag"], "--delay"),
        (["poles", *S1, "--delay", "transport"], "--delay"),
        (["export", *S1, "--format", "json", "--delay", "transport"], "--delay"),
        (["simulate", *S1, "--ideal-feedback", "--observer-omega", "5"], "--observer-omega"),
        (["poles", *S1, "--ideal-feedback", "--observer-omega", "5"], "--observer-omega"),
        (["export", *S1, "--format", "json", "--float", "float"], "--float"),
        (["export", *S1, "--format", "python", "--float", "double"], "--float"),
    ],
)
def test_an_option_that_would_do_nothing_is_refused(
    capsys, tmp_path, argv: list[str], option: str
) -> None:
    code, out, err = run_cli(
        capsys, *argv, *(["--out", str(tmp_path)] if argv[0] == "export" else [])
    )
    lines = err.strip().splitlines()
    assert code == 2 and out == "" and len(lines) == 1, err
    assert option in lines[0], err
    assert list(tmp_path.iterdir()) == []


def test_the_same_options_where_they_act_still_run(capsys, tmp_path) -> None:
    s3 = ["--structure", "3", "--gains", "kp=30,ki=155,k1=0.17,k7=0.001,td=0.01"]
    assert run_cli(capsys, "simulate", *s3, "--delay", "transport")[0] == 0
    assert run_cli(capsys, "simulate", *S1, "--ideal-feedback")[0] == 0
    export = ["export", *S1, "--format", "c", "--float", "float", "--out", str(tmp_path)]
    assert run_cli(capsys, *export)[0] == 0
