"""A multi-objective study's hypervolume is labelled "hypervolume" wherever the CLI and the
Python API print it, and never printed as J: ``study submit --watch`` (its progress line said
"best J" with the recommended point's J, then the study line "best J" with the hypervolume),
``study show``, ``study list``, ``study compare`` and ``repr(TuneResult)`` — against a real
``drivetune serve``."""

from __future__ import annotations

import json
import re
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

import drivetune
from testsupport.process import ServeProcess, drivetune_command

pytestmark = pytest.mark.slow

ENV = {"DRIVETUNE_API_TOKEN": "", "DRIVETUNE_SSE_POLL_SECONDS": "0.2"}
SHORT = {"horizon": 1.0, "load_time": 0.5}
MO_SPEC = {
    "problem": {"structure": 1, "scenario": SHORT, "objectives": ["J", "torque_peak"]},
    "optimizer": {"name": "nsga2", "config": {}},
    "budget": {"max_evals": 120},
    "runs": 2,
    "seed": 0,
}
NOMINAL_SPEC = {
    "problem": {"structure": 1, "scenario": SHORT},
    "optimizer": {"name": "auto", "config": {}},
    "budget": {"max_evals": 60},
    "runs": 2,
    "seed": 0,
}


def study(url: str, *args: str) -> str:
    """stdout of ``drivetune study ARGS --server URL`` (stderr not a terminal: one line per
    progress event)."""
    done = subprocess.run(
        [*drivetune_command(), "study", *args, "--server", url],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    """A real ``drivetune serve``: a NSGA-II study submitted with ``--watch`` (its output kept)
    and a single-objective study."""
    data = tmp_path_factory.mktemp("serve-mo-labels")
    process = ServeProcess(data, workers=2, env=ENV)
    url = process.start()
    try:
        specs = {}
        for name, spec in (("fronts", MO_SPEC), ("nominal", NOMINAL_SPEC)):
            specs[name] = Path(data / f"{name}.json")
            specs[name].write_text(json.dumps(spec))
        watched = study(url, "submit", "--spec", str(specs["fronts"]), "--watch")
        nominal = json.loads(study(url, "submit", "--spec", str(specs["nominal"]), "--json"))
        with drivetune.Client(url, timeout=60) as service:
            other = service.submit({**MO_SPEC, "seed": 1})["id"]
            service.wait(nominal["id"])
            service.wait(other)
            fronts_id = int(re.findall(r"study (\d+) ", watched)[0])
            yield {
                "url": url,
                "watched": watched,
                "fronts": service.study(fronts_id),
                "nominal": service.study(nominal["id"]),
                "other": other,
                "result": service.result(fronts_id),
            }
    finally:
        process.stop()


def _hypervolume_of(study: dict[str, Any]) -> str:
    summary = study["summary"]
    assert summary["measure"] == "hypervolume"
    return f"hypervolume {summary['best']:.6g}"


def test_watch_labels_the_hypervolume_and_its_lines_agree(served: dict[str, Any]) -> None:
    watched, fronts = served["watched"], served["fronts"]
    assert fronts["status"] == "succeeded"
    assert "best J" not in watched, watched
    study_lines = [line for line in watched.splitlines() if " succeeded: " in line]
    assert len(study_lines) >= 2, watched  # the last progress event and the study itself
    for line in study_lines:
        assert line.endswith(_hypervolume_of(fronts)), watched


def test_show_and_list_label_the_hypervolume(served: dict[str, Any]) -> None:
    url, fronts, nominal = served["url"], served["fronts"], served["nominal"]
    shown = study(url, "show", str(fronts["id"]))
    assert "best J" not in shown and _hypervolume_of(fronts) in shown.splitlines()[0], shown
    assert f"best J {nominal['summary']['best']:.6g}" in study(url, "show", str(nominal["id"]))
    listed = study(url, "list").splitlines()
    assert re.search(r"best J +best hypervolume$", listed[0]), listed
    rows = {int(line.split()[0]): line.split() for line in listed[2:]}
    assert rows[fronts["id"]][-2:] == ["—", f"{fronts['summary']['best']:.6g}"], listed
    assert rows[nominal["id"]][-2:] == [f"{nominal['summary']['best']:.6g}", "—"], listed


def test_compare_labels_the_hypervolume(served: dict[str, Any]) -> None:
    url, fronts = served["url"], served["fronts"]
    compared = study(url, "compare", str(fronts["id"]), str(served["other"]))
    assert "best J" not in compared and "lower J" not in compared, compared
    assert compared.startswith("best hypervolume seen"), compared


def test_a_multi_objective_results_repr_says_hypervolume(served: dict[str, Any]) -> None:
    result, fronts = served["result"], served["fronts"]
    summary = fronts["summary"]
    text = repr(result)
    assert "J best" not in text, text
    assert f"hypervolume best {summary['best']:.6g}, median {summary['median']:.6g}" in text
    nominal = drivetune.tune(
        NOMINAL_SPEC["problem"], runs=1, budget=20, progress=False
    )  # a single-objective result still says J
    assert f"J best {nominal.statistics['best']:.6g}" in repr(nominal)
