"""Submissions that cannot run are refused naming the field (issue 13): nothing is stored."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import create_engine, update

from drivetune.jobs.models import Study
from drivetune.jobs.spec import parse_spec
from tests.helpers.service import API, assert_problem, count_rows
from tests.helpers.specs import study_spec


@pytest.mark.parametrize(
    ("change", "field", "hint"),
    [
        ({"problem": {"structure": 1, "plant": {"Tc": 1e-300}}}, "plant.Tc", "["),
        ({"problem": {"structure": 1, "plant": {"T1": 1e308}}}, "plant.T1", "["),
        (
            {"problem": {"structure": 1, "scenario": {"load_time": 1e308}}},
            "scenario.load_time",
            "[",
        ),
        ({"problem": {"structure": 1, "observer": {"omega": 1e308}}}, "observer.omega", "["),
        ({"problem": {"structure": 1, "plant": {"T1": "0.2"}}}, "plant.T1", "number"),
        (
            {"problem": {"structure": 1, "scenario": {"horizon": 2.0, "load_time": 2.5}}},
            "scenario.load_time",
            "horizon",
        ),
        (
            {"problem": {"structure": 3, "delay": "transport", "scenario": {"Ts": 1e-5}}},
            "bounds.td",
            "states",
        ),
        ({"runs": True}, "runs", ""),
        ({"seed": "1"}, "seed", ""),
        ({"budget": {"max_evals": "200"}}, "max_evals", ""),
        ({"budget": {"max_evals": True}}, "max_evals", ""),
        # 3 runs × 1,000 evaluations × 40,000 samples × 2 inertias = 2.4e8 > the fixture's 1e8
        (
            {
                "budget": {"max_evals": 1000},
                "problem": {"structure": 1, "scenario": {"horizon": 20}},
            },
            "DRIVETUNE_MAX_TOTAL_SAMPLES",
            "samples",
        ),
    ],
    ids=lambda v: v if isinstance(v, str) and v and v != "[" else None,
)
def test_a_study_that_cannot_run_is_refused_naming_the_field(
    client: TestClient, db_url: str, change: dict, field: str, hint: str
) -> None:
    response = client.post(f"{API}/studies", json={**study_spec(), **change})
    body = assert_problem(response, 422)
    text = body["detail"] + " ".join(str(e) for e in body.get("errors") or [])
    assert field in text
    assert hint in text
    assert count_rows(db_url) == (0, 0)


def test_an_empty_plant_is_the_same_study_as_no_plant(client: TestClient) -> None:
    """The idempotency fingerprint is taken on the canonical problem, not the text."""
    headers = {"Idempotency-Key": "same-study"}
    first = client.post(f"{API}/studies", json=study_spec(), headers=headers)
    assert first.status_code == 202, first.text
    spec = study_spec()
    spec["problem"] = {"structure": 1, "plant": {}, "scenario": {"horizon": 2.0}}
    again = client.post(f"{API}/studies", json=spec, headers=headers)
    assert again.status_code == 202, again.text
    assert again.json()["id"] == first.json()["id"]
    assert again.headers["Idempotent-Replayed"] == "true"
    other = {**study_spec(), "problem": {"structure": 1, "plant": {"Tc": 0.003}}}
    assert client.post(f"{API}/studies", json=other, headers=headers).status_code == 409


def test_optimizer_defaults_spelled_out_are_the_same_study(client: TestClient) -> None:
    """The fingerprint is taken on the canonical optimiser configuration too."""
    headers = {"Idempotency-Key": "same-config"}
    first = client.post(f"{API}/studies", json=study_spec(optimizer="pso"), headers=headers)
    assert first.status_code == 202, first.text
    spelled_out = {"name": "pso", "config": {"population": 30, "velocity_clamp": 0.5}}
    again = client.post(f"{API}/studies", json=study_spec(optimizer=spelled_out), headers=headers)
    assert again.status_code == 202, again.text
    assert again.json()["id"] == first.json()["id"]
    assert again.headers["Idempotent-Replayed"] == "true"
    other = {"name": "pso", "config": {"population": 31}}
    response = client.post(f"{API}/studies", json=study_spec(optimizer=other), headers=headers)
    assert_problem(response, 409)


def test_a_key_stored_by_an_earlier_version_still_replays(client: TestClient, db_url: str) -> None:
    """Studies stored before the canonical fingerprint kept the as-submitted one: a replay of
    the same body matches it (no 409), and a different body still conflicts."""
    headers = {"Idempotency-Key": "old-study"}
    first = client.post(f"{API}/studies", json=study_spec(), headers=headers)
    assert first.status_code == 202, first.text
    as_submitted = parse_spec(study_spec()).fingerprint()
    engine = create_engine(db_url)
    try:
        with engine.begin() as connection:
            changed = connection.execute(
                update(Study)
                .where(Study.id == first.json()["id"])
                .values(request_fingerprint=as_submitted)
            )
            assert changed.rowcount == 1
    finally:
        engine.dispose()
    again = client.post(f"{API}/studies", json=study_spec(), headers=headers)
    assert again.status_code == 202, again.text
    assert again.json()["id"] == first.json()["id"]
    response = client.post(f"{API}/studies", json=study_spec(seed=8), headers=headers)
    assert_problem(response, 409)
