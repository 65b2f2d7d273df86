"""Numbers a command cannot use are refused up front naming the option, exit 2 — not numpy's
words from deep inside (``scale < 0``, ``expected non-negative integer``, ``sleep length must be
non-negative``) after work has begun, nor accepted beyond the engine's range."""

from __future__ import annotations

import pytest

from tests.helpers.cli import run_cli

TESTBENCH = ["testbench", "--server", "http://127.0.0.1:9", "--study", "1", "--token", "t"]
TESTBENCH += ["--bench", "unused.json"]


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["observer", "--steps", "2", "--noise", "-1"], "--noise"),
        (["observer", "--steps", "2", "--noise", "2"], "--noise"),  # beyond scenario.noise_sigma
        (["observer", "--steps", "2", "--seed", "-1"], "--seed"),
        ([*TESTBENCH, "--seed", "-1"], "--seed"),
        ([*TESTBENCH, "--poll-seconds", "-1"], "--poll-seconds"),
        ([*TESTBENCH, "--poll-seconds", "nan"], "--poll-seconds"),
    ],
)
def test_a_number_out_of_range_is_refused_naming_the_option(
    capsys, argv: list[str], option: str
) -> None:
    code, out, err = run_cli(capsys, *argv)
    lines = err.strip().splitlines()
    assert code == 2 and out == "", err
    assert option in lines[-1] and "Traceback" not in err, err


@pytest.mark.parametrize("ids", [["1"], ["3", "3"]])
def test_study_compare_needs_two_distinct_studies(capsys, ids: list[str]) -> None:
    """Refused before any request (the server answered with its query pattern, a regex)."""
    code, out, err = run_cli(capsys, "study", "compare", *ids, "--server", "http://127.0.0.1:9")
    assert code == 2 and out == "" and "two or more distinct study ids" in err, err
    assert "cannot reach" not in err
