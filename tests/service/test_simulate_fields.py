"""``POST /simulate`` takes every field of the engine's plant, scenario and observer, the bench's
imperfections included (issue 21; issue 25: one source for the ranges), and the API and the
engine accept and refuse the same values for each: at and just beyond both ends of
``FIELD_RANGES``, non-integers for the integer fields, text and booleans."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient
from pydantic import ValidationError

from drivetune.engine import EngineError, Observer, Plant, Scenario
from drivetune.engine.parameters import FIELD_RANGES, INTEGER_FIELDS, MAX_NOISE_SEED
from drivetune.jobs.settings import JobSettings
from drivetune.service.api import create_app
from drivetune.service.api.schemas.simulate import SimulateIn
from drivetune.service.settings import ServiceSettings
from tests.helpers.service import API, GAINS, assert_problem

OWNERS = {"plant": Plant, "scenario": Scenario, "observer": Observer}
#: A short experiment every field's value is tried on (0.1 s: 200 samples at the default Ts),
#: with a rated speed so that an encoder can be switched on alone.
BASE: dict[str, dict[str, Any]] = {
    "scenario": {"horizon": 0.1, "load_time": 0.05, "rated_speed": 157.08},
}
#: For the horizon itself, a Ts that both ends of its range admit (Ts ≤ horizon/10 is the
#: engine's own cross-field rule, which the API meets through the engine). For the horizon and
#: the load time, no load: the API refuses a load step given after the horizon's last sample,
#: a cross-field rule of its own (tests/service/test_ignored_fields.py), which the ends of these
#: two ranges would meet.
PER_FIELD: dict[str, dict[str, Any]] = {
    "scenario.horizon": {"Ts": 1e-4, "load": 0.0},
    "scenario.load_time": {"load": 0.0},
}
FIELDS = sorted({*FIELD_RANGES, "scenario.noise_seed"})


def candidates(key: str) -> list[Any]:
    """The values tried for field ``key``: both ends, just beyond them, and wrong types."""
    if key == "scenario.noise_seed":
        return [0, MAX_NOISE_SEED, -1, MAX_NOISE_SEED + 1, 1.5, "1", True]
    low, high = FIELD_RANGES[key]
    if key in INTEGER_FIELDS:
        return [int(low), int(high), int(low) - 1, int(high) + 1, 1.0, "1", True]
    step = max(abs(low), abs(high), 1.0) * 1e-9
    return [low, high, low - step, high + step, "0.5", True, (low + high) / 2]


def engine_accepts(key: str, value: Any) -> bool:
    group, name = key.split(".")
    values = {**BASE.get(group, {}), **PER_FIELD.get(key, {}), name: value}
    try:
        OWNERS[group](**values)
    except EngineError:
        return False
    return True


def body(key: str, value: Any) -> dict[str, Any]:
    group, name = key.split(".")
    request: dict[str, Any] = {"structure": 1, "gains": GAINS[1], "max_points": 10}
    for part, values in BASE.items():
        request[part] = dict(values)
    request.setdefault(group, {}).update({**PER_FIELD.get(key, {}), name: value})
    return request


def in_range(key: str, value: Any) -> bool:
    """Whether ``value`` is a number of the field's kind inside its range (no cross-field rule)."""
    if isinstance(value, bool) or isinstance(value, str):
        return False
    if key == "scenario.noise_seed" or key in INTEGER_FIELDS:
        if not isinstance(value, int):
            return False
    low, high = (0, MAX_NOISE_SEED) if key == "scenario.noise_seed" else FIELD_RANGES[key]
    return low <= value <= high


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    url = f"sqlite:///{tmp_path_factory.mktemp('simulate') / 'api.sqlite'}"
    settings = ServiceSettings(api_token=None)
    app = create_app(url, job_settings=JobSettings(), service_settings=settings)
    with TestClient(app, raise_server_exceptions=False) as test_client:
        yield test_client


def test_every_engine_field_is_a_field_of_the_api() -> None:
    schema = SimulateIn.model_json_schema()["$defs"]
    for key in FIELDS:
        group, name = key.split(".")
        field = schema[f"{group.capitalize()}In"]["properties"][name]
        assert field["default"] == OWNERS[group].__dataclass_fields__[name].default, key
        if key in FIELD_RANGES:
            assert (field["minimum"], field["maximum"]) == FIELD_RANGES[key], key


@pytest.mark.parametrize("key", FIELDS)
def test_the_schema_takes_exactly_the_engines_range(key: str) -> None:
    for value in candidates(key):
        try:
            SimulateIn.model_validate(body(key, value))
        except ValidationError:
            accepted = False
        else:
            accepted = True
        assert accepted == in_range(key, value), (key, value)


@pytest.mark.parametrize("key", FIELDS)
def test_the_api_and_the_engine_accept_and_refuse_the_same_values(
    client: TestClient, key: str
) -> None:
    for value in candidates(key):
        answer = client.post(f"{API}/simulate", json=body(key, value))
        if engine_accepts(key, value):
            assert answer.status_code == 200, (key, value, answer.text)
        else:
            problem = assert_problem(answer, 422)
            text = str(problem["detail"]) + str(problem.get("errors") or "")
            assert key.split(".")[1] in text, (key, value, text)


def test_the_bench_fields_change_the_response(client: TestClient) -> None:
    plain = client.post(f"{API}/simulate", json=body("scenario.encoder_pulses", 0)).json()
    bench = body("scenario.encoder_pulses", 36_000)
    bench["scenario"]["delay_samples"] = 1
    bench["plant"] = {"Dc": 0.05, "b1": 0.01, "c2": 0.02, "Ti": 5e-4}
    answer = client.post(f"{API}/simulate", json=bench)
    assert answer.status_code == 200, answer.text
    assert answer.json()["responses"][0]["omega_load"] != plain["responses"][0]["omega_load"]
