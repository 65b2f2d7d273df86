"""``/bench-studies`` through the real app (SQLite and PostgreSQL): names, tokens, errors.

The protocol's state machine is ``tests/jobs/test_bench_studies.py``; the loop against a real
``drivetune serve`` and the simulated bench is ``tests/service/test_bench_serve.py``.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from drivetune.engine.problem import Problem
from drivetune.export import describe_controller, render
from drivetune.jobs.bench_work import BenchWork
from drivetune.jobs.db import make_engine
from drivetune.jobs.settings import JobSettings
from drivetune.service.api import create_app
from drivetune.service.settings import ServiceSettings
from drivetune.testbench import load_controller
from tests.helpers.service import assert_problem

API = "/api/v1/bench-studies"
WRITE_TOKEN = "write-token-of-the-test"
PROBLEM = {"structure": 1, "scenario": {"horizon": 0.4, "load_time": 0.2}}
EXPERIMENT = {"Ts": 5e-4, "horizon": 0.4, "wref": 1.0, "load": 1.0, "load_time": 0.2}


def creation(**changes: Any) -> dict[str, Any]:
    return {
        "problem": PROBLEM,
        "experiment": EXPERIMENT,
        "limits": {"torque_peak": 3.0, "shaft_torque_peak": 3.0},
        "max_experiments": 3,
        "seed": 1,
        **changes,
    }


def traces(n: int = 800, Ts: float = 5e-4) -> dict[str, list[float]]:
    t = np.arange(n) * Ts
    return {"t": t.tolist(), "w1": [1.0] * n, "w2": [0.99] * n, "me": [0.5] * n}


class BenchTestClient(TestClient):
    """The app's client beside a worker's side of its bench studies (their model tuning)."""

    work: BenchWork


@pytest.fixture
def client(db_url: str, job_settings: JobSettings) -> Iterator[BenchTestClient]:
    settings = ServiceSettings(api_token=WRITE_TOKEN)
    jobs = job_settings.model_copy(update={"bench_model_budget": 100})  # a quick model tuning
    app: FastAPI = create_app(db_url, job_settings=jobs, service_settings=settings)
    engine = make_engine(db_url)
    with BenchTestClient(app, raise_server_exceptions=False) as test_client:
        test_client.work = BenchWork(engine, settings=jobs)
        yield test_client
    engine.dispose()


def create(client: TestClient, **changes: Any) -> dict[str, Any]:
    """A study created over HTTP, its model then tuned as a worker tunes it."""
    response = client.post(
        API, json=creation(**changes), headers={"Authorization": f"Bearer {WRITE_TOKEN}"}
    )
    assert response.status_code == 201, response.text
    body = response.json()
    assert response.headers["location"] == f"{API}/{body['id']}"
    assert body["compute"]["task"] == "model" and "waiting for a worker" in body["reason"]
    if isinstance(client, BenchTestClient):
        lease = client.work.claim("test-worker")
        assert lease is not None and lease.study_id == body["id"]
        assert client.work.process(lease)
    view = client.get(f"{API}/{body['id']}").json()  # with the model's optimum
    assert view["compute"] is None and view["model"]["gains"] is not None
    return {**view, "bench_token": body["bench_token"]}


def bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def test_create_needs_the_write_token_and_answers_the_bench_token_once(client: TestClient) -> None:
    assert_problem(client.post(API, json=creation()), 401)
    study = create(client)
    assert study["status"] == "running" and len(study["bench_token"]) >= 40
    assert set(study["model"]) == {"gains", "J"}
    read = client.get(f"{API}/{study['id']}").json()
    assert "bench_token" not in read and "token_hash" not in read
    assert study["bench_token"] not in client.get(f"{API}/{study['id']}").text


def test_suggest_offers_the_issues_names_and_the_same_trial_again(client: TestClient) -> None:
    study = create(client)
    url, auth = f"{API}/{study['id']}", bearer(study["bench_token"])
    offered = client.post(f"{url}/suggest", json={"client_id": "bench-a"}, headers=auth)
    assert offered.status_code == 200, offered.text
    trial = offered.json()["trial"]
    assert set(trial) == {"id", "kind", "gains", "experiment", "lease_expires_at", "predicted"}
    assert trial["kind"] == "identification"
    assert set(trial["predicted"]) == {"J", "torque_peak", "shaft_torque_peak"}
    assert set(trial["experiment"]) == {"Ts", "horizon", "wref", "load", "load_time"}
    assert trial["gains"] == study["model"]["gains"]
    again = client.post(f"{url}/suggest", json={"client_id": "bench-a"}, headers=auth).json()
    assert again["trial"] == trial
    other = client.post(f"{url}/suggest", json={"client_id": "bench-b"}, headers=auth).json()
    assert other["trial"] is None and other["done"] is False and other["reason"]


def test_the_bench_token_opens_only_its_studys_bench_routes(client: TestClient) -> None:
    first, second = create(client), create(client)
    url = f"{API}/{first['id']}"
    body = {"client_id": "bench-a"}
    for headers in ({}, bearer("nonsense"), bearer(second["bench_token"]), bearer(WRITE_TOKEN)):
        problem = assert_problem(client.post(f"{url}/suggest", json=body, headers=headers), 401)
        assert problem["type"].endswith(":unauthorized")
    assert_problem(client.get(f"{url}/trials/1/controller", headers=bearer("nonsense")), 401)
    # the bench token is not a write token
    assert_problem(client.post(API, json=creation(), headers=bearer(first["bench_token"])), 401)
    assert_problem(
        client.post("/api/v1/studies", json={}, headers=bearer(first["bench_token"])), 401
    )


def test_the_controller_route_is_the_python_export_of_the_trials_gains(
    client: TestClient,
) -> None:
    study = create(client)
    url, auth = f"{API}/{study['id']}", bearer(study["bench_token"])
    trial = client.post(f"{url}/suggest", json={"client_id": "b"}, headers=auth).json()["trial"]
    response = client.get(f"{url}/trials/{trial['id']}/controller", headers=auth)
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/x-python")
    problem = Problem.from_dict(PROBLEM)
    expected = render(
        describe_controller(
            1,
            trial["gains"],
            problem=problem,
            Ts=EXPERIMENT["Ts"],
            source={"bench_study": study["id"], "trial": trial["id"], "kind": "identification"},
        ),
        "python",
    )
    assert response.text == next(iter(expected.values()))
    controller = load_controller(response.text)
    state = controller.init()
    assert np.isfinite(controller.step(state, 0.0, 1.0))


def test_results_malformed_duplicate_and_foreign(client: TestClient) -> None:
    study = create(client)
    url, auth = f"{API}/{study['id']}", bearer(study["bench_token"])
    trial = client.post(f"{url}/suggest", json={"client_id": "a"}, headers=auth).json()["trial"]
    result = f"{url}/trials/{trial['id']}/result"
    short = {**traces(), "w1": [1.0] * 799}
    problem = assert_problem(
        client.post(result, json={"client_id": "a", **short}, headers=auth), 422
    )
    assert "lengths differ" in problem["detail"]
    wrong_ts = {**traces(), "t": (np.arange(800) * 1e-3).tolist()}
    problem = assert_problem(
        client.post(result, json={"client_id": "a", **wrong_ts}, headers=auth), 422
    )
    assert problem["detail"].startswith("t: sample 1 is at 0.001 s")
    missing = assert_problem(client.post(result, json={"client_id": "a"}, headers=auth), 422)
    assert missing["errors"][0]["loc"][:2] == ["body", "t"]
    foreign = client.post(result, json={"client_id": "b", **traces()}, headers=auth)
    assert assert_problem(foreign, 409)["type"].endswith(":lease-conflict")
    stored = client.post(result, json={"client_id": "a", **traces()}, headers=auth)
    assert stored.status_code == 200 and stored.json()["status"] == "measured"
    again = client.post(result, json={"client_id": "a", **traces()}, headers=auth)
    assert again.status_code == 200 and again.json() == stored.json()
    view = client.get(f"{url}").json()
    assert view["trials"][0]["measured"]["J"] == stored.json()["measured"]["J"]


def test_a_nan_in_the_traces_is_refused(client: TestClient) -> None:
    study = create(client)
    url, auth = f"{API}/{study['id']}", bearer(study["bench_token"])
    trial = client.post(f"{url}/suggest", json={"client_id": "a"}, headers=auth).json()["trial"]
    body = {"client_id": "a", **traces()}
    body["me"][5] = float("nan")  # json.dumps writes NaN, which Python's JSON reads back
    response = client.post(
        f"{url}/trials/{trial['id']}/result",
        content=json.dumps(body),
        headers={**auth, "Content-Type": "application/json"},
    )
    problem = assert_problem(response, 422)
    assert problem["detail"] == "me: sample 5 is not finite"


@pytest.mark.parametrize(
    ("change", "where"),
    [
        ({"problem": {"structure": 4}}, "structure"),
        ({"problem": {"structure": 1, "plant": {"T1": -1}}}, "problem.plant.T1"),
        ({"problem": {"structure": 1, "limits": {"overshoot": 2.0}}}, "problem.limits"),
        (
            {"problem": {"structure": 1, "objectives": ["J", "shaft_torque_peak"]}},
            "problem.objectives",
        ),
        ({"experiment": {**EXPERIMENT, "Ts": 0.5}}, "experiment"),
        ({"experiment": {**EXPERIMENT, "load_time": 100.0}}, "experiment.load_time"),
        ({"experiment": {**EXPERIMENT, "load_time": 0.4}}, "experiment.load_time"),
        ({"experiment": {**EXPERIMENT, "load": 0.0, "load_time": 0.4}}, "experiment.load_time"),
        ({"limits": {"torque_peak": 3.0}}, "shaft_torque_peak"),
        ({"max_experiments": 0}, "max_experiments"),
    ],
)
def test_a_bad_creation_names_the_field(
    client: TestClient, change: dict[str, Any], where: str
) -> None:
    response = client.post(
        API, json=creation(**change), headers={"Authorization": f"Bearer {WRITE_TOKEN}"}
    )
    problem = assert_problem(response, 422)
    assert where in problem["detail"]


def test_an_unknown_study_or_trial_is_404(client: TestClient) -> None:
    assert_problem(client.get(f"{API}/999"), 404)
    study = create(client)
    auth = bearer(study["bench_token"])
    assert_problem(
        client.post(
            f"{API}/{study['id']}/trials/999/extend", json={"client_id": "a"}, headers=auth
        ),
        404,
    )


def test_extend_fail_and_abandon(client: TestClient) -> None:
    study = create(client)
    url, auth = f"{API}/{study['id']}", bearer(study["bench_token"])
    trial = client.post(f"{url}/suggest", json={"client_id": "a"}, headers=auth).json()["trial"]
    turl = f"{url}/trials/{trial['id']}"
    extended = client.post(f"{turl}/extend", json={"client_id": "a"}, headers=auth)
    assert extended.status_code == 200
    assert extended.json()["trial"]["lease_expires_at"] >= trial["lease_expires_at"]
    assert_problem(client.post(f"{turl}/extend", json={"client_id": "b"}, headers=auth), 409)
    failed = client.post(f"{turl}/fail", json={"client_id": "a", "error": "e-stop"}, headers=auth)
    assert failed.status_code == 200 and failed.json()["status"] == "pending"
    assert "e-stop" in failed.json()["error"]
    again = client.post(f"{url}/suggest", json={"client_id": "b"}, headers=auth).json()["trial"]
    assert again["id"] == trial["id"] and again["gains"] == trial["gains"]
    abandoned = client.post(f"{turl}/abandon", json={"client_id": "b"}, headers=auth)
    assert abandoned.status_code == 200 and abandoned.json()["status"] == "abandoned"
    after = client.post(f"{url}/suggest", json={"client_id": "b"}, headers=auth).json()
    assert after == {"trial": None, "done": True, "reason": after["reason"]}
    assert "abandoned" in after["reason"]
    assert_problem(client.post(f"{turl}/fail", json={"client_id": "b"}, headers=auth), 409)
