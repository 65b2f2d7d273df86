"""The dashboard in a real headless browser against a real ``drivetune serve``.

Debian's Chromium (``/usr/bin/chromium``; ``scripts/browser-deps`` installs it) is driven by
Playwright's Python API; nothing is downloaded. A server process with one worker runs three small
finished studies (Structure 1 with BiOA and PSO, Structure 3 with BiOA); every view is opened,
every figure must have drawn traces with data, and the page must log no console error. A larger
study then runs while the studies list and its study view follow it live over SSE. Screenshots
go to ``artifacts/dashboard/`` (or ``$DRIVETUNE_ARTIFACTS_DIR``).

Without ``/usr/bin/chromium`` these tests skip, unless ``DRIVETUNE_REQUIRE_BROWSER=1`` (CI), in
which case they fail.
"""

from __future__ import annotations

import os
import re
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import pytest

from testsupport.process import ServeProcess

pytestmark = [pytest.mark.browser, pytest.mark.slow]

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
API = "/api/v1"
SERVER_ENV = {
    "DRIVETUNE_API_TOKEN": "",
    "DRIVETUNE_SSE_POLL_SECONDS": "0.2",
    "DRIVETUNE_HEARTBEAT_SECONDS": "0.3",
}
FINISHED = {
    "s1 bioa": (1, "bioa"),
    "s1 pso": (1, "pso"),
    "s3 bioa": (3, "bioa"),
}
RUNS = 4
BUDGET = 200
STUDY_PLOTS = (
    "j-distribution",
    "convergence",
    "fig08",
    "poles",
    "response-fig10",
    "response-fig11",
    "response-fig12",
    "response-fig13",
)


def require_chromium() -> None:
    """Skip (or fail, with DRIVETUNE_REQUIRE_BROWSER=1) when Debian's Chromium is missing."""
    if CHROMIUM.exists():
        return
    reason = f"{CHROMIUM} is missing; scripts/browser-deps installs Debian's chromium"
    if os.environ.get("DRIVETUNE_REQUIRE_BROWSER") == "1":
        pytest.fail(f"{reason} (DRIVETUNE_REQUIRE_BROWSER=1)")
    pytest.skip(reason)


def artifacts_dir() -> Path:
    """Where the screenshots of the tests go."""
    default = Path(__file__).resolve().parents[2] / "artifacts" / "dashboard"
    path = Path(os.environ.get("DRIVETUNE_ARTIFACTS_DIR") or default)
    path.mkdir(parents=True, exist_ok=True)
    return path


def study_body(name: str, structure: int, optimizer: str, *, runs: int, budget: int) -> dict:
    return {
        "problem": {"structure": structure},
        "optimizer": {"name": optimizer, "config": {}},
        "budget": {"max_evals": budget},
        "runs": runs,
        "seed": 2026,
        "name": name,
    }


def submit(url: str, body: dict[str, Any]) -> int:
    response = httpx.post(f"{url}{API}/studies", json=body, timeout=30)
    assert response.status_code == 202, response.text
    return response.json()["id"]


def wait_finished(url: str, study_id: int, timeout: float = 240.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        study = httpx.get(f"{url}{API}/studies/{study_id}", timeout=30).json()
        if study["status"] in ("succeeded", "failed", "cancelled"):
            assert study["status"] == "succeeded", study
            return study
        time.sleep(0.3)
    raise AssertionError(f"study {study_id} did not finish within {timeout} s")


def wait_for_true(page: Any, expression: str, arg: Any = None, timeout: float = 30.0) -> None:
    """Poll ``expression`` (a JavaScript function of ``arg``) until it is truthy.

    Playwright's ``wait_for_function`` compiles its predicate with ``eval`` inside the page,
    which the dashboard's Content-Security-Policy (``script-src 'self'``, no ``unsafe-eval``)
    forbids; ``evaluate`` runs through the DevTools protocol, which the policy does not govern,
    so the pages are tested under the policy they are served with.
    """
    deadline = time.monotonic() + timeout
    while not page.evaluate(expression, arg):
        if time.monotonic() > deadline:
            raise AssertionError(f"not true within {timeout:g} s: {expression}")
        time.sleep(0.1)


@dataclass
class Server:
    url: str
    data_dir: Path
    studies: dict[str, int] = field(default_factory=dict)

    @property
    def database_url(self) -> str:
        """The server's SQLite database (``drivetune serve --data-dir``)."""
        from drivetune.service.serve import DATABASE_FILE

        return f"sqlite:///{(self.data_dir / DATABASE_FILE).resolve()}"


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A real ``drivetune serve`` (one worker, SQLite) with three finished studies."""
    require_chromium()
    data_dir = tmp_path_factory.mktemp("serve")
    process = ServeProcess(data_dir, workers=1, env=SERVER_ENV)
    url = process.start()
    try:
        running = Server(url, data_dir)
        for name, (structure, optimizer) in FINISHED.items():
            body = study_body(name, structure, optimizer, runs=RUNS, budget=BUDGET)
            running.studies[name] = submit(url, body)
        for study_id in running.studies.values():
            wait_finished(url, study_id)
        yield running
    finally:
        process.stop()


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """Debian's Chromium with a fresh profile, driven by Playwright (no download)."""
    require_chromium()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")),
            executable_path=str(CHROMIUM),
            headless=True,
            args=CHROMIUM_ARGS,
            viewport={"width": 1400, "height": 900},
        )
        try:
            yield context
        finally:
            context.close()


