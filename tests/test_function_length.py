"""Functions stay short, or say why not: issue 25's "functions over 80 lines" rule, checked.

A function of ``drivetune/`` longer than :data:`MAX_LINES` (from ``def`` to its last line, the
docstring included) must open its body (the first line after the docstring, or after the
signature when there is none) with one comment line starting with :data:`MARKER` that says why
it stays one function (a renderer whose lines are the output's in order, a numba kernel whose
helpers would cost speed, argparse wiring, ...). Anything else is split into named steps.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "drivetune"

MAX_LINES = 80
MARKER = "# one function:"


def _opening_comment(lines: list[str], node: ast.FunctionDef | ast.AsyncFunctionDef) -> str | None:
    """The first comment line of the block between the signature (or docstring) and the code."""
    body = node.body
    first = body[0]
    if (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
        and len(body) > 1
    ):
        first = body[1]
    # the comment and blank lines right above the first statement, read upwards: they end at the
    # signature's last line or the docstring's
    index = first.lineno - 1
    while index > node.lineno - 1 and (
        not lines[index - 1].strip() or lines[index - 1].lstrip().startswith("#")
    ):
        index -= 1
    for line in lines[index : first.lineno - 1]:
        if line.strip():
            return line.strip()
    return None


def long_functions_without_reason(source: str, name: str) -> list[str]:
    """``name:line function (N lines)`` for every function over the limit that argues nothing."""
    lines = source.splitlines()
    found = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        assert node.end_lineno is not None
        length = node.end_lineno - node.lineno + 1
        if length <= MAX_LINES:
            continue
        comment = _opening_comment(lines, node)
        if comment is None or not comment.startswith(MARKER) or not comment[len(MARKER) :].strip():
            found.append(f"{name}:{node.lineno} {node.name} ({length} lines)")
    return found


def test_every_long_function_is_split_or_argued() -> None:
    offenders = [
        offender
        for path in sorted(PACKAGE.rglob("*.py"))
        for offender in long_functions_without_reason(
            path.read_text(encoding="utf-8"), str(path.relative_to(ROOT))
        )
    ]
    assert offenders == [], (
        f"functions over {MAX_LINES} lines: split them into named steps, or open the body with "
        f"one line '{MARKER} <why>':\n" + "\n".join(offenders)
    )


def _function(opening: list[str], *, docstring: bool, length: int) -> str:
    head = ["def f(", "    a,  # an argument's comment", "):"]
    doc = ['    """Doc."""'] if docstring else []
    filler = ["    a = a + 1"] * (length - len(head) - len(doc) - len(opening) - 1)
    return "\n".join([*head, *doc, *opening, *filler, "    return a", ""])


def test_the_check_flags_a_long_function_without_its_reason() -> None:
    for docstring in (True, False):
        long = _function([], docstring=docstring, length=MAX_LINES + 1)
        assert long_functions_without_reason(long, "m.py") == ["m.py:1 f (81 lines)"]
        empty = _function(["    # one function:"], docstring=docstring, length=MAX_LINES + 1)
        assert long_functions_without_reason(empty, "m.py") == ["m.py:1 f (81 lines)"]
        other = _function(["    # a comment"], docstring=docstring, length=MAX_LINES + 1)
        assert long_functions_without_reason(other, "m.py") == ["m.py:1 f (81 lines)"]
        late = _function(
            ["    a = 0", "    # one function: too late"], docstring=docstring, length=MAX_LINES + 1
        )
        assert long_functions_without_reason(late, "m.py") == ["m.py:1 f (81 lines)"]
        argued = _function(
            ["    # one function: a renderer, its lines in the output's order"],
            docstring=docstring,
            length=MAX_LINES + 1,
        )
        assert long_functions_without_reason(argued, "m.py") == []
        short = _function([], docstring=docstring, length=MAX_LINES)
        assert long_functions_without_reason(short, "m.py") == []
