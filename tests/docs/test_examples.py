"""Every shell and Python example of the site's pages runs as written (slow).

The getting-started page is followed the way a newcomer would: ``scripts/run`` is started as
the page says (on a free port and a fresh data directory), then the HTTP, CLI and Python routes
each reach a tuned controller against it. ``scripts/test`` is the one command not run: it is the
test suite running this test.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.helpers.doc_examples import DOCS, ROOT, examples, run_examples, workspace

pytestmark = pytest.mark.slow

SERVING = re.compile(r"serving (http://\S+) with")
DOCUMENTED_URL = "http://127.0.0.1:8000"

PAGES = [
    "tutorials/own-drive.md",
    "tutorials/compare-optimizers.md",
    "tutorials/controller-on-a-drive.md",
    "tutorials/reproduce-the-paper.md",
    "how-it-works/engine.md",
]


def test_every_page_with_shell_examples_is_run_here() -> None:
    pages = {
        str(p.relative_to(DOCS))
        for p in DOCS.rglob("*.md")
        if any(e.language == "bash" for e in examples(p))
    }
    assert pages == {*PAGES, "getting-started.md"}


@pytest.mark.parametrize("page", PAGES)
def test_the_examples_of_a_page_run(page: str, tmp_path: Path) -> None:
    run_examples(examples(DOCS / page), workspace(tmp_path), timeout=900)


@pytest.fixture
def documented_service(tmp_path: Path) -> Iterator[str]:
    """``scripts/run`` as getting-started says, on a free port and a fresh data directory."""
    command = ["scripts/run", "--port", "0", "--workers", "2", "--data-dir", str(tmp_path / "data")]
    process = subprocess.Popen(
        command,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
        env={**os.environ, "DRIVETUNE_API_TOKEN": ""},
    )
    lines: list[str] = []
    found: list[str] = []

    def read() -> None:
        assert process.stdout is not None
        for line in process.stdout:
            lines.append(line)
            match = SERVING.search(line)
            if match:
                found.append(match.group(1))

    threading.Thread(target=read, daemon=True).start()
    try:
        deadline = time.monotonic() + 180
        while not found or httpx.get(f"{found[0]}/readyz", timeout=2).status_code != 200:
            assert process.poll() is None, "scripts/run exited:\n" + "".join(lines)
            assert time.monotonic() < deadline, "scripts/run not ready:\n" + "".join(lines)
            time.sleep(0.2)
        yield found[0]
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)  # Ctrl-C, as the page says
            try:
                process.wait(90)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def test_getting_started_reaches_a_tuned_controller_by_each_route(
    documented_service: str, tmp_path: Path
) -> None:
    blocks = examples(DOCS / "getting-started.md")
    assert blocks[0].code.strip() == "scripts/run"
    started = time.monotonic()
    done = run_examples(
        blocks[1:],
        workspace(tmp_path / "work"),
        replace={DOCUMENTED_URL: documented_service},
        timeout=600,
    )
    assert time.monotonic() - started < 600  # the page's promise: well within ten minutes
    assert "kp" in done.stdout  # the Python route printed the preferred gains
    with httpx.Client(base_url=f"{documented_service}/api/v1", timeout=30) as http:
        studies = http.get("/studies").json()["items"]
        assert len(studies) == 3  # the CLI's and curl's studies, and the Client's
        assert all(s["status"] == "succeeded" for s in studies)
        runs = [http.get(f"/studies/{s['id']}/runs").json()["items"] for s in studies]
    # the same spec over every route: the same gains and J
    assert len({json.dumps([(r["gains"], r["J"]) for r in rs]) for rs in runs}) == 1
