"""The dashboard's bench-study view in a real headless browser against a real ``drivetune serve``.

A bench study runs to its end with ``drivetune testbench`` (a mismatched simulated bench); its
view must show the identified twin with its uncertainty, every trial in order, the predicted and
measured J of each, and a trial's recorded traces against the twin's prediction, with no
console error. Same browser set-up as ``test_dashboard_browser.py``.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from testsupport.process import ServeProcess

from .test_bench_serve import run_testbench
from .test_dashboard_browser import (  # noqa: F401  (the browser fixture)
    WatchedPage,
    browser,
    require_chromium,
    wait_for_true,
)

pytestmark = [pytest.mark.browser, pytest.mark.slow]

WRITE_TOKEN = "write-token-of-the-browser-test"
BENCH = {"T2": 0.285 * 1.4, "Tc": 0.0026 * 0.75, "noise_sigma": 0.002}
STUDY = {
    "problem": {"structure": 1, "scenario": {"horizon": 0.4, "load_time": 0.2}},
    "experiment": {"Ts": 5e-4, "horizon": 0.4, "wref": 1.0, "load": 1.0, "load_time": 0.2},
    "limits": {"torque_peak": 3.5, "shaft_torque_peak": 5.0},
    "max_experiments": 4,
    "seed": 3,
}


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, dict[str, Any]]]:
    """A server and a bench study on it run to its end by ``drivetune testbench``."""
    require_chromium()
    data_dir = tmp_path_factory.mktemp("serve")
    process = ServeProcess(
        data_dir,
        workers=1,
        env={"DRIVETUNE_API_TOKEN": WRITE_TOKEN, "DRIVETUNE_BENCH_MODEL_BUDGET": "300"},
    )
    url = process.start()
    try:
        created = httpx.post(
            f"{url}/api/v1/bench-studies",
            json=STUDY,
            headers={"Authorization": f"Bearer {WRITE_TOKEN}"},
            timeout=120,
        )
        assert created.status_code == 201, created.text
        study = created.json()
        bench = data_dir / "bench.json"
        bench.write_text(json.dumps(BENCH))
        run_testbench(url, study, bench, "pc")
        view = httpx.get(f"{url}/api/v1/bench-studies/{study['id']}", timeout=30).json()
        assert view["status"] == "done"
        yield url, view
    finally:
        process.stop()


def test_the_bench_study_view_shows_the_twin_the_trials_and_the_traces(
    browser: Any,  # noqa: F811
    finished: tuple[str, dict[str, Any]],
) -> None:
    url, study = finished
    page = WatchedPage(browser, url)
    try:
        page.open(f"#/bench-studies/{study['id']}")
        rows = page.page.locator("#bench-trials tbody tr")
        rows.first.wait_for()
        assert rows.count() == len(study["trials"])
        kinds = [rows.nth(i).get_attribute("data-kind") for i in range(rows.count())]
        assert kinds == [t["kind"] for t in study["trials"]]  # in order
        assert kinds[0] == "identification"
        # the identified twin, each parameter with its standard error
        for name in ("T1", "T2", "Tc"):
            row = page.page.locator(f"#bench-twin tr[data-parameter='{name}']")
            value = float(row.locator("td.value").inner_text())
            assert value == pytest.approx(study["twin"]["parameters"][name], rel=1e-3)
            assert row.locator("td.std").inner_text().startswith("±")
        # predicted against measured J: both series with a point per measured trial
        drawn = page.wait_for_plot("bench-j")
        measured = sum(1 for t in study["trials"] if t["measured"])
        assert drawn["traces"] == 3 and drawn["points"] >= 2 * measured
        # the first trial's traces against the twin: recorded and predicted, three panels
        traces = page.wait_for_plot("bench-traces")
        assert traces["traces"] == 6 and traces["points"] > 0
        best = study["recommendation"]["trial_id"]
        assert page.page.locator("#bench-trials tr.preferred").get_attribute(
            "data-trial-id"
        ) == str(best)
        # choosing another trial redraws its traces
        last = study["trials"][-1]
        page.page.locator(f"#bench-trials tr[data-trial-id='{last['id']}']").click()
        wait_for_true(
            page.page,
            "id => document.querySelector(\"[data-plot='bench-traces']\").dataset.trialId === id",
            str(last["id"]),
        )
        page.wait_for_plot("bench-traces")
        assert "against the identified twin" in page.page.locator("#bench-trace-title").inner_text()
        page.screenshot("bench-study")
        page.assert_clean()
    finally:
        page.close()