class WatchedPage:
    """A page that records console errors and uncaught exceptions."""

    def __init__(self, context: Any, base_url: str) -> None:
        self.base_url = base_url
        self.page = context.new_page()
        self.errors: list[str] = []
        self.page.on("console", self._console)
        self.page.on("pageerror", lambda exc: self.errors.append(f"pageerror: {exc}"))
        self.failed: list[str] = []  # server errors the page received, to say why a wait failed
        self.page.on("response", self._response)

    def _response(self, response: Any) -> None:
        if response.status >= 500:
            self.failed.append(f"{response.status} {response.request.method} {response.url}")

    def _console(self, message: Any) -> None:
        if message.type == "error":
            self.errors.append(f"console.error: {message.text}")

    def open(self, hash_route: str) -> None:
        self.page.goto(f"{self.base_url}/{hash_route}")

    def wait_for_plot(self, name: str, timeout: float = 90.0) -> dict[str, int]:
        """Wait until figure ``name`` is drawn; return its trace and point counts (a timeout
        names the page's console errors, which usually say why)."""
        try:
            wait_for_true(
                self.page,
                "name => document.querySelector(`[data-plot='${name}']`)?.dataset.traces",
                name,
                timeout,
            )
        except AssertionError as exc:
            detail = f"page errors: {self.errors}; server errors: {self.failed}"
            raise AssertionError(f"{exc}; {detail}") from None
        return self.page.evaluate(
            """name => {
                const el = document.querySelector(`[data-plot='${name}']`);
                const finite = (values) => (values || []).filter((v) => Number.isFinite(v)).length;
                return {
                    traces: el.data.length,
                    points: el.data.reduce((sum, trace) => sum + finite(trace.y), 0),
                    svg_traces: el.querySelectorAll("g.trace").length,
                };
            }""",
            name,
        )

    def assert_plots_drawn(self, *names: str) -> dict[str, dict[str, int]]:
        drawn = {name: self.wait_for_plot(name) for name in names}
        for name, counts in drawn.items():
            assert counts["traces"] > 0 and counts["svg_traces"] > 0, (name, counts)
            assert counts["points"] > 0, (name, counts)
        return drawn

    def screenshot(self, name: str) -> Path:
        path = artifacts_dir() / f"{name}.png"
        self.page.screenshot(path=str(path), full_page=True)
        return path

    def assert_clean(self) -> None:
        """No console error, no page error, and no JavaScript value printed as text."""
        assert self.errors == [], "\n".join(self.errors)
        self.assert_no_leaked_values()

    def assert_no_leaked_values(self) -> None:
        """No null, undefined, NaN or [object Object] printed as text on the page."""
        text = self.page.locator("main").inner_text()
        leaked = re.findall(r"\b(?:null|undefined|NaN|\[object Object\])", text)
        assert not leaked, f"{leaked} on the page:\n{text[:2000]}"

    def close(self) -> None:
        self.page.close()


@pytest.fixture
def page(browser: Any, server: Server) -> Iterator[WatchedPage]:
    watched = WatchedPage(browser, server.url)
    yield watched
    watched.close()


