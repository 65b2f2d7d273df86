"""Errors are RFC 9457 problem+json, never a traceback; bad studies are refused before any write."""

from __future__ import annotations

import json
from collections.abc import Iterator

import pytest
from fastapi import APIRouter, FastAPI
from fastapi.testclient import TestClient

from drivetune.jobs.settings import JobSettings
from drivetune.service.api import create_app
from drivetune.service.settings import ServiceSettings
from tests.helpers.service import API, assert_problem, count_rows
from tests.helpers.specs import study_spec

PROBLEM_JSON = "application/problem+json"


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"runs": 51}, "runs"),  # over DRIVETUNE_MAX_RUNS of the fixture (50)
        ({"budget": {"max_evals": 100_001}}, "max_evals"),
        ({"runs": 50, "budget": {"max_evals": 10_001}}, "exceeds"),  # total cost 500,050
        ({"runs": 0}, "runs"),
        ({"surprise": 1}, "surprise"),
        ({"optimizer": {"name": "simulated_annealing"}}, "unknown optimiser"),
        ({"optimizer": {"name": "pso", "config": {"swarm": 3}}}, "unknown key"),
        ({"optimizer": {"name": "pso", "config": {"population": 1}}}, "population"),
        (
            {"optimizer": {"name": "pso", "config": {"population": 20_000}}},
            "optimizer.config.population: must be <= 10000",
        ),
        ({"budget": {"max_evals": 5}}, "smaller than one population"),
        ({"problem": {"structure": 4}}, "structure"),
        ({"problem": {"structure": 1, "bounds": {"kp": [10, 5]}}}, "bounds.kp"),
        ({"problem": {"structure": 1, "bounds": {"kp": [0, 5000]}}}, "bounds.kp"),
        ({"problem": {"structure": 1, "bounds": {"k7": [0, 1]}}}, "bounds.k7"),
        ({"problem": {"structure": 1, "plant": {"T1": -1}}}, "plant.T1"),
        ({"problem": {"structure": 1, "plant": "heavy"}}, "problem"),
        ({"problem": {"structure": 1, "colour": "red"}}, "colour"),
        ({"name": "bad\x00name"}, "NUL"),
        ({"seed": -1}, "seed"),
    ],
)
def test_bad_studies_are_refused_before_anything_is_written(
    client: TestClient, db_url: str, change: dict, field: str
) -> None:
    response = client.post(f"{API}/studies", json={**study_spec(), **change})
    body = assert_problem(response, 422)
    assert field in body["detail"] or any(field in str(e["loc"]) for e in body.get("errors", []))
    assert count_rows(db_url) == (0, 0)


def test_an_oversized_study_is_a_422_problem_naming_the_limit(
    client: TestClient, db_url: str
) -> None:
    response = client.post(
        f"{API}/studies", json=study_spec(runs=50, budget={"max_evals": 100_000})
    )
    body = assert_problem(response, 422)
    assert "DRIVETUNE_MAX_TOTAL_EVALS" in body["detail"]
    assert body["errors"][0]["loc"][0] == "body"
    assert body["instance"] == f"{API}/studies"
    assert count_rows(db_url) == (0, 0)


def test_malformed_json_and_wrong_types_are_validation_problems(client: TestClient) -> None:
    raw = client.post(
        f"{API}/studies", content=b"{not json", headers={"Content-Type": "application/json"}
    )
    assert assert_problem(raw, 422)["type"].endswith("validation")
    typed = client.post(f"{API}/studies", json={**study_spec(), "runs": "many"})
    errors = assert_problem(typed, 422)["errors"]
    assert ["body", "runs"] in [e["loc"] for e in errors]
    assert all(set(e) == {"loc", "msg", "type"} for e in errors)  # the input is never echoed


