"""The Python API on multi-objective studies of a real ``drivetune serve``: ``drivetune.compare``
gives the answer of ``GET /api/v1/compare`` (by hypervolume, larger is better) and refuses to mix
a multi-objective study with a single-objective one, naming its argument (it ranked the
recommended points' J and compared the mixture by J)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

import drivetune
from testsupport.process import ServeProcess

pytestmark = pytest.mark.slow

ENV = {"DRIVETUNE_API_TOKEN": "", "DRIVETUNE_SSE_POLL_SECONDS": "0.2"}
SHORT = {"horizon": 1.0, "load_time": 0.5}
FRONTS = {"structure": 1, "scenario": SHORT, "objectives": ["J", "torque_peak"]}


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[drivetune.Client, dict]]:
    """A real ``drivetune serve`` with two finished NSGA-II studies and one ``auto`` study."""
    process = ServeProcess(tmp_path_factory.mktemp("serve-mo"), workers=2, env=ENV)
    url = process.start()
    try:
        with drivetune.Client(url, timeout=60) as service:
            ids = {
                "narrow": service.submit_study(FRONTS, "nsga2", runs=2, budget=120, seed=1),
                "wide": service.submit_study(
                    FRONTS, "nsga2", runs=2, budget=200, seed=2, config={"population": 40}
                ),
                "nominal": service.submit_study(
                    {"structure": 1, "scenario": SHORT}, "auto", runs=2, budget=60, seed=3
                ),
            }
            for study_id in ids.values():
                assert service.wait(study_id)["status"] == "succeeded"
            yield service, ids
    finally:
        process.stop()


def test_compare_of_fronts_is_the_services_comparison_by_hypervolume(
    served: tuple[drivetune.Client, dict[str, int]],
) -> None:
    service, ids = served
    narrow, wide = service.result(ids["narrow"]), service.result(ids["wide"])
    comparison = drivetune.compare(narrow, wide)
    expected: dict[str, Any] = service.compare([ids["narrow"], ids["wide"]])
    assert expected["measure"] == "hypervolume"
    assert comparison.best_seen == expected["best_seen"]
    assert comparison.success_threshold == expected["success_threshold"]
    keys = ("count", "best", "median", "worst", "mean", "std", "finished", "success_rate")
    for label, row in zip(comparison.samples, expected["studies"], strict=True):
        assert {k: comparison.samples[label][k] for k in keys} == {k: row[k] for k in keys}
    (pair,) = comparison.pairs
    (served_pair,) = expected["pairs"]
    for key in ("u", "p_value", "p_holm", "a12", "magnitude"):
        assert pair[key] == served_pair[key], key
    labels = {ids["narrow"]: narrow.label, ids["wide"]: wide.label, None: None}
    assert pair["better"] == labels[served_pair["better"]]
    assert comparison.measure == "hypervolume"
    text = str(comparison)
    assert "hypervolume" in text and "J" not in text.replace(narrow.label, "")


def test_compare_refuses_a_multi_objective_with_a_single_objective_study(
    served: tuple[drivetune.Client, dict[str, int]],
) -> None:
    service, ids = served
    fronts, nominal = service.result(ids["narrow"]), service.result(ids["nominal"])
    with pytest.raises(ValueError, match=r"^results: .*multi-objective.*single-objective"):
        drivetune.compare(fronts, nominal)
    with pytest.raises(ValueError, match=r"^results: "):
        drivetune.compare(nominal, fronts)
    assert drivetune.compare(nominal, nominal).measure == "J"
