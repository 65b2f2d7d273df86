"""End to end: the real ``drivetune serve`` process, the real engine and optimisers, over HTTP.

The paper's study (BiOA, 12 independent runs, the default problem) for Structures 1 and 3, plus a
PSO study of Structure 1 to compare against, each with a small budget so the test takes tens of
seconds; progress followed on the event stream; runs, leaderboard and comparison read; the server
stopped and started again on the same database, which must give the same answers.
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import pytest

from drivetune.engine import DEFAULT_BOUNDS
from drivetune.sse import parse_events
from testsupport.process import ServeProcess, drivetune_command

pytestmark = pytest.mark.slow

API = "/api/v1"
BUDGET = 400
RUNS = 12
ENV = {"DRIVETUNE_SSE_POLL_SECONDS": "0.2", "DRIVETUNE_API_TOKEN": ""}


def paper_study(structure: int, optimizer: str = "bioa") -> dict[str, Any]:
    return {
        "problem": {"structure": structure},
        "optimizer": {"name": optimizer, "config": {"population": 20}},
        "budget": {"max_evals": BUDGET},
        "runs": RUNS,
        "seed": 2026,
        "name": f"paper S{structure} {optimizer}",
    }


def follow(url: str, study_id: int, timeout: float = 240.0) -> list[tuple[str, dict]]:
    events = []
    with httpx.stream(
        "GET", f"{url}{API}/studies/{study_id}/events", timeout=httpx.Timeout(10, read=timeout)
    ) as response:
        assert response.status_code == 200
        for event in parse_events(response.iter_lines()):
            events.append((event.event, event.json()))
            if event.event == "end":
                break
    return events


def read_everything(url: str, ids: dict[str, int]) -> dict[str, Any]:
    with httpx.Client(base_url=url + API, timeout=30) as http:
        snapshot: dict[str, Any] = {}
        for label, study_id in ids.items():
            snapshot[f"study {label}"] = http.get(f"/studies/{study_id}").json()
            snapshot[f"runs {label}"] = http.get(f"/studies/{study_id}/runs").json()
        first_run = snapshot["runs s1"]["items"][0]["id"]
        snapshot["run"] = http.get(f"/runs/{first_run}").json()
        snapshot["leaderboard 1"] = http.get("/leaderboard", params={"structure": 1}).json()
        snapshot["leaderboard 3"] = http.get("/leaderboard", params={"structure": 3}).json()
        compared = f"{ids['s1']},{ids['pso']}"
        snapshot["compare"] = http.get("/compare", params={"studies": compared}).json()
        snapshot["export"] = http.get(f"/studies/{ids['s3']}/export", params={"format": "csv"}).text
    return snapshot


def cli(url: str, *args: str, as_json: bool = True) -> Any:
    done = subprocess.run(
        [*drivetune_command(), "study", *args, "--server", url, *(["--json"] if as_json else [])],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout) if as_json else done.stdout


def check_runs(runs: list[dict], structure: int) -> None:
    assert [r["index"] for r in runs] == list(range(RUNS))
    assert {r["status"] for r in runs} == {"succeeded"}
    assert len({r["seed"] for r in runs}) == RUNS
    for run in runs:
        assert 0 < run["nfev"] <= BUDGET and math.isfinite(run["J"])
        for name, (lo, hi) in DEFAULT_BOUNDS[structure].items():
            assert lo <= run["gains"][name] <= hi
        assert set(run["metrics"]) == {"T2n", "3T2n", "5T2n"}
        assert run["metrics"]["T2n"]["rmse_track"] > 0
        assert run["stability"] is not None and isinstance(run["stable"], bool)


def check_run_numbers(url: str, data: Path, study_id: int, board: list[dict]) -> None:  # S3
    """The text of ``study show``, ``study runs`` and ``study leaderboard`` numbers runs from 1,
    as ``export --run N``, ``tune`` and Table 1 do: the number ``show`` prints for the best run
    exports the best run (it printed the run's database id, which exported another run)."""
    study = cli(url, "show", str(study_id))
    best = study["best_run"]
    shown = cli(url, "show", str(study_id), as_json=False)
    (line,) = [text for text in shown.splitlines() if text.startswith("best run: ")]
    assert line.startswith(f"best run: run {best['index'] + 1} (id {best['id']}), J "), line
    out = data / f"export-{study_id}"
    subprocess.run(
        [*drivetune_command(), "export", "--study", str(study_id), "--run", str(best["index"] + 1),
         "--format", "json", "--db", f"sqlite:///{data / 'drivetune.sqlite'}", "--out", str(out)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    exported = json.loads((out / "drivetune_ctrl.json").read_text())["gains"]
    assert {name: q["value"] for name, q in exported.items()} == best["gains"]
    table = cli(url, "runs", str(study_id), as_json=False).splitlines()
    assert [row.split()[0] for row in table[2:]] == [str(n) for n in range(1, RUNS + 1)]
    assert best["id"] != best["index"] + 1  # a second study: a run's id is not its number
    ranked = cli(url, "leaderboard", "--structure", "3", as_json=False).splitlines()
    first = ranked[3].split()  # a title line, the header, its rule, then rank 1
    assert first[:4] == ["1", str(board[0]["study_id"]), board[0]["optimizer"],
                         str(board[0]["run_index"] + 1)]  # fmt: skip


def test_paper_study_end_to_end_and_after_a_restart(tmp_path: Path) -> None:
    data = tmp_path / "data"
    server = ServeProcess(data, workers=2, env=ENV)
    url = server.start()
    try:
        spec1 = paper_study(1)
        with ThreadPoolExecutor(max_workers=20) as pool:  # a retry storm with one key
            responses = list(
                pool.map(
                    lambda _: httpx.post(
                        f"{url}{API}/studies",
                        json=spec1,
                        headers={"Idempotency-Key": "paper-s1"},
                        timeout=30,
                    ),
                    range(20),
                )
            )
        assert {r.status_code for r in responses} == {202}
        assert len({r.json()["id"] for r in responses}) == 1
        ids = {"s1": responses[0].json()["id"]}
        for label, spec in (("s3", paper_study(3)), ("pso", paper_study(1, "pso"))):
            created = httpx.post(f"{url}{API}/studies", json=spec, timeout=30)
            assert created.status_code == 202
            assert created.headers["location"] == f"{API}/studies/{created.json()['id']}"
            ids[label] = created.json()["id"]
        listed = httpx.get(f"{url}{API}/studies", timeout=30).json()["items"]
        assert sorted(s["id"] for s in listed) == sorted(ids.values())

        for label, study_id in ids.items():
            events = follow(url, study_id)
            kinds = [kind for kind, _ in events]
            assert kinds[-1] == "end" and "progress" in kinds, label
            end = events[-1][1]
            assert end["status"] == "succeeded" and end["summary"]["count"] == RUNS
            progress = [data for kind, data in events if kind == "progress"]
            done = [p["evaluations_done"] for p in progress]
            assert done == sorted(done), "evaluations only grow"
            assert progress[-1]["runs_finished"] == RUNS

        before = read_everything(url, ids)
        check_runs(before["runs s1"]["items"], 1)
        check_runs(before["runs s3"]["items"], 3)
        history = before["run"]["history"]
        assert history and [h["nfev"] for h in history] == sorted(h["nfev"] for h in history)
        best = [h["best_f"] for h in history]
        assert best == sorted(best, reverse=True) and best[-1] == before["run"]["J"]

        s1, pso = before["study s1"], before["study pso"]
        assert s1["preferred_run"] is not None and s1["summary"]["count"] == RUNS
        board = before["leaderboard 1"]["entries"]
        assert {e["study_id"] for e in board} == {ids["s1"], ids["pso"]}
        assert [e["J"] for e in board] == sorted(e["J"] for e in board)
        assert board[0]["J"] == min(s1["summary"]["best"], pso["summary"]["best"])
        assert {e["study_id"] for e in before["leaderboard 3"]["entries"]} == {ids["s3"]}
        compared = before["compare"]
        assert compared["same_problem"] is True
        assert compared["best_seen"] == board[0]["J"]
        assert [s["count"] for s in compared["studies"]] == [RUNS, RUNS]
        (pair,) = compared["pairs"]
        assert 0.0 <= pair["p_value"] <= 1.0 and 0.0 <= pair["a12"] <= 1.0
        assert len(before["export"].strip().splitlines()) == RUNS + 1

        assert cli(url, "show", str(ids["s3"])) == before["study s3"]
        assert len(cli(url, "runs", str(ids["s1"]))) == RUNS
        check_run_numbers(url, data, ids["s3"], before["leaderboard 3"]["entries"])
        assert cli(url, "compare", str(ids["s1"]), str(ids["pso"])) == compared
        assert cli(url, "leaderboard", "--structure", "1") == before["leaderboard 1"]
        submitted = cli(url, "submit", "--structure", "2", "--max-evals", "200", "--runs", "2")
        assert submitted["status"] == "queued" and submitted["structure"] == 2
        watched = cli(url, "watch", str(submitted["id"]), as_json=False)
        assert f"study {submitted['id']} succeeded" in watched and "best run" in watched
    finally:
        code = server.stop()
    assert code == 0, server.log
    assert "drivetune.service.serve: stopped" in server.log
    assert "did not" not in server.log and "Traceback" not in server.log

    again = ServeProcess(data, workers=1, env=ENV)
    url = again.start()
    try:
        after = read_everything(url, ids)
        ended = follow(url, ids["s3"], timeout=30)  # a finished study: one progress, then end
    finally:
        assert again.stop() == 0, again.log
    assert after == before
    assert [kind for kind, _ in ended] == ["progress", "end"]


@pytest.mark.parametrize("how", ["ctrl-c", "sigterm"])
def test_stopping_serve_releases_the_running_runs(tmp_path: Path, how: str) -> None:
    server = ServeProcess(tmp_path / "data", workers=2, env=ENV)
    url = server.start()
    long_study = {**paper_study(3), "budget": {"max_evals": 200_000}, "runs": 4}
    study_id = httpx.post(f"{url}{API}/studies", json=long_study, timeout=30).json()["id"]
    deadline = time.monotonic() + 120
    running: list[dict] = []
    while time.monotonic() < deadline:
        runs = httpx.get(f"{url}{API}/studies/{study_id}/runs", timeout=30).json()["items"]
        running = [r for r in runs if r["status"] == "running" and r["progress"]["nfev"]]
        if len(running) == 2:
            break
        time.sleep(0.2)
    assert len(running) == 2, server.log
    started = time.monotonic()
    if how == "ctrl-c":
        code = server.stop(signal.SIGINT, group=True)  # what a terminal's Ctrl-C does
    else:
        code = server.stop(signal.SIGTERM)  # to serve only, as `kill` or a container runtime
    assert code == 0, server.log
    assert time.monotonic() - started < 30
    assert server.log.count("released run") == 2, server.log

    again = ServeProcess(tmp_path / "data", workers=0, env=ENV)
    url = again.start()
    try:
        runs = httpx.get(f"{url}{API}/studies/{study_id}/runs", timeout=30).json()["items"]
    finally:
        assert again.stop() == 0
    assert {r["status"] for r in runs} == {"queued"}
    assert {r["attempts"] for r in runs} == {0}  # a release does not use up an attempt
    assert all(r["progress"]["nfev"] is None for r in runs)
