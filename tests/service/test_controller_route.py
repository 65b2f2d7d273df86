"""``GET /studies/{id}/runs/{run_id}/controller`` on SQLite and PostgreSQL."""

from __future__ import annotations

import dataclasses
import io
import json
import zipfile

from fastapi.testclient import TestClient

from drivetune.engine import Problem
from drivetune.export.description import UNSTABLE_WARNING
from drivetune.jobs.db import make_engine
from drivetune.jobs.queue import JobQueue
from tests.helpers.service import API, finish_runs, ranked_outcome
from tests.helpers.specs import study_spec

PROBLEM_JSON = "application/problem+json"


def _study_with_runs(client: TestClient, db_url: str, structure: int = 1) -> tuple[int, list]:
    spec = study_spec(structure, runs=3)
    study = client.post(f"{API}/studies", json=spec).json()
    finish_runs(db_url, [0.4, 0.2], structure=structure)
    runs = client.get(f"{API}/studies/{study['id']}/runs").json()["items"]
    return study["id"], runs


def test_json_controller_of_a_run(client: TestClient, db_url: str) -> None:
    study_id, runs = _study_with_runs(client, db_url)
    url = f"{API}/studies/{study_id}/runs/{runs[1]['id']}/controller"
    response = client.get(url)
    assert response.status_code == 200
    assert response.headers["content-type"] == "application/json"
    assert 'filename="drivetune_ctrl.json"' in response.headers["content-disposition"]
    doc = response.json()
    assert {k: v["value"] for k, v in doc["gains"].items()} == runs[1]["gains"]
    assert doc["problem_hash"] == Problem(structure=1).problem_hash()
    assert doc["source"]["study"] == str(study_id) and doc["source"]["run"] == "2"
    assert doc["observer"]["discretisation"] == "zoh"
    euler = client.get(url, params={"observer": "euler", "ts": 0.001}).json()
    assert euler["observer"]["discretisation"] == "euler"
    assert euler["sample_time"]["value"] == 0.001


def test_c_controller_as_a_zip_or_one_file(client: TestClient, db_url: str) -> None:
    study_id, runs = _study_with_runs(client, db_url, structure=3)
    url = f"{API}/studies/{study_id}/runs/{runs[0]['id']}/controller"
    response = client.get(url, params={"format": "c", "float": "float"})
    assert response.status_code == 200
    assert response.headers["content-type"] == "application/zip"
    assert f"drivetune-study-{study_id}-run-1-c.zip" in response.headers["content-disposition"]
    with zipfile.ZipFile(io.BytesIO(response.content)) as archive:
        assert sorted(archive.namelist()) == ["drivetune_ctrl.c", "drivetune_ctrl.h"]
        header = archive.read("drivetune_ctrl.h").decode()
    assert "typedef float drivetune_real;" in header
    again = client.get(url, params={"format": "c", "float": "float"})
    assert again.content == response.content  # deterministic bytes
    source = client.get(url, params={"format": "c", "file": "source"})
    assert source.headers["content-type"].startswith("text/x-c")
    assert source.text.startswith("/*\n * drivetune_ctrl.c:")
    assert "LAG_A" in source.text
    only_header = client.get(url, params={"format": "c", "file": "header"})
    assert "typedef double drivetune_real;" in only_header.text


def test_python_controller(client: TestClient, db_url: str) -> None:
    study_id, runs = _study_with_runs(client, db_url)
    response = client.get(
        f"{API}/studies/{study_id}/runs/{runs[0]['id']}/controller", params={"format": "python"}
    )
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/x-python")
    namespace: dict = {}
    exec(compile(response.text, "drivetune_ctrl.py", "exec"), namespace)
    state = namespace["init"]()
    assert namespace["step"](state, 0.0, 1.0) > 0.0


def test_errors_are_problems(client: TestClient, db_url: str) -> None:
    study_id, runs = _study_with_runs(client, db_url)
    other = client.post(f"{API}/studies", json=study_spec(runs=1)).json()["id"]
    cases = [
        # the path takes a run's id, not its Table 1 number: the message says which it is
        (f"{API}/studies/{other}/runs/{runs[0]['id']}/controller", {}, 404,
         f"has no run of id {runs[0]['id']} (a run's id, as GET /studies/{other}/runs lists"),
        (f"{API}/studies/999/runs/{runs[0]['id']}/controller", {}, 404, "does not exist"),
        (f"{API}/studies/{study_id}/runs/{runs[2]['id']}/controller", {}, 409, "is queued"),
        (f"{API}/studies/{study_id}/runs/{runs[0]['id']}/controller", {"format": "rust"}, 422, ""),
        (f"{API}/studies/{study_id}/runs/{runs[0]['id']}/controller", {"float": "float"}, 422,
         "only with format=c"),
        (f"{API}/studies/{study_id}/runs/{runs[0]['id']}/controller", {"ts": 0}, 422, ""),
        (f"{API}/studies/{study_id}/runs/{runs[0]['id']}/controller", {"ts": "nan"}, 422, ""),
        (f"{API}/studies/{study_id}/runs/{runs[0]['id']}/controller", {"ts": 5e-324}, 422, ""),
        (f"{API}/studies/{study_id}/runs/{runs[0]['id']}/controller", {"ts": 0.2}, 422, ""),
    ]  # fmt: skip
    for url, params, status, detail in cases:
        response = client.get(url, params=params)
        assert response.status_code == status, (url, params, response.text)
        assert response.headers["content-type"] == PROBLEM_JSON
        body = json.loads(response.text)
        assert body["status"] == status and detail in body["detail"]


def test_a_stored_unstable_run_exports_with_the_warning(client: TestClient, db_url: str) -> None:
    study = client.post(f"{API}/studies", json=study_spec(runs=1)).json()
    engine = make_engine(db_url)
    try:
        queue = JobQueue(engine)
        lease = queue.claim("test-worker")
        assert lease is not None
        outcome = dataclasses.replace(ranked_outcome(lease, 0.5), stable=False)
        assert queue.finish(lease, outcome)
    finally:
        engine.dispose()
    (run,) = client.get(f"{API}/studies/{study['id']}/runs").json()["items"]
    response = client.get(f"{API}/studies/{study['id']}/runs/{run['id']}/controller")
    assert response.status_code == 200, response.text
    doc = response.json()
    assert doc["stable"] is False and doc["warning"] == UNSTABLE_WARNING


def test_fmu_controller(client: TestClient, db_url: str, tmp_path) -> None:
    from drivetune.export.fmi import validate

    study_id, runs = _study_with_runs(client, db_url, structure=3)
    url = f"{API}/studies/{study_id}/runs/{runs[0]['id']}/controller"
    response = client.get(url, params={"format": "fmu"})
    assert response.status_code == 200
    assert response.headers["content-type"] == "application/octet-stream"
    assert (
        f"drivetune-study-{study_id}-run-1-drivetune_ctrl.fmu"
        in (response.headers["content-disposition"])
    )
    path = tmp_path / "ctrl.fmu"
    path.write_bytes(response.content)
    assert validate(path) == []
    with zipfile.ZipFile(io.BytesIO(response.content)) as archive:
        description = archive.read("modelDescription.xml").decode()
    gains = runs[0]["gains"]
    assert f'<Real unit="1" start="{gains["kp"]!r}"/>' in description
    assert client.get(url, params={"format": "fmu"}).content == response.content
    refused = client.get(url, params={"format": "fmu", "float": "float"})
    assert refused.status_code == 422 and refused.headers["content-type"] == PROBLEM_JSON
