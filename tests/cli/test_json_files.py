"""Every JSON file a command reads is decoded as strictly as an HTTP body, and refused in one line.

``--problem``, ``study submit --spec``, ``bench-study create --spec``, ``testbench --bench`` and
``bench gate --baseline`` each name the option and the file, and exit 2, for text that
``json.loads`` lets through but no one means (duplicate keys: the last silently won; nesting so
deep that decoding it exhausted the interpreter's recursion: an "internal error", exit 1) and for
text that is not JSON or not UTF-8.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers.cli import run_cli

UNUSED = "http://127.0.0.1:9"
"""A server nobody listens on: every case must be refused before any request."""

COMMANDS = {
    "tune --problem": ["tune", "--budget", "16", "--problem"],
    "study submit --spec": ["study", "submit", "--server", UNUSED, "--spec"],
    "bench-study create --spec": ["bench-study", "create", "--server", UNUSED, "--spec"],
    "testbench --bench": ["testbench", "--server", UNUSED, "--study", "1", "--token", "t"]
    + ["--bench"],
    "bench gate --baseline": ["bench", "gate", "--no-progress", "--baseline"],
}

DEEP = "[" * 100_000 + "]" * 100_000

CASES = [
    pytest.param(DEEP.encode(), "nested deeper than 32 levels", id="deep"),
    pytest.param(("[" * 40 + "]" * 40).encode(), "nested deeper than 32 levels", id="forty-deep"),
    pytest.param(b'{"structure": 1, "structure": 2}', "duplicate key 'structure'", id="duplicate"),
    pytest.param(b'{"plant": {"T1": 0.2, "T1": 0.3}}', "duplicate key 'T1'", id="nested-duplicate"),
    pytest.param(b"\xff\xfe{}", "not UTF-8", id="not-utf8"),
    pytest.param(b'{"structure": 1,', "not valid JSON", id="truncated"),
    pytest.param(b'{"structure": NaN}', "NaN", id="nan"),
]


@pytest.mark.parametrize("command", list(COMMANDS))
@pytest.mark.parametrize(("content", "needle"), CASES)
def test_a_file_refused_in_one_line_naming_option_file_and_fault(
    capsys, tmp_path: Path, command: str, content: bytes, needle: str
) -> None:
    path = tmp_path / "input.json"
    path.write_bytes(content)
    code, out, err = run_cli(capsys, *COMMANDS[command], str(path))
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1, err
    assert needle in lines[0] and str(path) in lines[0] and command.split()[-1] in lines[0], err
    assert "Traceback" not in err and "internal error" not in err


@pytest.mark.parametrize("command", list(COMMANDS))
def test_a_utf16_file_is_refused_and_a_utf8_byte_order_mark_is_ignored(
    capsys, tmp_path: Path, command: str
) -> None:
    """The same encoding rule as an HTTP body (RFC 8259 §8.1): UTF-8 only, a leading byte order
    mark ignored (Windows editors write one; it was refused as 'not valid JSON')."""
    path = tmp_path / "input.json"
    path.write_bytes('{"structure": 1, "structure": 2}'.encode("utf-16"))
    code, _, err = run_cli(capsys, *COMMANDS[command], str(path))
    assert code == 2 and "not UTF-8" in err, err
    path.write_bytes(b"\xef\xbb\xbf" + b'{"structure": 1, "structure": 2}')
    code, _, err = run_cli(capsys, *COMMANDS[command], str(path))
    assert code == 2 and "duplicate key 'structure'" in err, err  # decoded past the mark


@pytest.mark.parametrize("command", ["study submit --spec", "bench-study create --spec"])
def test_a_spec_that_is_not_an_object_names_the_file(capsys, tmp_path: Path, command: str) -> None:
    path = tmp_path / "spec.json"
    path.write_text("[1, 2]")
    code, _, err = run_cli(capsys, *COMMANDS[command], str(path))
    assert code == 2 and f"--spec: {path} must hold a JSON object" in err, err
