"""``drivetune tune``, ``migrate`` and ``worker`` through the real CLI entry point."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from sqlalchemy import inspect, select

from drivetune.cli import main
from drivetune.jobs.db import make_engine, read_session
from drivetune.jobs.models import Run, Study
from drivetune.jobs.queue import JobQueue

TUNE = ["tune", "--structure", "1", "--runs", "3", "--budget", "200", "--seed", "5"]
TUNE += ["--config", "population=10"]


def run_cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.slow
def test_tune_json_is_identical_in_process_and_through_the_queue(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    code, direct, _ = run_cli(capsys, *TUNE, "--json")
    assert code == 0
    url = f"sqlite:///{tmp_path / 'tune.sqlite'}"
    code, queued, _ = run_cli(capsys, *TUNE, "--json", "--db", url)
    assert code == 0
    assert queued == direct
    report = json.loads(direct)
    assert [r["index"] for r in report["runs"]] == [0, 1, 2]
    assert set(report["runs"][0]) == {"index", "seed", "gains", "J", "nfev"}
    assert report["summary"]["best"] == min(r["J"] for r in report["runs"])
    engine = make_engine(url)
    with read_session(engine) as session:
        study = session.execute(select(Study)).scalar_one()
        stored = session.execute(select(Run.J).order_by(Run.index)).scalars().all()
    assert study.status == "succeeded" and stored == [r["J"] for r in report["runs"]]
    engine.dispose()


def test_tune_prints_table_1_layout_and_statistics(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli(capsys, *TUNE)
    assert code == 0
    lines = out.splitlines()
    assert lines[0].split() == ["run", "kp", "ki", "k1", "k4", "J", "nfev"]
    assert [line.split()[0] for line in lines[2:5]] == ["1", "2", "3"]
    for statistic in ("best", "median", "worst", "mean", "std"):
        assert any(line.startswith(statistic) for line in lines)
    assert any(line.startswith("preferred run: ") for line in lines)
    assert "eval" in err  # the progress bar goes to stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--config", "population=zero"], "population"),
        (["--config", "nonsense=1"], "unknown key nonsense"),
        (["--budget", "0"], "must be >= 1"),
        (["--runs", "100000"], "runs"),
        (["--config", "population=10001"], "population: must be <= 10000"),
    ],
)
def test_tune_errors_are_one_line_with_exit_code_2(
    capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    base = ["tune", "--structure", "1", "--runs", "2", "--budget", "100"]
    try:
        code = main([*base, *args])
    except SystemExit as exc:  # argparse errors exit from inside the parser
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and message in err


def test_migrate_then_worker_drains_a_stored_study(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    url = f"sqlite:///{tmp_path / 'w.sqlite'}"
    code, _, _ = run_cli(capsys, "migrate", "--db", url)
    assert code == 0
    engine = make_engine(url)
    assert {"studies", "runs", "run_history"} <= set(inspect(engine).get_table_names())
    queue = JobQueue(engine)
    spec = {
        "problem": {"structure": 2},
        "optimizer": {"name": "pso", "config": {}},
        "budget": {"max_evals": 300},
        "runs": 2,
        "seed": 3,
    }
    study_id = queue.enqueue(spec).study_id
    code, _, _ = run_cli(capsys, "worker", "--db", url, "--exit-when-idle")
    assert code == 0
    assert queue.study_status(study_id) == "succeeded"
    engine.dispose()


def test_migrate_on_a_missing_database_is_one_line_and_exit_2(
    capsys: pytest.CaptureFixture[str], postgres_url: str
) -> None:
    from sqlalchemy.engine import make_url

    missing = make_url(postgres_url).set(database="drivetune_no_such_database")
    code, out, err = run_cli(
        capsys, "migrate", "--db", missing.render_as_string(hide_password=False)
    )
    assert code == 2 and out == ""
    (line,) = [x for x in err.splitlines() if "drivetune migrate" in x]
    assert line.startswith("drivetune migrate: error: postgresql+psycopg://")
    assert 'database "drivetune_no_such_database" does not exist' in line
    assert "internal error" not in err and "Traceback" not in err
