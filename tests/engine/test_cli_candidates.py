"""``drivetune objective --candidates``: fast CSV reading, streamed JSON, ``--threads`` and
``DRIVETUNE_ENGINE_THREADS``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from drivetune.cli.candidates import read_by_row, read_candidates
from drivetune.jobs.threads import available_cores, engine_threads
from tests.engine.test_cli_engine import run_cli


@pytest.fixture
def candidates_csv(tmp_path):
    rng = np.random.default_rng(3)
    X = rng.uniform([-0.5, 0.0, -0.05, 0.0], [0.5, 300.0, 0.05, 30.0], size=(150, 4))
    path = tmp_path / "candidates.csv"
    lines = ["k1, ki ,k4,kp"] + [",".join(repr(float(v)) for v in row) for row in X]
    path.write_text("\n".join(lines) + "\n")
    return path, X[:, [3, 1, 0, 2]]  # gain order kp, ki, k1, k4


def test_fast_reader_gives_the_row_reader_numbers(candidates_csv):
    path, expected = candidates_csv
    fast = read_candidates(str(path), 1)
    np.testing.assert_array_equal(fast, expected)
    np.testing.assert_array_equal(read_by_row(str(path), 1), fast)


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        ("30,155,0.17,0.0005\n30,abc,0.1,0\n", "line 3"),
        ("30,155,0.17,0.0005\n30,nan,0.1,0\n", "line 3"),
        ("30,155,0.17,0.0005\n30,,0.1,0\n", "line 3"),
        ("", "no candidate rows"),
    ],
)
def test_bad_rows_are_named_by_line(capsys, tmp_path, body, needle):
    path = tmp_path / "bad.csv"
    path.write_text("kp,ki,k1,k4\n" + body)
    code, out, err = run_cli(capsys, "objective", "--structure", "1", "--candidates", str(path))
    assert code == 2 and out == "" and needle in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("kp,ki,k1,k4,kp\n30,155,0.17,0.0005,3\n", "column 'kp' given twice"),
        ('kp,ki,k1,k4,kp\n30,155,0.17,0.0005,3\n"30",155,0.17,0.0005,3\n', "given twice"),
        ("kp,ki,k1,k4\n30,155,0.17,0.0005,9\n", "line 2: 5 values, the header names 4"),
        ('kp,ki,k1,k4\n30,155,0.17,0.0005\n"30",155,0.17\n', "line 3: 3 values, the header"),
    ],
    ids=["repeated", "repeated-row-by-row", "long-row", "short-row-by-row"],
)
def test_a_repeated_column_or_a_row_of_the_wrong_length_is_refused(capsys, tmp_path, text, needle):
    """Both readers refuse them alike: a repeated column was read as its first occurrence by
    the fast reader and its last by the row reader (so a row's J depended on whether another
    row was quoted), and the row reader dropped a row's extra values."""
    path = tmp_path / "bad.csv"
    path.write_text(text)
    code, out, err = run_cli(capsys, "objective", "--structure", "1", "--candidates", str(path))
    assert code == 2 and out == "" and needle in err and len(err.strip().splitlines()) == 1, err


def test_streamed_json_is_the_plain_json_and_threads_do_not_change_it(capsys, candidates_csv):
    path, X = candidates_csv
    outputs = []
    for threads in ("1", "2"):
        argv = ["objective", "--structure", "1", "--candidates", str(path), "--json"]
        code, out, _ = run_cli(capsys, *argv, "--threads", threads)
        assert code == 0
        outputs.append(out)
    assert outputs[0] == outputs[1]
    from drivetune.engine import Problem

    scored = Problem(structure=1).evaluate(X)
    plain = [
        {"J": float(j), "stable": bool(s)} for j, s in zip(scored.J, scored.stable, strict=True)
    ]
    assert outputs[0] == json.dumps(plain) + "\n"


def test_thread_setting(monkeypatch, capsys, candidates_csv):
    monkeypatch.delenv("DRIVETUNE_ENGINE_THREADS", raising=False)
    assert engine_threads() == available_cores()
    assert engine_threads(default=1) == 1
    monkeypatch.setenv("DRIVETUNE_ENGINE_THREADS", "3")
    assert engine_threads() == 3 and engine_threads(default=1) == 3
    path, _ = candidates_csv
    for bad in ("0", "many"):
        monkeypatch.setenv("DRIVETUNE_ENGINE_THREADS", bad)
        code, out, err = run_cli(capsys, "objective", "--structure", "1", "--candidates", str(path))
        assert code == 2 and out == "" and "engine_threads" in err
    monkeypatch.delenv("DRIVETUNE_ENGINE_THREADS")
    code, _, err = run_cli(
        capsys, "objective", "--structure", "1", "--candidates", str(path), "--threads", "0"
    )
    assert code == 2 and "--threads" in err


@pytest.mark.parametrize(
    "text",
    [
        "kp,ki,k1,k4\n30,155.1082,0.1748,0.00057,\n",  # a trailing comma (spreadsheets write one)
        "kp,ki,k1,k4\n# a comment\n30,155.1082,0.1748,0.00057\n",
        'kp,ki,k1,k4\n# a comment\n"30",155.1082,0.1748,0.00057\n',  # the row reader
        "\ufeffkp,ki,k1,k4\n30,155.1082,0.1748,0.00057\n",  # a UTF-8 byte order mark
        '\ufeffkp,ki,k1,k4\n"30",155.1082,0.1748,0.00057,\n',
    ],
    ids=["trailing-comma", "comment", "comment-row-by-row", "bom", "bom-row-by-row"],
)
def test_both_readers_take_what_spreadsheets_and_editors_write(capsys, tmp_path, text):
    path = tmp_path / "ok.csv"
    path.write_text(text, encoding="utf-8")
    code, out, err = run_cli(capsys, "objective", "--structure", "1", "--candidates", str(path))
    assert code == 0 and "0.356231" in out, err


def test_a_file_that_is_not_utf8_is_named(capsys, tmp_path):
    path = tmp_path / "latin1.csv"
    path.write_bytes(b"kp,ki,k1,k4\n30,155,0.17,0.0005\n30,\xff,0.1,0\n")
    code, out, err = run_cli(capsys, "objective", "--structure", "1", "--candidates", str(path))
    assert code == 2 and out == "" and f"{path} is not UTF-8 text" in err, err