@pytest.mark.parametrize(
    ("text", "loc", "words"),
    [
        ('{"structure":1,"plant":{"T1":NaN}}', ["body", "problem", "plant", "T1"], "finite"),
        (
            '{"structure":1,"bounds":{"kp":[0,1e999]}}',
            ["body", "problem", "bounds", "kp", 1],
            "inf",
        ),
        ('{"structure":7}', ["body", "problem", "structure"], "must be 1, 2 or 3"),
    ],
    ids=["nan", "overflow", "structure"],
)
def test_a_fault_inside_the_problem_is_located_where_it_is(
    client: TestClient, db_url: str, text: str, loc: list[str], words: str
) -> None:
    """A non-finite number deep in ``problem`` (or its structure) is named by its own path from
    the body, as pydantic locates every other field of the request (``body.seed``) — it was
    located only as ``body.problem``, with pydantic's ``Value error,`` and the serialiser's words
    ("Out of range float values are not JSON compliant"); list indices are numbers."""
    spec = '{"optimizer":{"name":"random"},"budget":{"max_evals":100},"runs":1,"problem":'
    response = client.post(
        f"{API}/studies", content=spec + text + "}", headers={"Content-Type": "application/json"}
    )
    body = assert_problem(response, 422)
    assert body["errors"][0]["loc"] == loc, body
    assert body["detail"].startswith(".".join(map(str, loc)) + ": "), body
    assert words in body["detail"] and "Value error" not in body["detail"], body
    assert "JSON compliant" not in body["detail"], body
    assert count_rows(db_url) == (0, 0)


def test_every_error_of_one_response_is_located_from_the_same_root(client: TestClient) -> None:
    spec = {**study_spec(), "problem": {"structure": 7}, "seed": -1}
    errors = assert_problem(client.post(f"{API}/studies", json=spec), 422)["errors"]
    assert {e["loc"][0] for e in errors} == {"body"} and len(errors) == 2, errors


@pytest.mark.parametrize(
    ("studies", "words"),
    [
        ("1", "give 2 to 10 ids"),
        ("1,2,3,4,5,6,7,8,9,10,11", "give 2 to 10 ids"),
        ("1,x", "'x' is not a study id"),
        ("1,,2", "'' is not a study id"),
        ("1,0", "ids must lie in [1,"),
        ("1,1", "each study may be listed once"),
    ],
)
def test_compare_says_what_is_wrong_with_its_study_list(
    client: TestClient, studies: str, words: str
) -> None:
    """In words, not the query's pattern (it answered ``String should match pattern
    '^[1-9][0-9]{0,9}…'``)."""
    body = assert_problem(client.get(f"{API}/compare", params={"studies": studies}), 422)
    assert body["detail"].startswith("studies: ") and words in body["detail"], body
    assert "pattern" not in body["detail"]


def test_path_and_query_validation(client: TestClient) -> None:
    assert_problem(client.get(f"{API}/studies/0"), 422)
    assert_problem(client.get(f"{API}/studies/abc"), 422)
    assert_problem(client.get(f"{API}/studies/{2**70}"), 422)
    assert_problem(client.get(f"{API}/runs/{2**31}"), 422)  # ids are 32-bit columns
    assert client.get(f"{API}/runs/{2**31 - 1}").status_code == 404
    assert_problem(client.get(f"{API}/studies", params={"status": "sleeping"}), 422)
    assert_problem(client.get(f"{API}/studies", params={"limit": 1000}), 422)
    assert_problem(client.get(f"{API}/studies", params={"cursor": "bm90LWEtY3Vyc29y"}), 422)
    assert_problem(client.get(f"{API}/leaderboard"), 422)
    assert_problem(client.get(f"{API}/leaderboard", params={"structure": 1, "problem": "x"}), 422)
    assert_problem(client.get(f"{API}/compare", params={"studies": "1,1"}), 422)


def test_not_found_and_method_not_allowed(client: TestClient) -> None:
    body = assert_problem(client.get("/no/such/page"), 404)
    assert body["type"] == "about:blank" and body["title"] == "Not Found"
    assert (
        assert_problem(client.get(f"{API}/studies/42"), 404)["detail"] == "study 42 does not exist"
    )
    assert_problem(client.get(f"{API}/runs/42"), 404)
    assert_problem(client.delete(f"{API}/studies"), 405)