def test_studies_list_shows_every_study_finished(page: WatchedPage, server: Server) -> None:
    page.open("#/")
    rows = page.page.locator("#studies tbody tr")
    rows.first.wait_for()
    assert rows.count() >= len(FINISHED)
    for study_id in server.studies.values():
        row = page.page.locator(f"#studies tr[data-study-id='{study_id}']")
        assert row.get_attribute("data-status") == "succeeded"
        assert row.locator(".progress").get_attribute("data-fraction") == "1.0000"
        assert row.locator("td.J").inner_text() not in ("", "—")
    page.screenshot("studies")
    page.assert_clean()


def test_study_view_draws_every_figure(page: WatchedPage, server: Server) -> None:
    study_id = server.studies["s1 bioa"]
    page.open(f"#/studies/{study_id}")
    drawn = page.assert_plots_drawn(*STUDY_PLOTS)
    # every run's J, every run's convergence curve, 4 panels × 3 inertias of Fig. 8
    assert drawn["convergence"]["traces"] == RUNS
    assert drawn["fig08"]["traces"] == 4 * 3
    assert drawn["poles"]["traces"] == 9  # the T2 sweep of Fig. 9
    # 4 panels × 3 inertias plus the reference on both speed panels
    assert drawn["response-fig10"]["traces"] == 4 * 3 + 2
    table = page.page.locator("#table1 tbody tr")
    assert table.count() == RUNS
    assert page.page.locator("#table1 tr.preferred").count() == 1
    assert page.page.locator("#table1 tr.preferred .star").count() == 1
    page.screenshot("study")

    # choosing another run in Table 1 redraws its figures
    preferred = page.page.locator("#table1 tr.preferred").get_attribute("data-run-index")
    other = next(str(i) for i in range(RUNS) if str(i) != preferred)
    page.page.locator(f"#table1 tr[data-run-index='{other}']").click()
    wait_for_true(
        page.page, "index => document.querySelector('#run-select').value === index", other
    )
    assert page.page.locator("#table1 tr.selected").get_attribute("data-run-index") == other
    page.assert_plots_drawn("poles", "response-fig13")
    page.assert_clean()


def drawn_map(page: WatchedPage) -> dict[str, Any]:
    """The robustness heat map's grid as drawn: finite z values, axes, marked points."""
    page.wait_for_plot("robustness")
    return page.page.evaluate(
        """() => {
            const el = document.querySelector("[data-plot='robustness']");
            const [heat, marks] = el.data;
            return {
                type: heat.type,
                finite: heat.z.flat().filter((v) => Number.isFinite(v)).length,
                rows: heat.y.length,
                columns: heat.x.length,
                marked: marks.x.length,
                images: el.querySelectorAll("g.hm image").length,
            };
        }"""
    )


def test_study_view_maps_the_preferred_runs_robustness(page: WatchedPage, server: Server) -> None:
    study_id = server.studies["s1 bioa"]
    study = httpx.get(f"{server.url}{API}/studies/{study_id}", timeout=30).json()
    page.open(f"#/studies/{study_id}")
    drawn = drawn_map(page)
    # the default grid of drivetune robustness: 4 inertias × 3 Tc factors, every J finite
    assert drawn["type"] == "heatmap" and drawn["images"] == 1
    assert (drawn["rows"], drawn["columns"], drawn["finite"]) == (4, 3, 12)
    preferred = str(study["preferred_run_index"])
    assert page.page.locator("#run-select").input_value() == preferred
    rows = page.page.locator("#robustness-table tbody tr")
    assert rows.count() == 12
    # the page shows the route's numbers for the preferred run's gains
    runs = httpx.get(f"{server.url}{API}/studies/{study_id}/runs", timeout=30).json()["items"]
    gains = next(r["gains"] for r in runs if str(r["index"]) == preferred)
    mapped = httpx.post(
        f"{server.url}{API}/robustness",
        json={"problem": study["problem"], "gains": gains},
        timeout=60,
    ).json()
    first = rows.first.locator("td").nth(2).inner_text()
    assert float(first) == pytest.approx(mapped["J"][0][0], rel=1e-4)  # 5 significant digits
    unmarked = sum(row.count(True) for row in mapped["feasible"])
    assert drawn["marked"] == 12 - unmarked
    assert page.page.locator("#robustness-table tr[data-feasible='true']").count() == unmarked
    # another quantity redraws the heat map from the same answer
    page.page.select_option("#robustness-quantity", "shaft_torque_peak")
    wait_for_true(
        page.page,
        "() => document.querySelector(\"[data-plot='robustness']\").data[0].colorbar"
        ".title.text.startsWith('shaft_torque_peak')",
    )
    page.screenshot("study-robustness")
    page.assert_clean()


