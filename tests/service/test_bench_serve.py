"""Bench studies against a real ``drivetune serve`` with ``drivetune testbench`` as the bench.

SQLite and PostgreSQL, with one worker (it tunes each study's model and calibrates its twin).
The simulated bench is mismatched against the model (T2 40 % higher, Tc 25 % lower, 4096-pulse
encoders); it has no noise, so two studies with the same seed on it record the same traces and
must end with the same recommendation. Leases last 3 s.
"""

from __future__ import annotations

import json
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from drivetune.testbench import BenchDrive
from drivetune.testbench.client import BenchClient
from testsupport.process import ServeProcess, drivetune_command

pytestmark = pytest.mark.slow

API = "/api/v1/bench-studies"
WRITE_TOKEN = "write-token-of-the-serve-test"
LEASE_SECONDS = 3.0
PROBLEM = {"structure": 1, "scenario": {"horizon": 0.4, "load_time": 0.2}}
EXPERIMENT = {"Ts": 5e-4, "horizon": 0.4, "wref": 1.0, "load": 1.0, "load_time": 0.2}
BENCH = {"T2": 0.285 * 1.4, "Tc": 0.0026 * 0.75, "encoder_pulses": 4096}


@pytest.fixture(params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def server(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    args: list[str] = []
    if request.param == "postgres":
        args = ["--db", request.getfixturevalue("postgres_url")]
    serve = ServeProcess(
        tmp_path / "data",
        workers=1,
        args=args,
        env={
            "DRIVETUNE_API_TOKEN": WRITE_TOKEN,
            "DRIVETUNE_BENCH_LEASE_SECONDS": str(LEASE_SECONDS),
            "DRIVETUNE_BENCH_MODEL_BUDGET": "300",
        },
    )
    url = serve.start()
    try:
        yield url
    finally:
        serve.stop()


@pytest.fixture
def bench_file(tmp_path: Path) -> Path:
    path = tmp_path / "bench.json"
    path.write_text(json.dumps(BENCH))
    return path


def create(url: str, **changes: Any) -> dict[str, Any]:
    body = {
        "problem": PROBLEM,
        "experiment": EXPERIMENT,
        "limits": {"torque_peak": 3.5, "shaft_torque_peak": 5.0},
        "max_experiments": 4,
        "seed": 3,
        **changes,
    }
    response = httpx.post(
        f"{url}{API}", json=body, headers={"Authorization": f"Bearer {WRITE_TOKEN}"}, timeout=120
    )
    assert response.status_code == 201, response.text
    created: dict[str, Any] = response.json()
    return created


def _testbench_command(url: str, study: dict[str, Any], bench: Path, client_id: str) -> list[str]:
    return [
        *drivetune_command(),
        "testbench",
        "--server",
        url,
        "--study",
        str(study["id"]),
        "--token",
        study["bench_token"],
        "--bench",
        str(bench),
        "--client-id",
        client_id,
        "--poll-seconds",
        "0.5",
    ]


def run_testbench(url: str, study: dict[str, Any], bench: Path, client_id: str) -> str:
    """Run ``drivetune testbench`` until the study is done; its output."""
    done = subprocess.run(
        _testbench_command(url, study, bench, client_id),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout


def read(url: str, study_id: int) -> dict[str, Any]:
    body: dict[str, Any] = httpx.get(f"{url}{API}/{study_id}", timeout=30).json()
    return body


def offered(url: str, study: dict[str, Any], client_id: str) -> dict[str, Any]:
    """The trial the study offers ``client_id`` once no computation holds it up (a worker tunes
    the model after the creation and calibrates the twin after the identification)."""
    auth = {"Authorization": f"Bearer {study['bench_token']}"}
    deadline = time.monotonic() + 120
    while True:
        answer: dict[str, Any] = httpx.post(
            f"{url}{API}/{study['id']}/suggest", json={"client_id": client_id}, headers=auth
        ).json()
        if answer["trial"] is not None:
            return answer
        assert time.monotonic() < deadline and not answer["done"], answer
        time.sleep(0.2)


def timed(call: Any) -> tuple[Any, float]:
    started = time.monotonic()
    return call(), time.monotonic() - started


def test_the_calibration_runs_in_a_worker_and_blocks_no_request(
    server: str, bench_file: Path
) -> None:
    """The identification's result is stored at once; while a worker fits and tunes the twin,
    another client's suggest says so and the study reads, neither waiting for it."""
    study = create(server)
    drive = BenchDrive.from_dict(BENCH)
    token = study["bench_token"]
    with (
        BenchClient(server, study["id"], token, drive, client_id="bench-pc") as client,
        BenchClient(server, study["id"], token, drive, client_id="other-pc") as other,
    ):
        trial = offered(server, study, "bench-pc")["trial"]
        assert trial["kind"] == "identification"
        recording = client.run_trial(trial)
        started = time.monotonic()
        view, result_seconds = timed(lambda: client.report(int(trial["id"]), recording))
        assert view["status"] == "measured"
        latencies, reasons = [], []
        while True:
            answer, seconds = timed(other.suggest)
            latencies.append(seconds)
            if answer["trial"] is not None:
                break
            assert not answer["done"]
            reasons.append(answer["reason"])
            state, seconds = timed(lambda: read(server, study["id"]))
            latencies.append(seconds)
            if "calibrating" not in state["reason"]:
                # the calibration was stored between the suggest and this read: the study has
                # moved on to verifying, and says so with the fitted twin
                assert state["twin"]["identified"], state
                assert state["reason"] == "verifying the twin's optimum", state
            assert time.monotonic() - started < 300, "the calibration never finished"
            time.sleep(0.1)
        calibrating = time.monotonic() - started
    # the result and every request meanwhile answered in a fraction of the calibration's time
    slowest = max(result_seconds, *latencies)
    assert slowest < calibrating / 4, (result_seconds, max(latencies), calibrating)
    assert answer["trial"]["kind"] == "verification"
    assert reasons and all(r.startswith("calibrating the twin from trial 1") for r in reasons)
    assert read(server, study["id"])["twin"]["identified"]


def test_the_loop_recommends_and_a_client_lost_mid_lease_changes_nothing(
    server: str, bench_file: Path
) -> None:
    undisturbed = create(server)
    output = run_testbench(server, undisturbed, bench_file, "bench-pc")
    assert "done" in output
    first = read(server, undisturbed["id"])
    assert first["status"] == "done" and 2 <= first["experiments_used"] <= 4
    sent = [t for t in first["trials"] if t["status"] != "refused"]
    assert f"ran {len(sent)} trial(s)" in output
    kinds = [t["kind"] for t in sent]
    assert kinds == ["identification", "verification"] + ["tuning"] * (len(sent) - 2)
    if len(sent) < 4:  # the stop rule: the twin agreed with the verification
        assert "agrees with its prediction" in first["reason"]
    assert first["twin"]["identified"]  # fitted from the identification trial's traces
    for name in ("T2", "Tc"):  # the bench's mismatch found (encoders, 0.4 s, one trial)
        assert first["twin"]["parameters"][name] == pytest.approx(BENCH[name], rel=0.05)
    assert isinstance(sent[0]["experiment"]["wref"], list)
    measured = [
        t["measured"]["J"]
        for t in sent
        if t["status"] == "measured" and t["kind"] != "identification"
    ]
    assert first["recommendation"]["J"] == min(measured)

    # a bench PC that leased the first trial and died: nothing to run until the lease expires
    disturbed = create(server)
    auth = {"Authorization": f"Bearer {disturbed['bench_token']}"}
    lost = offered(server, disturbed, "crashed-pc")["trial"]
    assert lost["kind"] == "identification"
    started = time.monotonic()
    output = run_testbench(server, disturbed, bench_file, "bench-pc")
    assert time.monotonic() - started >= LEASE_SECONDS * 0.9  # offered again only after expiry
    assert "done" in output
    second = read(server, disturbed["id"])
    identification = second["trials"][0]
    assert identification["id"] == lost["id"] and identification["attempts"] == 2
    assert "crashed-pc expired" in identification["error"]
    assert second["recommendation"]["gains"] == first["recommendation"]["gains"]
    assert second["recommendation"]["J"] == first["recommendation"]["J"]
    late = httpx.post(
        f"{server}{API}/{disturbed['id']}/trials/{lost['id']}/result",
        json={"client_id": "crashed-pc", **_flat_traces()},
        headers=auth,
    )
    assert late.status_code == 409 and late.headers["content-type"] == "application/problem+json"


def test_a_testbench_killed_mid_experiment_loses_nothing(server: str, bench_file: Path) -> None:
    undisturbed = create(server)
    run_testbench(server, undisturbed, bench_file, "bench-pc")
    study = create(server)
    killed = subprocess.Popen(
        [*_testbench_command(server, study, bench_file, "doomed-pc")],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    assert killed.stdout is not None
    for line in killed.stdout:  # "trial N (identification): …" comes before the experiment runs
        if line.startswith("trial ") and "(identification)" in line:
            killed.kill()  # SIGKILL while it fetches the controller and simulates ~1 s
            break
    killed.wait(30)
    run_testbench(server, study, bench_file, "bench-pc")
    view, reference = read(server, study["id"]), read(server, undisturbed["id"])
    assert view["trials"][0]["attempts"] == 2 and "doomed-pc expired" in view["trials"][0]["error"]
    assert view["recommendation"]["gains"] == reference["recommendation"]["gains"]
    assert view["recommendation"]["J"] == reference["recommendation"]["J"]


def _flat_traces() -> dict[str, list[float]]:
    t = np.arange(800) * 5e-4
    return {"t": t.tolist(), "w1": [1.0] * 800, "w2": [1.0] * 800, "me": [1.0] * 800}


def test_tokens_malformed_duplicate_and_late_results(server: str) -> None:
    study, other = create(server), create(server)
    base = f"{server}{API}/{study['id']}"
    auth = {"Authorization": f"Bearer {study['bench_token']}"}
    for token in ("wrong", other["bench_token"], WRITE_TOKEN):
        response = httpx.post(
            f"{base}/suggest",
            json={"client_id": "a"},
            headers={"Authorization": f"Bearer {token}"},
        )
        assert response.status_code == 401
    refused = httpx.post(
        f"{server}/api/v1/studies", json={}, headers=auth, timeout=30
    )  # the bench token is no write token
    assert refused.status_code == 401
    trial = offered(server, study, "a")["trial"]
    result = f"{base}/trials/{trial['id']}/result"
    bad = {**_flat_traces(), "w2": [1.0] * 10}
    assert httpx.post(result, json={"client_id": "a", **bad}, headers=auth).status_code == 422
    # the identification's result: stored at once; a worker fits the twin to flat traces
    flat = {"client_id": "a", **_flat_traces()}
    stored = httpx.post(result, json=flat, headers=auth, timeout=120)
    assert stored.status_code == 200
    duplicate = httpx.post(result, json=flat, headers=auth, timeout=120)
    assert duplicate.status_code == 200 and duplicate.json() == stored.json()
    following = offered(server, study, "a")
    time.sleep(LEASE_SECONDS + 0.5)
    late = httpx.post(
        f"{base}/trials/{following['trial']['id']}/result",
        json={"client_id": "a", **_flat_traces()},
        headers=auth,
    )
    assert late.status_code == 409
    view = read(server, study["id"])
    assert view["trials"][1]["measured"] is None


def test_a_bench_the_gate_must_refuse_gets_no_experiment(
    server: str, bench_file: Path, tmp_path: Path
) -> None:
    spec = tmp_path / "study.json"
    spec.write_text(
        json.dumps(
            {
                "problem": PROBLEM,
                "experiment": EXPERIMENT,
                "limits": {"torque_peak": 3.0, "shaft_torque_peak": 0.3},
                "max_experiments": 4,
                "seed": 3,
            }
        )
    )
    cli = [*drivetune_command(), "bench-study"]
    common = ["--server", server, "--token", WRITE_TOKEN]
    unusable = subprocess.run([*cli, "create", *common], capture_output=True, text=True)
    assert unusable.returncode == 2 and len(unusable.stderr.strip().splitlines()) == 1
    created = subprocess.run(
        [*cli, "create", "--spec", str(spec), "--json", *common], capture_output=True, text=True
    )
    assert created.returncode == 0, created.stderr
    study = json.loads(created.stdout)
    as_text = subprocess.run(
        [*cli, "create", "--spec", str(spec), *common], capture_output=True, text=True
    )
    assert as_text.returncode == 0, as_text.stderr  # the model is still being tuned: no J yet
    first, second = as_text.stdout.strip().splitlines()
    assert " created; bench token (shown once): " in first
    assert second.startswith("model: a worker is tuning it") and "bench-study status" in second
    output = run_testbench(server, study, bench_file, "bench-pc")
    assert "ran 0 trial(s)" in output and "refused" in output
    view = read(server, study["id"])
    assert view["status"] == "done" and view["experiments_used"] == 0 and view["refused"] == 1
    assert "|ms|" in view["trials"][0]["refusal"]
    status = subprocess.run(
        [*cli, "status", str(study["id"]), *common], capture_output=True, text=True
    )
    assert status.returncode == 0, status.stderr
    assert f"bench study {study['id']} done" in status.stdout
    assert "refused" in status.stdout and "exceeds the limit 0.3" in status.stdout
