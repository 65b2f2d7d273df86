"""The examples of the documentation pages, found and run as a reader would run them.

A page's ```` ```bash ```` blocks are its shell examples and its ```` ```python ```` blocks its
Python examples; every one is run, in page order, in a fresh directory where ``.venv`` is the
repository's environment (the pages write ``.venv/bin/drivetune``, as after ``scripts/run``).
Blocks in ```` ```text ```` or ```` ```c ```` are not commands.
"""

from __future__ import annotations

import os
import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"

_BLOCK = re.compile(r"^```(bash|python)\n(.*?)^```$", re.M | re.S)


@dataclass(frozen=True)
class Example:
    """One fenced block of a page."""

    language: str
    code: str


def examples(page: Path) -> list[Example]:
    """The bash and python blocks of a page, in order."""
    text = page.read_text(encoding="utf-8")
    return [Example(m.group(1), m.group(2)) for m in _BLOCK.finditer(text)]


def workspace(tmp: Path) -> Path:
    """A fresh directory with the repository's ``.venv`` (and ``scripts``) linked in."""
    tmp.mkdir(parents=True, exist_ok=True)
    for name in (".venv", "scripts"):
        link = tmp / name
        if not link.exists():
            link.symlink_to(ROOT / name)
    return tmp


def run_examples(
    blocks: list[Example], cwd: Path, *, replace: dict[str, str] | None = None, timeout: float
) -> subprocess.CompletedProcess[str]:
    """Run the bash blocks as one ``bash -euo pipefail`` script, then the python ones as one
    script; fail with both outputs when either fails."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "NO_COLOR": "1"}
    done = None
    for language in ("bash", "python"):
        code = "\n".join(b.code for b in blocks if b.language == language)
        for old, new in (replace or {}).items():
            code = code.replace(old, new)
        if not code.strip():
            continue
        command = (
            ["bash", "-euo", "pipefail", "-c", code]
            if language == "bash"
            else [str(ROOT / ".venv" / "bin" / "python"), "-c", code]
        )
        done = subprocess.run(
            command, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
        )
        assert done.returncode == 0, (
            f"{language} examples failed ({done.returncode}):\n--- code\n{code}\n--- stdout\n"
            f"{done.stdout[-4000:]}\n--- stderr\n{done.stderr[-4000:]}"
        )
    assert done is not None, "the page has no examples"
    return done
