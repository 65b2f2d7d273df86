"""``--problem FILE.json`` on tune, objective, simulate, bench repeatability; determinism."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from drivetune.engine import Problem
from drivetune.jobs.submission import InvalidProblem, describe_for_submission
from tests.helpers.cli import run_cli
from tests.helpers.descriptions import counting_descriptions
from tests.helpers.engine import score_gains

S3_GAINS = "kp=30,ki=142.17,k1=-0.5,k7=0.00487,td=0.1476"
# the load step inside the 1-s horizon (a problem whose load never comes is refused, issue 13)
HEAVY = {"structure": 3, "plant": {"T2n": 0.5}, "scenario": {"horizon": 1.0, "load_time": 0.25}}


def write(tmp_path: Path, data: object, name: str = "problem.json") -> str:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return str(path)


def test_objective_scores_the_file_problem(capsys, tmp_path: Path) -> None:
    default = write(tmp_path, {"structure": 3}, "default.json")
    heavy = write(tmp_path, HEAVY, "heavy.json")
    _, by_flag, _ = run_cli(capsys, "objective", "--structure", "3", "--gains", S3_GAINS, "--json")
    _, by_file, _ = run_cli(
        capsys, "objective", "--problem", default, "--gains", S3_GAINS, "--json"
    )
    assert by_file == by_flag
    code, out, _ = run_cli(capsys, "objective", "--problem", heavy, "--gains", S3_GAINS, "--json")
    expected, _ = score_gains(
        Problem.from_dict(dict(HEAVY)),
        {"kp": 30, "ki": 142.17, "k1": -0.5, "k7": 0.00487, "td": 0.1476},
    )
    assert code == 0 and json.loads(out)["J"] == expected != json.loads(by_flag)["J"]
    _, omega, _ = run_cli(
        capsys, "objective", "--problem", heavy, "--observer-omega", "60", "--gains", S3_GAINS,
        "--json",
    )  # fmt: skip
    assert json.loads(omega)["J"] != expected  # a loop option given overrides the file's


def test_simulate_takes_the_file_scenario_and_flags_override_it(capsys, tmp_path: Path) -> None:
    heavy = write(tmp_path, HEAVY)
    code, out, _ = run_cli(capsys, "simulate", "--problem", heavy, "--gains", S3_GAINS, "--json")
    assert code == 0 and len(json.loads(out)["t"]) == 2000  # 1.0 s at 2 kHz
    code, out, _ = run_cli(
        capsys, "simulate", "--problem", heavy, "--gains", S3_GAINS, "--t-end", "0.5", "--json"
    )
    assert code == 0 and len(json.loads(out)["t"]) == 1000


def test_tune_on_a_file_problem_stays_in_its_bounds(capsys, tmp_path: Path) -> None:
    narrow = {"structure": 1, "bounds": {"kp": [10, 20], "ki": [100, 120]}}
    path = write(tmp_path, narrow)
    args = ["tune", "--problem", path, "--optimizer", "cmaes", "--runs", "2", "--budget", "64"]
    code, out, _ = run_cli(capsys, *args, "--json")
    assert code == 0
    for run in json.loads(out)["runs"]:
        assert 10 <= run["gains"]["kp"] <= 20 and 100 <= run["gains"]["ki"] <= 120
    default = write(tmp_path, {"structure": 1}, "s1.json")
    _, by_file, _ = run_cli(capsys, *args[:2], default, *args[3:], "--json")
    _, by_flag, _ = run_cli(capsys, "tune", "--structure", "1", *args[3:], "--json")
    assert by_file == by_flag


def test_bench_repeatability_runs_the_file_problem(capsys, tmp_path: Path) -> None:
    path = write(tmp_path, HEAVY)
    code, out, _ = run_cli(
        capsys, "bench", "repeatability", "--problem", path, "--optimizers", "cmaes,auto",
        "--runs", "2", "--budget", "24", "--json", "--no-progress",
    )  # fmt: skip
    assert code == 0
    report = json.loads(out)
    assert report["config"]["problem"] == HEAVY and report["config"]["structures"] == [3]


BAD = [
    ("{not json", "not valid JSON"),
    ("[1, 2]", "must hold a JSON object"),
    ('{"structure": 1, "penalty": NaN}', "NaN"),
    ({"structure": 4}, "problem.structure"),
    ({"plant": {"T2n": 1}}, "problem.structure"),
    ({"structure": 1, "plant": {"T2n": -1}}, "problem.plant.T2n"),
    ({"structure": 1, "bogus": 1}, "problem.bogus"),
    ({"structure": 1, "bounds": {"kp": [5, 1]}}, "problem.bounds.kp"),
    ({"structure": 1, "bounds": {"k7": [0, 1]}}, "problem.bounds.k7"),
]


@pytest.mark.parametrize("command", ["tune", "objective", "simulate", "bench"])
@pytest.mark.parametrize(("content", "needle"), BAD)
def test_a_bad_file_is_one_line_naming_the_problem_and_exit_2(
    capsys, tmp_path: Path, command: str, content: object, needle: str
) -> None:
    path = write(tmp_path, content)
    argv = {
        "tune": ["tune", "--budget", "50"],
        "objective": ["objective", "--gains", "kp=1"],
        "simulate": ["simulate", "--gains", "kp=1"],
        "bench": ["bench", "repeatability", "--no-progress"],
    }[command]
    code, out, err = run_cli(capsys, *argv, "--problem", path)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and path in lines[0], err
    assert "Traceback" not in err


def test_the_cli_names_a_field_as_the_http_api_does(capsys, tmp_path: Path) -> None:
    data = {"structure": 1, "observer": {"omega": -5}}
    with pytest.raises(InvalidProblem) as api:
        describe_for_submission(data)
    _, _, err = run_cli(capsys, "tune", "--problem", write(tmp_path, data))
    assert str(api.value) in err


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["tune"], "--structure or --problem"),
        (["tune", "--problem", "/nonexistent/p.json"], "cannot read /nonexistent/p.json"),
        (["objective", "--gains", "kp=1"], "--structure or --problem"),
    ],
)
def test_structure_or_problem_is_needed(capsys, argv: list[str], needle: str) -> None:
    code, _, err = run_cli(capsys, *argv)
    assert code == 2 and needle in err


def test_structure_must_agree_with_the_file(capsys, tmp_path: Path) -> None:
    path = write(tmp_path, {"structure": 3})
    code, _, err = run_cli(capsys, "tune", "--structure", "1", "--problem", path)
    assert code == 2 and "contradicts structure 3" in err


@pytest.mark.parametrize("optimizer", ["cmaes", "auto"])
def test_tune_repeats_bit_identically(capsys, optimizer: str) -> None:
    argv = ["tune", "--structure", "3", "--optimizer", optimizer, "--runs", "3"]
    argv += ["--budget", "120", "--seed", "4", "--json"]
    first = run_cli(capsys, *argv)
    second = run_cli(capsys, *argv)
    assert first[0] == 0 and first[1] == second[1]
    other = run_cli(capsys, *argv[:-3], "5", "--json")
    assert other[1] != first[1]


@pytest.mark.slow
@pytest.mark.parametrize("optimizer", ["cmaes", "auto"])
def test_the_issue_command_repeats_bit_identically(capsys, optimizer: str) -> None:
    """The done-when command of issue 11: 12 runs × 500 evaluations on Structure 3, seed 0."""
    argv = ["tune", "--structure", "3", "--optimizer", optimizer, "--runs", "12"]
    argv += ["--budget", "500", "--seed", "0", "--json"]
    first = run_cli(capsys, *argv)
    second = run_cli(capsys, *argv)
    assert first[0] == 0 and first[1] == second[1]
    assert len(json.loads(first[1])["runs"]) == 12


def test_tune_on_a_file_describes_its_problem_once(
    capsys, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = counting_descriptions(monkeypatch)
    path = write(tmp_path, {"structure": 1, "bounds": {"kp": [10, 20], "ki": [100, 120]}})
    args = ["tune", "--problem", path, "--optimizer", "cmaes", "--runs", "2", "--budget", "64"]
    code, _, err = run_cli(capsys, *args, "--json")
    assert code == 0, err
    assert len(calls) == 1


def test_simulate_refuses_a_load_time_given_past_the_horizon(capsys, caplog) -> None:
    """``--load-time`` at or after the last sample would never act: refused naming the option
    (it ran and printed a response without a load step). A shorter ``--t-end`` that cuts off
    the default load step is a user looking at the reference step only: it runs, and says so."""
    gains = ["simulate", "--structure", "1", "--gains", "kp=30,ki=155.1082,k1=0.1748,k4=0.00057"]
    for late in ("50", "2", "1.99999"):
        code, out, err = run_cli(capsys, *gains, "--load-time", late)
        assert code == 2 and out == "" and len(err.strip().splitlines()) == 1, err
        assert "--load-time" in err and "horizon" in err
    code, out, _ = run_cli(capsys, *gains, "--load-time", "1.9995", "--json")
    assert code == 0 and json.loads(out)["metrics"]["load_dip"] is not None  # last sample
    code, out, _ = run_cli(capsys, *gains, "--load", "0", "--load-time", "50", "--json")
    assert code == 0  # load 0: no load step asked for
    with caplog.at_level("INFO", logger="drivetune.cli"):
        code, out, _ = run_cli(capsys, *gains, "--t-end", "0.5", "--json")
    assert code == 0 and len(json.loads(out)["t"]) == 1000
    assert "this response has no load step" in caplog.text
