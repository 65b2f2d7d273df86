"""Multi-objective studies against a real ``drivetune serve`` over HTTP, and the dashboard's
Pareto front in a real headless browser (issue 22).

A server process with one worker runs a NSGA-II study (S1, objectives J and the worst case over a
small scenario set, 2 runs); the run and study fronts are read over real HTTP (the stored front,
its hypervolume, the union, ``within``, the leaderboard by hypervolume, a front point's controller
export), then the front view is opened in Debian's Chromium: both traces drawn, hover text with
the gains, a click opens the point's responses and its controller export, no console error.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from typing import Any

import httpx
import numpy as np
import pytest

from tests.service.test_dashboard_browser import (
    API,
    SERVER_ENV,
    WatchedPage,
    submit,
    wait_finished,
    wait_for_true,
)
from tests.service.test_dashboard_browser import browser as browser  # the Chromium fixture
from testsupport.process import ServeProcess

pytestmark = [pytest.mark.browser, pytest.mark.slow]

PROBLEM = {
    "structure": 1,
    "scenario": {"horizon": 1.0, "load_time": 0.5},
    "objectives": ["J", "aggregate"],
    "scenarios": {"inertia": [1.0, 3.0], "plant.Tc": [0.0026, 0.0052], "aggregate": "worst"},
    "reference_point": [1.0, 1.0],
}


def nsga2_study(seed: int, name: str, config: dict[str, Any]) -> dict[str, Any]:
    """The spec of a 2-run NSGA-II study of :data:`PROBLEM`, 300 evaluations each."""
    return {
        "problem": PROBLEM,
        "optimizer": {"name": "nsga2", "config": config},
        "budget": {"max_evals": 300},
        "runs": 2,
        "seed": seed,
        "name": name,
    }


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, int]]:
    """A real ``drivetune serve`` (one worker, SQLite) with a finished NSGA-II study."""
    data_dir = tmp_path_factory.mktemp("serve-front")
    process = ServeProcess(data_dir, workers=1, env=SERVER_ENV)
    url = process.start()
    try:
        study_id = submit(url, nsga2_study(2026, "front", {}))
        wait_finished(url, study_id)
        yield url, study_id
    finally:
        process.stop()


def get(url: str, path: str, **params: Any) -> Any:
    response = httpx.get(f"{url}{API}{path}", params=params, timeout=30)
    assert response.status_code == 200, response.text
    return response.json()


def test_fronts_over_real_http(served: tuple[str, int]) -> None:
    url, study_id = served
    study = get(url, f"/studies/{study_id}")
    runs = get(url, f"/studies/{study_id}/runs")["items"]
    assert len(runs) == 2
    fronts = []
    for listed in runs:
        run = get(url, f"/runs/{listed['id']}")
        assert run["nfev"] == 300 and run["front"]
        assert run["hypervolume"] > 0 and listed["hypervolume"] == run["hypervolume"]
        assert get(url, f"/runs/{listed['id']}/front")["points"] == run["front"]
        fronts.append(run["front"])
    union = get(url, f"/studies/{study_id}/front")
    assert len(union["points"]) == sum(len(f) for f in fronts)
    kept = [p for p in union["points"] if p["non_dominated"]]
    assert kept and union["hypervolume"] >= max(r["hypervolume"] for r in runs)
    J = np.array([p["objectives"]["J"] for p in kept])
    worst = np.array([p["objectives"]["aggregate"] for p in kept])
    dominated = (
        (J[:, None] <= J)
        & (worst[:, None] <= worst)
        & ((J[:, None] < J) | (worst[:, None] < worst))
    )
    assert not dominated.any()
    within = float(np.median(worst))
    answer = get(url, f"/studies/{study_id}/front", within=within)
    assert answer["best_within"]["objectives"]["J"] == J[worst <= within].min()
    board = get(url, "/leaderboard", structure=1, problem=study["problem_hash"])
    ranked = [e["hypervolume"] for e in board["entries"]]
    assert ranked == sorted(ranked, reverse=True) and len(ranked) == 2
    # a point of the front has its own controller; a point beyond the front names the field
    exported = get(url, f"/studies/{study_id}/runs/{runs[0]['id']}/controller", point=1)
    point = fronts[0][1]
    assert {k: v["value"] for k, v in exported["gains"].items()} == point["gains"]
    refused = httpx.get(
        f"{url}{API}/studies/{study_id}/runs/{runs[0]['id']}/controller",
        params={"point": len(fronts[0])},
        timeout=30,
    )
    assert refused.status_code == 422 and "point" in refused.json()["detail"]


def test_the_cli_reads_the_front_and_answers_within(served: tuple[str, int]) -> None:
    url, study_id = served
    front = get(url, f"/studies/{study_id}/front")
    kept = [p for p in front["points"] if p["non_dominated"]]
    within = float(np.median([p["objectives"]["aggregate"] for p in kept]))
    command = [sys.executable, "-m", "drivetune", "study", "front", str(study_id), "--server", url]
    done = subprocess.run([*command, "--within", repr(within), "--json"], capture_output=True,
                          text=True, timeout=120, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr
    answer = json.loads(done.stdout)
    assert (
        answer["best_within"]
        == get(url, f"/studies/{study_id}/front", within=within)["best_within"]
    )
    table = subprocess.run([*command, "--within", repr(within)], capture_output=True, text=True,
                           timeout=120, check=False)  # fmt: skip
    assert (
        table.returncode == 0 and "recommended:" in table.stdout and "best within:" in table.stdout
    )
    bad = subprocess.run([*command, "--within", "nan"], capture_output=True, text=True,
                         timeout=120, check=False)  # fmt: skip
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr


def test_the_front_view_draws_hovers_and_opens_a_point(
    browser: Any, served: tuple[str, int]
) -> None:
    url, study_id = served
    page = WatchedPage(browser, url)
    try:
        page.open(f"#/studies/{study_id}")
        page.page.locator("#show-front").wait_for()
        assert "best HV" in (page.page.locator(".facts").text_content() or "")  # summarised by HV
        page.page.locator("#show-front").click()
        drawn = page.wait_for_plot("front")
        assert drawn["traces"] == 2 and drawn["svg_traces"] == 2, drawn
        union = get(url, f"/studies/{study_id}/front")
        counts = page.page.evaluate(
            "() => document.querySelector(\"[data-plot='front']\").data.map((t) => t.x.length)"
        )
        assert counts == [len(union["points"]), sum(p["non_dominated"] for p in union["points"])]
        hover = page.page.evaluate(
            "() => document.querySelector(\"[data-plot='front']\").data[1].text[0]"
        )
        assert "kp = " in hover and "aggregate = " in hover
        # a click on a non-dominated point (the union's lowest J: its trace is sorted by J)
        # opens its responses, its robustness map and its controller export
        kept = [p for p in union["points"] if p["non_dominated"]]
        clicked = min(kept, key=lambda p: p["objectives"]["J"])
        # (the map is asked for once the responses are drawn; the server's first simulation
        # may compile the engine's kernels: a cold numba cache)
        robustness = page.page.expect_request(
            lambda r: r.url.endswith(f"{API}/robustness"), timeout=240_000
        )
        with robustness as request:
            page.page.evaluate(
                """() => {
                    const el = document.querySelector("[data-plot='front']");
                    el.emit("plotly_click", { points: [{ customdata: el.data[1].customdata[0] }] });
                }"""
            )
        posted = json.loads(request.value.post_data or "{}")
        assert posted["gains"] == clicked["gains"]
        assert posted["problem"] == get(url, f"/studies/{study_id}")["problem"]
        page.wait_for_plot("front-point-response")
        page.wait_for_plot("robustness", timeout=240)
        mapped = httpx.post(f"{url}{API}/robustness", json=posted, timeout=120).json()
        rows = page.page.locator("#robustness-table tbody tr")
        assert rows.count() == len(mapped["inertia"]) * len(mapped["tc_factor"]) == 12
        href = page.page.locator("#front-point-export").get_attribute("href")
        assert href and "/controller?format=json&point=" in href
        # one run's front alone, then the best J within a worst case
        page.page.select_option("#front-run", "0")
        wait_for_true(
            page.page,
            "() => document.querySelector(\"[data-plot='front']\").data.length === 1",
        )
        page.page.select_option("#front-run", "")
        page.page.fill("#front-within", "0.9")
        page.page.locator("#front-within").dispatch_event("change")
        page.page.locator("#front-best-within").wait_for()
        page.screenshot("front")
        page.assert_clean()
    finally:
        page.close()


def test_summary_and_compare_by_hypervolume_over_real_http(
    browser: Any, served: tuple[str, int]
) -> None:
    url, study_id = served
    other_id = submit(url, nsga2_study(2027, "front, population 100", {"population": 100}))
    wait_finished(url, other_id)
    volumes = []
    for sid in (study_id, other_id):
        summary = get(url, f"/studies/{sid}")["summary"]
        hv = {r["index"]: r["hypervolume"] for r in get(url, f"/studies/{sid}/runs")["items"]}
        assert summary["measure"] == "hypervolume" and summary["best"] == max(hv.values())
        assert summary["best_run_index"] == max(hv, key=lambda i: (hv[i], -i))
        volumes.append(sorted(hv.values()))
    compared = get(url, "/compare", studies=f"{study_id},{other_id}")
    assert compared["measure"] == "hypervolume"
    assert [[s["worst"], s["best"]] for s in compared["studies"]] == [
        [v[0], v[-1]] for v in volumes
    ]
    (pair,) = compared["pairs"]
    a12 = float(np.mean([(a > b) + 0.5 * (a == b) for a in volumes[0] for b in volumes[1]]))
    assert pair["a12"] == pytest.approx(a12)
    assert pair["better"] == (None if a12 == 0.5 else study_id if a12 > 0.5 else other_id)
    # the dashboard's comparison: hypervolume distributions, the larger-HV study of the pair
    page = WatchedPage(browser, url)
    try:
        page.open(f"#/compare?studies={study_id},{other_id}")
        drawn = page.wait_for_plot("compare-j")
        assert drawn["traces"] >= 2, drawn
        plotted = page.page.evaluate(
            "() => document.querySelector(\"[data-plot='compare-j']\").data[0].y"
        )
        assert sorted(plotted) == volumes[0]
        assert "larger HV" in page.page.locator("#compare-pairs").inner_text()
        assert "best HV" in page.page.locator("#compare-stats").inner_text()
        page.assert_clean()
    finally:
        page.close()


def test_the_studies_list_labels_a_fronts_hypervolume(
    browser: Any, served: tuple[str, int]
) -> None:
    # the list's "best J" column showed a multi-objective study's hypervolume as its J
    url, study_id = served
    summary = get(url, f"/studies/{study_id}")["summary"]
    page = WatchedPage(browser, url)
    try:
        page.open("#/")
        cell = page.page.locator(f"#studies tr[data-study-id='{study_id}'] td.J")
        cell.wait_for()
        assert cell.inner_text().startswith("HV "), cell.inner_text()
        assert float(cell.inner_text().removeprefix("HV ")) == pytest.approx(summary["best"], 1e-5)
        assert "HV" in page.page.locator("#studies thead").inner_text()
        page.assert_clean()
    finally:
        page.close()
