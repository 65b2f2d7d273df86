"""The whole reproduction at a reduced budget: its structure, its files, its determinism, and the
path ``drivetune reproduce --db`` → ``GET /api/v1/reproduction``.

Slow (a few seconds of optimiser runs and about 150 closed-loop simulations); CI runs it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from drivetune.cli import main
from drivetune.jobs import migrate
from drivetune.reports.repeatability.analysis import cpu_description
from drivetune.reports.reproduction.claims import CLAIMS
from drivetune.reports.reproduction.config import ReproductionConfig
from drivetune.reports.reproduction.render import REPORT_JSON, REPORT_MD, write_outputs
from drivetune.reports.reproduction.report import Reproduction, reproduce
from drivetune.reports.reproduction.sensitivity import QUICK_VARIANTS
from drivetune.reports.reproduction.verdicts import Verdict
from drivetune.service.api import create_app

pytestmark = pytest.mark.slow

REDUCED = ReproductionConfig(runs=2, budget=150, seed=3, sensitivity_runs=1, quick_sensitivity=True)


@pytest.fixture(scope="module")
def reduced() -> Reproduction:
    return reproduce(REDUCED, progress=False)


def _without_timing(report: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in report.items() if k not in ("seconds", "figures")}


def test_one_row_per_claim_with_a_computed_verdict(reduced: Reproduction) -> None:
    report = reduced.report
    assert report["schema"] == "drivetune.reproduction/1"
    assert [row["id"] for row in report["claims"]] == [claim.id for claim in CLAIMS]
    verdicts = {v.value for v in Verdict}
    for row, claim in zip(report["claims"], CLAIMS, strict=True):
        assert row["verdict"] in verdicts
        assert row["verdict"] != "cannot check" and row["checks"], row["id"]
        if claim.id.startswith("hardware_"):  # on the simulated bench, never as hardware
            assert row["quantity"].startswith("simulated bench"), row["id"]
            assert all(c["label"].startswith("simulated bench") for c in row["checks"])
        primary = [c for c in row["checks"] if c["gains"] != "tuned"] or row["checks"]
        held = sum(c["holds"] for c in primary)
        expected = (
            "cannot check"
            if not primary
            else "agree"
            if held == len(primary)
            else "disagree"
            if held == 0
            else "partly"
        )
        assert row["verdict"] == expected, row["id"]
        if claim.per_gains:
            assert {c["gains"] for c in row["checks"]} == {"paper", "tuned"}, row["id"]
            assert row["table1_runs"]["of"] == 12 and row["verdict_tuned"] in verdicts
        else:
            assert row["table1_runs"] is None
    counts = report["verdict_counts"]
    assert sum(counts.values()) == len(CLAIMS) and counts["cannot check"] == 0
    json.dumps(report, allow_nan=False)


def test_gains_and_sensitivity_are_measured(reduced: Reproduction) -> None:
    report = reduced.report
    assert report["gains"]["1"]["run5"]["gains"]["ki"] == 155.1082
    assert len(report["gains"]["3"]["tuned_J"]) == REDUCED.runs
    rows = report["sensitivity"]["rows"]
    assert len(rows) == len(QUICK_VARIANTS) * 2
    for row in rows:
        assert len(row["gaps"]) == 12 and min(row["gaps"]) >= 0.0
        assert row["gap_best"] == min(row["gaps"])
    assert set(report["sensitivity"]["closest"]["by_structure"]) == {"1", "3"}


def test_outputs_markdown_json_and_a_figure_for_every_row(
    reduced: Reproduction, tmp_path: Path
) -> None:
    paths = write_outputs(reduced, tmp_path)
    names = {p.name for p in paths}
    assert {REPORT_JSON, REPORT_MD} <= names
    for row in reduced.report["claims"]:
        if row["figure"]:
            assert f"{row['figure']}.png" in names, row["id"]
            assert (tmp_path / f"{row['figure']}.png").stat().st_size < 200_000
    stored = json.loads((tmp_path / REPORT_JSON).read_text(encoding="utf-8"))
    assert stored == reduced.report
    markdown = (tmp_path / REPORT_MD).read_text(encoding="utf-8")
    for number, claim in enumerate(CLAIMS, start=1):
        assert f"| {number} | {claim.sentence} |" in markdown
    assert "## Scenario sensitivity" in markdown and "sensitivity.png" in markdown
    assert "bench_simulated.png" in names
    bench_rows = [line for line in markdown.splitlines() if "Figs. 15-18" in line]
    assert bench_rows and all("simulated bench" in line for line in bench_rows)
    environment = reduced.report["environment"]
    seconds = f"computed in {reduced.report['seconds']:.0f} s on {environment['cpu']}, "
    assert f"{seconds}{environment['cores']} cores" in markdown  # a timing names its machine


def test_the_processor_is_described_from_cpuinfo() -> None:
    cpuinfo = (
        "processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: 25\nmodel\t\t: 17\n"
        "model name\t: AMD EPYC 9R14\n\nprocessor\t: 1\nmodel name\t: other\n"
    )
    assert cpu_description(cpuinfo) == "AMD EPYC 9R14 (AuthenticAMD, family 25 model 17)"
    assert cpu_description("model name\t: Some ARM core\n") == "Some ARM core"


def test_same_seed_same_report(reduced: Reproduction) -> None:
    again = reproduce(REDUCED, progress=False)
    assert _without_timing(again.report) == _without_timing(reduced.report)


def test_cli_stores_the_report_that_the_api_serves(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'service.sqlite'}"
    migrate.upgrade(url)
    argv = ["reproduce", "--runs", "2", "--budget", "30", "--sensitivity-runs", "1", "--quick"]
    assert main([*argv, "--db", url, "--out", str(tmp_path / "out"), "--no-progress"]) == 0
    with TestClient(create_app(url)) as client:
        body = client.get("/api/v1/reproduction").json()
        assert [row["id"] for row in body["report"]["claims"]] == [c.id for c in CLAIMS]
        assert body["report"]["config"]["budget"] == 30
        for name, link in body["figures"].items():
            png = client.get(link)
            assert png.status_code == 200 and png.headers["content-type"] == "image/png"
            assert png.content == (tmp_path / "out" / name).read_bytes()
