"""A database a command cannot use (``--db``) is one line naming the fault, exit 2 — not an
"internal error" (exit 1) with SQLAlchemy's SQL dump."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers.cli import run_cli

EXPORT = ["export", "--study", "1", "--format", "json"]


def _one_line(capsys, *argv: str) -> str:
    code, out, err = run_cli(capsys, *argv)
    lines = err.strip().splitlines()
    assert code == 2 and out == "", err
    assert len(lines) == 1, err
    assert "internal error" not in err and "[SQL:" not in err and "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("command", [EXPORT, ["migrate"]])
def test_a_url_that_is_not_a_database_url_names_db(capsys, command: list[str]) -> None:
    assert "--db" in _one_line(capsys, *command, "--db", "notaurl")


def test_a_server_that_does_not_answer_names_db(capsys) -> None:
    line = _one_line(capsys, *EXPORT, "--db", "postgresql://u:p@127.0.0.1:1/x")
    assert "--db" in line and "cannot use the database" in line


def test_a_database_without_the_tables_says_to_migrate(capsys, tmp_path: Path) -> None:
    (tmp_path / "empty.sqlite").write_bytes(b"")
    line = _one_line(capsys, *EXPORT, "--db", f"sqlite:///{tmp_path / 'empty.sqlite'}")
    assert "drivetune migrate" in line


def test_a_fault_of_ours_in_sql_stays_an_internal_error() -> None:
    """Malformed SQL (SQLite reports it as an OperationalError) and SQLAlchemy's refusal of
    textual SQL are bugs of the service, not a user's database: no one-line --db message."""
    import sqlite3

    from sqlalchemy.exc import ArgumentError, OperationalError

    from drivetune.cli import _database_fault

    syntax = OperationalError("SELEC 1", {}, sqlite3.OperationalError('near "SELEC": syntax error'))
    textual = ArgumentError("Textual SQL expression 'x=1' should be explicitly declared as text")
    assert _database_fault(syntax) is None and _database_fault(textual) is None
    locked = OperationalError("SELECT 1", {}, sqlite3.OperationalError("database is locked"))
    assert "cannot use the database: database is locked" in str(_database_fault(locked))
    column = OperationalError("SELECT", {}, sqlite3.OperationalError("no such column: x"))
    assert "drivetune migrate" in str(_database_fault(column))


@pytest.mark.parametrize(
    "command",
    [EXPORT, ["figures", "--study", "1"], ["reproduce", "--quick"]],
    ids=["export", "figures", "reproduce"],
)
def test_a_command_does_not_create_a_missing_sqlite_file(
    capsys, tmp_path: Path, command: list[str]
) -> None:
    """A database file that is not there is named and nothing is left behind: before, the file
    (and its directory) were created, and the command then said it had no tables."""
    missing = tmp_path / "not-here" / "studies.sqlite"
    line = _one_line(capsys, *command, "--db", f"sqlite:///{missing}")
    assert str(missing) in line and "no database" in line
    assert not missing.parent.exists()