def test_idempotency_key_reused_with_another_body_is_a_409(client: TestClient) -> None:
    headers = {"Idempotency-Key": "key-1"}
    first = client.post(f"{API}/studies", json=study_spec(seed=1), headers=headers)
    assert first.status_code == 202
    again = client.post(f"{API}/studies", json=study_spec(seed=1), headers=headers)
    assert again.status_code == 202 and again.json()["id"] == first.json()["id"]
    assert again.headers["idempotent-replayed"] == "true"
    body = assert_problem(
        client.post(f"{API}/studies", json=study_spec(seed=2), headers=headers), 409
    )
    assert body["type"].endswith("idempotency-key-reused")
    assert_problem(
        client.post(f"{API}/studies", json=study_spec(), headers={"Idempotency-Key": "a b"}), 422
    )


@pytest.fixture
def small_body_client(sqlite_url: str) -> Iterator[TestClient]:
    app = create_app(
        sqlite_url,
        job_settings=JobSettings(),
        service_settings=ServiceSettings(max_body_bytes=2048),
    )
    with TestClient(app, raise_server_exceptions=False) as client:
        yield client


def test_oversized_bodies_are_413_problems(small_body_client: TestClient, sqlite_url: str) -> None:
    big = {**study_spec(), "name": "x" * 100, "problem": {"structure": 1, "pad": "y" * 5000}}
    body = assert_problem(small_body_client.post(f"{API}/studies", json=big), 413)
    assert "2048" in body["detail"]

    def chunks() -> Iterator[bytes]:  # no Content-Length: counted as it arrives
        yield b'{"problem": {"structure": 1, "pad": "'
        for _ in range(10):
            yield b"z" * 500
        yield b'"}}'

    streamed = small_body_client.post(
        f"{API}/studies", content=chunks(), headers={"Content-Type": "application/json"}
    )
    assert_problem(streamed, 413)
    assert count_rows(sqlite_url) == (0, 0)


def _broken_app(sqlite_url: str) -> FastAPI:
    app = create_app(sqlite_url, job_settings=JobSettings(), service_settings=ServiceSettings())
    router = APIRouter()

    @router.get("/boom")
    def boom() -> dict:
        raise RuntimeError("secret internal detail at /srv/drivetune/file.py line 12")

    app.include_router(router)
    return app


def test_an_unexpected_error_is_a_500_problem_without_a_traceback(sqlite_url: str) -> None:
    with TestClient(_broken_app(sqlite_url), raise_server_exceptions=False) as client:
        response = client.get("/boom")
    body = assert_problem(response, 500)
    assert body["detail"] == "an internal error occurred"
    assert "secret" not in response.text and "RuntimeError" not in response.text


def test_readyz_is_a_503_problem_before_migrations(tmp_path) -> None:
    url = f"sqlite:///{tmp_path / 'empty.sqlite'}"
    app = create_app(url, job_settings=JobSettings(), service_settings=ServiceSettings())
    with TestClient(app, raise_server_exceptions=False) as client:
        assert client.get("/healthz").status_code == 200
        body = assert_problem(client.get("/readyz"), 503)
        assert "drivetune migrate" in body["detail"]


def test_an_oversized_simulation_is_a_422_problem_from_the_mapping_table(sqlite_url: str) -> None:
    app = create_app(
        sqlite_url,
        job_settings=JobSettings(),
        service_settings=ServiceSettings(simulate_max_samples=100),
    )
    gains = {"kp": 30.0, "ki": 155.1, "k1": 3.0, "k4": 0.2}
    with TestClient(app, raise_server_exceptions=False) as client:
        response = client.post(f"{API}/simulate", json={"structure": 1, "gains": gains})
    body = assert_problem(response, 422)
    assert body["type"] == "urn:drivetune:problem:simulation-too-large"
    assert "100" in body["detail"]


def test_a_huge_bad_value_is_not_echoed_whole(client: TestClient, db_url: str) -> None:
    # a 20,000-character value came back whole in the detail and the errors: a 40 KB answer
    spec = study_spec()
    spec["problem"] = {**spec["problem"], "error": "x" * 20_000}
    body = assert_problem(client.post(f"{API}/studies", json=spec), 422)
    assert len(json.dumps(body)) < 4_000
    assert body["detail"].startswith("problem.error: must be 'abs' or 'squared', got 'xxx")
    assert "(cut from 20034 characters)" in body["detail"]
    assert count_rows(db_url) == (0, 0)
