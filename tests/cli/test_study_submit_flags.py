"""``study submit --spec FILE`` with study flags: refused naming them (they were silently
dropped: ``--spec s.json --runs 2`` submitted the file's one run)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from drivetune.cli import build_parser
from drivetune.cli.study_cmds import _spec
from tests.helpers.cli import run_cli

UNUSED = "http://127.0.0.1:9"
"""A server nobody listens on: the refusal comes before any request."""

SPEC = {
    "problem": {"structure": 1},
    "optimizer": {"name": "random", "config": {}},
    "budget": {"max_evals": 16},
    "runs": 1,
    "seed": 0,
}


@pytest.mark.parametrize(
    "flags",
    [
        ["--structure", "2"],
        ["--max-evals", "40"],
        ["--runs", "2"],
        ["--seed", "5"],
        ["--optimizer", "pso"],
        ["--config", "population=8"],
        ["--name", "x"],
    ],
)
def test_a_study_flag_given_with_spec_is_refused_naming_it(
    capsys, tmp_path: Path, flags: list[str]
) -> None:
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(SPEC))
    code, out, err = run_cli(
        capsys, "study", "submit", "--server", UNUSED, "--spec", str(path), *flags
    )
    lines = err.strip().splitlines()
    assert code == 2 and out == "", err
    assert len(lines) == 1 and flags[0] in lines[0] and "--spec" in lines[0], err


def test_without_spec_the_flags_keep_their_defaults() -> None:
    """Flags alone build the spec with the documented defaults: bioa, 12 runs, seed 0."""
    argv = ["study", "submit", "--server", UNUSED, "--structure", "1", "--max-evals", "40"]
    spec = _spec(build_parser(argv).parse_args(argv))
    assert spec["optimizer"] == {"name": "bioa", "config": {}}
    assert (spec["runs"], spec["seed"], spec["budget"]) == (12, 0, {"max_evals": 40})