def test_structure3_study_view_draws_every_figure(page: WatchedPage, server: Server) -> None:
    page.open(f"#/studies/{server.studies['s3 bioa']}")
    page.assert_plots_drawn(*STUDY_PLOTS)
    headers = page.page.locator("#table1 thead tr").nth(1).inner_text()
    assert "k7" in headers and "td" in headers
    page.assert_clean()


def test_an_ideal_feedback_study_draws_its_responses_and_map(
    page: WatchedPage, server: Server
) -> None:
    # no observer runs with ideal feedback and its map is over inertia alone: the page sent an
    # observer to POST /simulate (now refused) and the Tc grid to POST /robustness (refused)
    body = study_body("s1 ideal", 1, "bioa", runs=1, budget=BUDGET)
    body["problem"]["ideal_feedback"] = True
    study_id = submit(server.url, body)
    wait_finished(server.url, study_id)
    page.open(f"#/studies/{study_id}")
    drawn = page.assert_plots_drawn("response-fig10", "response-fig13")
    assert drawn["response-fig10"]["traces"] == 4 * 3 + 2
    mapped = drawn_map(page)
    assert (mapped["rows"], mapped["columns"], mapped["finite"]) == (4, 1, 4)
    assert page.page.locator("#robustness-table tbody tr").count() == 4
    page.assert_clean()


def test_run_view_exports_the_chosen_runs_controller(page: WatchedPage, server: Server) -> None:
    study_id = server.studies["s3 bioa"]
    page.open(f"#/studies/{study_id}")
    page.assert_plots_drawn("poles")
    runs = httpx.get(f"{server.url}{API}/studies/{study_id}/runs", timeout=30).json()["items"]
    chosen = int(page.page.locator("#run-select").input_value())
    run_id = next(run["id"] for run in runs if run["index"] == chosen)
    link = page.page.locator("#export-controller")
    expected = f"{API}/studies/{study_id}/runs/{run_id}/controller?format=c&float=double"
    assert link.get_attribute("href") == expected
    page.page.locator("#controller-format").select_option("c:float")
    assert link.get_attribute("href").endswith("format=c&float=float")
    page.page.locator("#controller-format").select_option("json")
    href = link.get_attribute("href")
    assert href.endswith("format=json")
    document = httpx.get(f"{server.url}{href}", timeout=30)
    assert document.status_code == 200 and document.json()["source"]["run_id"] == str(run_id)
    with page.page.expect_download() as download:
        link.click()
    assert download.value.suggested_filename == "drivetune_ctrl.json"
    page.page.locator("#controller-format").select_option("fmu")
    assert link.get_attribute("href").endswith("format=fmu")
    with page.page.expect_download() as download:
        link.click()
    assert (
        download.value.suggested_filename
        == f"drivetune-study-{study_id}-run-{chosen + 1}-drivetune_ctrl.fmu"
    )
    page.page.locator("#export-controller").scroll_into_view_if_needed()
    page.screenshot("run-export")
    page.assert_clean()


def test_compare_view_shows_distributions_and_tests(page: WatchedPage, server: Server) -> None:
    ids = ",".join(str(i) for i in server.studies.values())
    page.open(f"#/compare?studies={ids}")
    drawn = page.assert_plots_drawn("compare-j")
    boxes = page.page.evaluate(
        "() => document.querySelector(\"[data-plot='compare-j']\").data"
        ".filter((t) => t.type === 'box').map((t) => t.y.length)"
    )
    assert boxes == [RUNS] * len(FINISHED), drawn
    assert page.page.locator("#compare-stats tbody tr").count() == len(FINISHED)
    assert page.page.locator("#compare-pairs tbody tr").count() == 3  # every pair of three
    page.screenshot("compare")
    page.assert_clean()


def test_compare_picker_leads_to_the_comparison(page: WatchedPage, server: Server) -> None:
    page.open("#/compare")
    page.page.get_by_text("Choose at least two studies").wait_for()
    for study_id in (server.studies["s1 bioa"], server.studies["s1 pso"]):
        page.page.locator(f"input[type=checkbox][value='{study_id}']").check()
    page.page.get_by_role("button", name="Compare", exact=True).click()
    page.assert_plots_drawn("compare-j")
    assert page.page.locator("#compare-pairs tbody tr").count() == 1
    page.assert_clean()


