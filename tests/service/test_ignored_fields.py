"""A field of ``POST /simulate`` or ``POST /poles`` that would do nothing is a 422 naming it — it
was answered 200 as if it acted: a load step given at or after the horizon's last sample (the
response had none), ``delay: "transport"`` on Structures 1 and 2 (only Structure 3 has F(s)), an
observer with ``ideal_feedback`` (no observer runs). The CLI refuses the same
(tests/cli/test_ignored_options.py)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from drivetune.jobs.settings import JobSettings
from drivetune.service.api import create_app
from drivetune.service.settings import ServiceSettings
from tests.helpers.service import API, GAINS, assert_problem

S3_TRANSPORT = {"kp": 30.0, "ki": 155.0, "k1": 0.17, "k7": 0.001, "td": 0.01}


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    url = f"sqlite:///{tmp_path_factory.mktemp('ignored') / 'api.sqlite'}"
    app = create_app(
        url, job_settings=JobSettings(), service_settings=ServiceSettings(api_token=None)
    )
    with TestClient(app, raise_server_exceptions=False) as test_client:
        yield test_client


def simulate(client: TestClient, **fields: Any) -> Any:
    body = {"structure": 1, "gains": GAINS[1], "max_points": 10, **fields}
    return client.post(f"{API}/simulate", json=body)


def poles(client: TestClient, **fields: Any) -> Any:
    body = {"structure": 1, "gains": GAINS[1], "t2_scales": [1.0], **fields}
    return client.post(f"{API}/poles", json=body)


def assert_refused(answer: Any, loc: list[str], words: str) -> None:
    problem = assert_problem(answer, 422)
    assert problem["errors"][0]["loc"] == ["body", *loc], problem
    assert words in problem["errors"][0]["msg"], problem
    assert problem["detail"].startswith(".".join(["body", *loc])), problem


def test_a_load_step_after_the_horizon_is_refused(client: TestClient) -> None:
    late = {"horizon": 0.1, "load": 1.0, "load_time": 0.1}
    assert_refused(simulate(client, scenario=late), ["scenario", "load_time"], "never act")


def test_a_horizon_cut_short_or_no_load_still_runs(client: TestClient) -> None:
    short = simulate(client, scenario={"horizon": 0.1})  # the default load step at 1 s
    assert short.status_code == 200, short.text
    assert short.json()["load_time"] is None  # it said 0.1, the horizon, with no load step
    no_load = simulate(client, scenario={"horizon": 0.1, "load": 0.0, "load_time": 0.5})
    assert no_load.status_code == 200, no_load.text
    inside = simulate(client, scenario={"horizon": 0.1, "load_time": 0.05})
    assert inside.status_code == 200, inside.text
    assert inside.json()["load"][-1] == 1.0 and inside.json()["load_time"] == 0.05


@pytest.mark.parametrize("route", [simulate, poles])
@pytest.mark.parametrize("structure", [1, 2])
def test_transport_delay_without_f_of_s_is_refused(
    client: TestClient, route: Any, structure: int
) -> None:
    gains = GAINS[1] if structure == 1 else {"kp": 30.0, "ki": 155.0, "k1": 0.17, "k7": 0.001}
    answer = route(client, structure=structure, gains=gains, delay="transport")
    assert_refused(answer, ["delay"], f"only Structure 3 has F(s) (this is Structure {structure})")


@pytest.mark.parametrize("route", [simulate, poles])
def test_an_observer_with_ideal_feedback_is_refused(client: TestClient, route: Any) -> None:
    answer = route(client, ideal_feedback=True, observer={"omega": 5.0})
    assert_refused(answer, ["observer"], "no observer runs with ideal feedback")


@pytest.mark.parametrize("route", [simulate, poles])
def test_the_same_fields_where_they_act_still_run(client: TestClient, route: Any) -> None:
    for fields in (
        {"structure": 3, "gains": S3_TRANSPORT, "delay": "transport"},
        {"delay": "lag"},  # the default, said aloud
        {"ideal_feedback": True},
        {"ideal_feedback": False, "observer": {"omega": 5.0}},
    ):
        answer = route(client, **fields)
        assert answer.status_code == 200, (fields, answer.text)
