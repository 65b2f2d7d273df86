"""``POST /api/v1/robustness`` against a real ``drivetune serve`` (issue 21, item 4): the same
numbers as ``drivetune robustness --json`` for the same problem file, gains and grid; the grid's
cost capped (422 naming the field and the setting); bad input refused as problem+json naming the
field."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.helpers.cli import run_cli
from tests.helpers.service import GAINS, PROBLEM_JSON
from testsupport.process import ServeProcess

pytestmark = pytest.mark.slow

URL = "/api/v1/robustness"
#: A short scenario (0.6 s: 1200 samples per plant) with a limit the paper's run 5 meets at
#: T2n and breaks at 10·T2n (its peak |ms| grows with the load inertia).
PROBLEM = {
    "structure": 1,
    "scenario": {"horizon": 0.6, "load_time": 0.3},
    "limits": {"shaft_torque_peak": 3.0, "overshoot": 40.0},
}
MAX_SAMPLES = 50_000  # 41 plants of PROBLEM's 1200 samples


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    serve = ServeProcess(
        tmp_path_factory.mktemp("serve"),
        workers=0,
        env={"DRIVETUNE_API_TOKEN": "", "DRIVETUNE_ROBUSTNESS_MAX_SAMPLES": str(MAX_SAMPLES)},
    )
    url = serve.start()
    try:
        yield url
    finally:
        serve.stop()


def post(server: str, **body: Any) -> httpx.Response:
    request = {"problem": PROBLEM, "gains": GAINS[1], **body}
    return httpx.post(server + URL, json=request, timeout=60.0)


def refused(response: httpx.Response) -> str:
    assert response.status_code == 422, response.text
    assert response.headers["content-type"] == PROBLEM_JSON
    assert "Traceback" not in response.text
    problem = response.json()
    return str(problem["detail"]) + json.dumps(problem.get("errors") or [])


def test_the_map_over_http_equals_the_clis(
    server: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    answer = post(server, inertia=[1.0, 5.5, 10.0], tc=[0.5, 1.0])
    assert answer.status_code == 200, answer.text
    mapped = answer.json()
    assert mapped.pop("structure") == 1 and mapped.pop("gains") == GAINS[1]

    problem_file = tmp_path / "problem.json"
    problem_file.write_text(json.dumps(PROBLEM))
    gains = ",".join(f"{name}={value!r}" for name, value in GAINS[1].items())
    code, out, err = run_cli(
        capsys, "robustness", "--problem", str(problem_file), "--gains", gains,
        "--inertia", "1:10:3", "--tc", "0.5:1:2", "--json",
    )  # fmt: skip
    assert code == 0, err
    assert mapped == json.loads(out)  # every grid, value and margin: the same numbers

    assert mapped["inertia"] == [1.0, 5.5, 10.0] and mapped["tc_factor"] == [0.5, 1.0]
    assert mapped["bounds"] == PROBLEM["limits"]
    assert set(mapped["margins"]) == {"shaft_torque_peak", "overshoot"}
    assert len(mapped["limits"]) == 6 and mapped["units"]["overshoot"] == "%"
    peaks = mapped["limits"]["shaft_torque_peak"]
    margins = mapped["margins"]["shaft_torque_peak"]
    for i in range(3):
        for j in range(2):
            assert margins[i][j] == 3.0 - peaks[i][j]
            met = all(mapped["margins"][name][i][j] >= 0.0 for name in mapped["margins"])
            assert mapped["feasible"][i][j] == (mapped["stable"][i][j] and met)
    assert mapped["feasible"][0][1] and not mapped["feasible"][2][1]  # T2n met, 10·T2n broken


def test_the_default_grid_is_the_clis(server: str) -> None:
    answer = post(server)
    assert answer.status_code == 200, answer.text
    mapped = answer.json()
    assert mapped["inertia"] == [1.0, 3.0, 6.0, 10.0] and mapped["tc_factor"] == [0.5, 1.0, 2.0]
    assert [len(row) for row in mapped["J"]] == [3, 3, 3, 3]


def test_an_ideal_feedback_map_is_over_inertia_alone(server: str) -> None:
    # every ideal-feedback map was refused ("scenarios: plant axes are not available", a field
    # nobody gave), so the dashboard's study page of such a study showed an error
    ideal = {**PROBLEM, "ideal_feedback": True}
    answer = post(server, problem=ideal)
    assert answer.status_code == 200, answer.text
    mapped = answer.json()
    assert mapped["tc_factor"] == [1.0] and [len(row) for row in mapped["J"]] == [1, 1, 1, 1]
    assert "tc: with ideal_feedback the map is over inertia alone" in refused(
        post(server, problem=ideal, tc=[0.5, 1.0])
    )


def test_a_grid_over_the_cost_limit_is_refused_naming_the_field(server: str) -> None:
    # 6 × 7 = 42 plants × 1200 samples = 50,400 > 50,000
    detail = refused(post(server, inertia=[1.0 + i for i in range(6)], tc=[1.0] * 7))
    assert detail.startswith("inertia:") and "DRIVETUNE_ROBUSTNESS_MAX_SAMPLES" in detail
    assert post(server, inertia=[1.0 + i for i in range(41)], tc=[1.0]).status_code == 200


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"problem": {"structure": 1, "plant": {"T9": 1.0}}}, "problem.plant"),
        ({"problem": {"structure": 1, "plant": {"c1": 11.0}}}, "plant.c1"),
        ({"problem": {"structure": 4}}, "structure"),
        ({"problem": {"structure": 1, "limits": {"torque_peak": -1.0}}}, "limits.torque_peak"),
        ({"gains": {**GAINS[1], "k9": 1.0}}, "k9"),
        ({"inertia": [0.0, 1.0]}, "inertia"),
        ({"inertia": []}, "inertia"),
        ({"tc": [1.0] * 101}, "tc"),
        ({"tc": [1.0], "grid": 3}, "grid"),
        ({"tc": [1e-6]}, "tc: the factor 1e-06 gives Tc = 2.6e-09 s"),  # named scenarios.plant.Tc
    ],
)  # fmt: skip
def test_bad_input_is_refused_with_422_naming_the_field(
    server: str, change: dict[str, Any], field: str
) -> None:
    assert field in refused(post(server, **change))
