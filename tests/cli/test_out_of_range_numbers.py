"""``tune`` numbers beyond the service's limits are refused naming the option, in the CLI's own
words — not pydantic's ``1 validation error for StudySpec … For further information visit
https://errors.pydantic.dev/…`` echoing the value and naming the spec field."""

from __future__ import annotations

import pytest

from tests.helpers.cli import run_cli

TUNE = ["tune", "--structure", "1", "--optimizer", "random"]


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("--budget", "99999999999999999999"),
        ("--runs", "99999999999"),
        ("--seed", "99999999999999999999999"),
        ("--name", "n" * 10_000),
    ],
)
def test_a_number_beyond_the_limits_names_the_option(capsys, option: str, value: str) -> None:
    args = {"--budget": "16", "--runs": "1", option: value}
    argv = [*TUNE, *(item for pair in args.items() for item in pair)]
    code, out, err = run_cli(capsys, *argv)
    lines = err.strip().splitlines()
    assert code == 2 and out == "" and len(lines) == 1, err
    assert lines[0].startswith(f"drivetune tune: error: {option}: "), err
    assert "pydantic" not in err and "StudySpec" not in err and value not in err, err


def test_a_budget_below_one_population_names_the_option(capsys) -> None:
    code, out, err = run_cli(capsys, "tune", "--structure", "1", "--runs", "1", "--budget", "16")
    assert code == 2 and out == "", err
    assert err.startswith("drivetune tune: error: --budget: budget of 16 evaluations is smaller")


def test_a_db_that_is_not_a_url_is_refused_before_any_work(capsys) -> None:
    """It started the progress bar and logged 'migrating database to head' first."""
    code, out, err = run_cli(capsys, "tune", "--structure", "1", "--runs", "1", "--budget", "40",
                             "--db", "/tmp/not-a-url.sqlite")  # fmt: skip
    lines = err.strip().splitlines()
    assert code == 2 and out == "" and len(lines) == 1, err
    assert "--db" in lines[0] and "not a database URL" in lines[0] and "eval/s" not in err


def test_a_bad_problem_is_named_before_a_budget_it_would_refuse(capsys, tmp_path) -> None:
    # docs/tutorials/own-drive.md's example: the budget of 10 is below one population too, and
    # the budget was checked first, so the page's "one line naming the field" named --budget
    broken = tmp_path / "broken.json"
    broken.write_text('{"structure": 1, "plant": {"T2n": -1}}')
    code, out, err = run_cli(
        capsys, "tune", "--problem", str(broken), "--runs", "1", "--budget", "10"
    )
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1, err
    assert "problem.plant.T2n" in err and "--budget" not in err, err