def test_analysis_view_draws_tradeoff_simulation_and_poles(page: WatchedPage) -> None:
    page.open("#/analysis")
    drawn = page.assert_plots_drawn("observer-tradeoff", "simulate-response", "simulate-poles")
    assert drawn["observer-tradeoff"]["points"] >= 10
    page.screenshot("analysis")

    # simulate other gains at two inertias
    form = page.page.locator("#simulate-form")
    # only Structure 3 has F(s): its delay is offered there alone (the API refuses a transport
    # delay on Structures 1 and 2)
    assert form.locator("select[name=structure]").input_value() != "3"
    assert form.locator("select[name=delay]").is_disabled()
    form.locator("select[name=structure]").select_option("3")
    assert form.locator("select[name=delay]").is_enabled()
    form.locator("input[name=t2_scales]").fill("1, 4")
    form.locator("input[name=ki]").fill("180")
    form.get_by_role("button", name="Simulate").click()
    wait_for_true(
        page.page,
        "() => document.querySelector(\"[data-plot='simulate-response']\").data"
        ".some((t) => t.name === 'T2 = 4·T2n')",
    )
    assert page.wait_for_plot("simulate-response")["traces"] == 4 * 2 + 2
    page.assert_clean()


def test_an_invalid_simulation_is_reported_on_the_page(page: WatchedPage) -> None:
    page.open("#/analysis")
    page.assert_plots_drawn("simulate-response")
    form = page.page.locator("#simulate-form")
    form.locator("input[name=kp]").fill("5000")  # beyond the engine's gain limits
    form.get_by_role("button", name="Simulate").click()
    alert = page.page.locator("#simulate-form ~ div .message.error")
    alert.wait_for()
    assert "kp" in alert.inner_text()
    # the 422 is the only console message Chromium logs (a failed resource), not a page error
    assert all("status of 422" in error for error in page.errors), page.errors


def sample_progress(pages: dict[str, tuple[WatchedPage, str]], until: float) -> dict[str, list]:
    """Sample (progress fraction, label, status) of each page until every bar is full; take a
    screenshot of each page once on the way."""
    seen: dict[str, list] = {name: [] for name in pages}
    pending_screenshots = set(pages)
    while time.monotonic() < until:
        for name, (watched, selector) in pages.items():
            seen[name].append(
                watched.page.evaluate(
                    """selector => {
                    const bar = document.querySelector(selector);
                    const row = bar && bar.closest("[data-status]");
                    return bar && [bar.dataset.fraction, bar.querySelector(".label").textContent,
                                   row ? row.dataset.status : null];
                }""",
                    selector,
                )
            )
        for name in list(pending_screenshots):
            latest = seen[name][-1]
            if latest and 0.2 <= float(latest[0]) <= 0.8:
                pages[name][0].screenshot(f"live-{name}")
                pages[name][0].assert_no_leaked_values()
                pending_screenshots.discard(name)
        if all(values and values[-1] and values[-1][0] == "1.0000" for values in seen.values()):
            break
        time.sleep(0.25)
    return seen


def test_live_progress_follows_a_running_study(browser: Any, server: Server) -> None:
    # about 100k evaluations: tens of seconds for one worker, long enough to watch
    study_id = submit(server.url, study_body("live", 1, "bioa", runs=4, budget=25_000))
    studies_page = WatchedPage(browser, server.url)
    study_page = WatchedPage(browser, server.url)
    try:
        studies_page.open("#/")
        row = f"#studies tr[data-study-id='{study_id}']"
        studies_page.page.locator(row).wait_for()
        study_page.open(f"#/studies/{study_id}")
        study_page.page.locator(".facts").wait_for()
        seen = sample_progress(
            {
                "list": (studies_page, f"{row} .progress"),
                "study": (study_page, "section.panel .progress"),
            },
            until=time.monotonic() + 240,
        )
        for name, values in seen.items():
            fractions = [float(v[0]) for v in values if v]
            labels = {v[1] for v in values if v}
            assert len(set(fractions)) >= 3, (name, values[:5], values[-5:])
            assert fractions == sorted(fractions), (name, fractions)
            assert fractions[-1] == 1.0, (name, values[-5:])
            assert len(labels) >= 3, (name, labels)
        events = int(studies_page.page.locator(row).get_attribute("data-events"))
        assert events >= 3  # the list row moved on server-sent events, not on its 5 s refresh
        wait_for_true(
            studies_page.page,
            "selector => document.querySelector(selector)?.dataset.status === 'succeeded'",
            row,
            30.0,
        )
        # once the study ended, its view reloads with every figure
        study_page.assert_plots_drawn(*STUDY_PLOTS)
        studies_page.assert_clean()
        study_page.assert_clean()
    finally:
        studies_page.close()
        study_page.close()


