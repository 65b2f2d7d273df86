"""``POST /api/v1/studies`` and ``tune --problem FILE`` accept and refuse the same problem and
optimiser-config values as the engine and the optimisers themselves (issue 25: one source for
every input rule), field by field; a refusal names the field as data (``errors[0].loc``) and
the CLI's one line names it too."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from drivetune.engine import EngineError
from drivetune.engine.parameters import FIELD_RANGES, INTEGER_FIELDS
from drivetune.engine.problem import Problem
from drivetune.optimizers import MAX_POPULATION, REGISTRY, OptimizerError, get_optimizer
from tests.helpers.cli import run_cli
from tests.helpers.descriptions import counting_descriptions
from tests.helpers.service import API, assert_problem

#: A short experiment (0.1 s) every problem field's value is tried on, with a rated speed so
#: that an encoder can be switched on alone; Ts that both ends of the horizon's range admit.
BASE: dict[str, dict[str, Any]] = {
    "scenario": {"horizon": 0.1, "load_time": 0.05, "rated_speed": 157.08},
}
PER_FIELD: dict[str, dict[str, Any]] = {"scenario.horizon": {"Ts": 1e-4}}
PROBLEM_FIELDS = sorted(key for key in FIELD_RANGES if key.split(".")[0] in ("plant", "scenario"))


def problem_candidates(key: str) -> list[Any]:
    """Both ends of the field's range, just beyond them, and wrong types."""
    low, high = FIELD_RANGES[key]
    if key in INTEGER_FIELDS:
        return [int(low), int(high), int(low) - 1, int(high) + 1, 1.5, "1", True]
    step = max(abs(low), abs(high), 1.0) * 1e-9
    return [low, high, low - step, high + step, "0.5", True]


def problem_with(key: str, value: Any) -> dict[str, Any]:
    group, name = key.split(".")
    problem: dict[str, Any] = {"structure": 1, **{g: dict(v) for g, v in BASE.items()}}
    problem.setdefault(group, {}).update({**PER_FIELD.get(key, {}), name: value})
    return problem


def engine_refusal(problem: dict[str, Any]) -> EngineError | None:
    """The engine's own refusal of ``problem`` (None: it accepts it)."""
    try:
        Problem.from_dict(dict(problem))
    except EngineError as exc:
        return exc
    return None


def study(
    problem: dict[str, Any], optimizer: str = "pso", budget: int = 100, **config: Any
) -> dict[str, Any]:
    """One run; the budget keeps every accepted study under the service tests' sample limit
    (``max_total_samples``, the jobs layer's own rule, which no engine field reaches here)."""
    return {
        "problem": problem,
        "optimizer": {"name": optimizer, "config": config},
        "budget": {"max_evals": budget},
        "runs": 1,
    }


def config_candidates(optimizer: str) -> Iterator[tuple[str, Any]]:
    """Every numeric config field at and beyond its declared limits (from its JSON schema)."""
    schema = get_optimizer(optimizer).config_class.json_schema()["properties"]
    for key, prop in sorted(schema.items()):
        if prop.get("type") not in ("integer", "number"):
            continue
        for limit, outside in (
            ("minimum", -1),
            ("maximum", +1),
            ("exclusiveMinimum", -1),
            ("exclusiveMaximum", +1),
        ):
            if limit not in prop:
                continue
            bound = prop[limit]
            step = 1 if prop["type"] == "integer" else max(abs(bound), 1.0) * 1e-9
            yield key, bound
            yield key, bound + outside * step


def optimizer_refusal(optimizer: str, key: str, value: Any) -> OptimizerError | None:
    """The optimiser's own refusal of ``{key: value}`` (None: it accepts it)."""
    try:
        get_optimizer(optimizer).config_class.parse({key: value})
    except OptimizerError as exc:
        return exc
    return None


@pytest.mark.parametrize("key", PROBLEM_FIELDS)
def test_a_study_and_the_engine_accept_and_refuse_the_same_problem_values(
    client: TestClient, key: str
) -> None:
    for value in problem_candidates(key):
        problem = problem_with(key, value)
        answer = client.post(f"{API}/studies", json=study(problem))
        refusal = engine_refusal(problem)
        if refusal is None:
            assert answer.status_code == 202, (key, value, answer.text)
        else:
            body = assert_problem(answer, 422)
            expected = {"loc": ["problem", *refusal.field.split(".")], "msg": refusal.detail}
            assert {k: body["errors"][0][k] for k in expected} == expected, (key, value)
            assert body["detail"] == f"problem.{refusal}"


@pytest.mark.parametrize("optimizer", sorted(REGISTRY))
def test_a_study_and_the_optimiser_accept_and_refuse_the_same_config_values(
    client: TestClient, optimizer: str
) -> None:
    problem: dict[str, Any] = {"structure": 1, **BASE}
    if get_optimizer(optimizer).multi_objective:
        problem["objectives"] = ["J", "torque_peak"]
    budget = MAX_POPULATION  # at least any population a config may have
    for key, value in config_candidates(optimizer):
        request = study(problem, optimizer, budget, **{key: value})
        answer = client.post(f"{API}/studies", json=request)
        refusal = optimizer_refusal(optimizer, key, value)
        if refusal is None:
            assert answer.status_code == 202, (optimizer, key, value, answer.text)
        else:
            body = assert_problem(answer, 422)
            loc = ["optimizer", "config", *refusal.field.split(".")]
            assert body["errors"][0]["loc"] == loc, (optimizer, key, value, body)
            assert body["errors"][0]["msg"] == refusal.detail


@pytest.mark.parametrize("key", PROBLEM_FIELDS)
def test_tune_refuses_the_values_the_engine_refuses_in_one_line_naming_the_field(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, key: str
) -> None:
    refusals = [(v, engine_refusal(problem_with(key, v))) for v in problem_candidates(key)]
    assert any(refusal is not None for _, refusal in refusals)
    for value, refusal in refusals:
        if refusal is None:
            continue
        path = tmp_path / "problem.json"
        path.write_text(json.dumps(problem_with(key, value)))
        code, out, err = run_cli(capsys, "tune", "--budget", "50", "--problem", str(path))
        assert code == 2 and out == "", (key, value, err)
        assert err.strip() == f"drivetune tune: error: --problem: {path}: problem.{refusal}"


def test_a_submitted_study_has_its_problem_described_once(
    client: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = counting_descriptions(monkeypatch)
    answer = client.post(f"{API}/studies", json=study({"structure": 3, "plant": {"T2n": 0.5}}))
    assert answer.status_code == 202, answer.text
    assert len(calls) == 1