def test_writes_need_the_pasted_token(browser: Any, tmp_path: Path) -> None:
    require_chromium()
    token = "dashboard-test-token"
    process = ServeProcess(tmp_path, workers=0, env={**SERVER_ENV, "DRIVETUNE_API_TOKEN": token})
    url = process.start()
    watched = WatchedPage(browser, url)
    try:
        watched.open("#/")
        watched.page.get_by_text("Read-only: paste the API token").wait_for()
        assert watched.page.locator("details.form-panel").count() == 0
        watched.page.locator("#auth input").fill(token)
        watched.page.locator("#auth button").click()
        watched.page.locator("details.form-panel summary").click()
        chooser = watched.page.locator("details.form-panel select[name=optimizer]")
        assert chooser.locator("option").first.get_attribute("value") == "auto"  # offered first
        assert chooser.input_value() == "auto"
        watched.page.locator("details.form-panel input[name=max_evals]").fill("50")
        watched.page.locator("details.form-panel input[name=runs]").fill("2")
        watched.page.get_by_role("button", name="Submit study").click()
        watched.page.get_by_text("queued.").wait_for()
        studies = httpx.get(f"{url}{API}/studies", timeout=30).json()["items"]
        assert len(studies) == 1 and studies[0]["n_runs"] == 2
        watched.assert_clean()
    finally:
        watched.close()
        process.stop()


COMMITTED_REPRODUCTION = Path(__file__).resolve().parents[2] / "bench" / "results" / "reproduction"


def test_reproduction_view_colours_verdicts_and_shows_each_rows_figure(
    page: WatchedPage, server: Server
) -> None:
    """Before a report exists the view says how to compute one; with the committed report stored
    (as ``drivetune reproduce --db`` stores it) every claim is a row with a coloured verdict, and
    a row's figure link shows that PNG."""
    import json

    from drivetune.jobs.reproductions import save_reproduction

    page.open("#/reproduction")
    page.page.get_by_text("drivetune reproduce --db URL", exact=True).wait_for()
    # the browser logs the expected 404 of /api/v1/reproduction; nothing else may be logged
    assert all("404" in error for error in page.errors), page.errors
    page.errors.clear()
    report = json.loads((COMMITTED_REPRODUCTION / "report.json").read_text(encoding="utf-8"))
    figures = {p.name: p.read_bytes() for p in COMMITTED_REPRODUCTION.glob("*.png")}
    save_reproduction(server.database_url, report, figures)
    page.page.reload()
    rows = page.page.locator("#reproduction-claims tbody tr")
    rows.first.wait_for()
    assert rows.count() == len(report["claims"])
    for verdict in ("agree", "disagree", "partly", "cannot check"):
        expected = sum(1 for c in report["claims"] if c["verdict"] == verdict)
        cells = page.page.locator(f"#reproduction-claims tr[data-verdict='{verdict}']")
        assert cells.count() == expected, verdict
    colours = page.page.evaluate(
        """() => Object.fromEntries(["agree", "disagree", "partly", "cannot check"].map((v) => [v,
            getComputedStyle(document.querySelector(
                `#reproduction-counts [data-verdict='${v}']`)).backgroundColor]))"""
    )
    assert len(set(colours.values())) == 4, colours
    page.screenshot("reproduction")
    link = page.page.locator("#reproduction-claims tr[data-claim='fig10_s3_faster'] a.figure-link")
    link.click()
    wait_for_true(
        page.page, "() => document.querySelector('img.reproduction-figure')?.naturalWidth > 0"
    )
    assert page.page.locator("#reproduction-figure").get_attribute("data-figure") == "fig10_0.05pu"
    assert page.page.locator("#reproduction-sensitivity tbody tr").count() == len(
        report["sensitivity"]["rows"]
    )
    page.assert_clean()
