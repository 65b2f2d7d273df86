"""Assemble a reproduction: measure, apply every claim's rule, add the sensitivity study.

:func:`build_report` returns the JSON report (schema :data:`SCHEMA`); the Markdown and the
figures are rendered from it and from the evidence by :mod:`.render` and :mod:`.figures`.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from tqdm import tqdm

from drivetune.engine.paper import SELECTED_RUN, TABLE1
from drivetune.reports.repeatability.analysis import environment
from drivetune.reports.reproduction import sensitivity as sensitivity_study
from drivetune.reports.reproduction.claims import CLAIMS, VERDICT_GAINS, Claim
from drivetune.reports.reproduction.config import ReproductionConfig
from drivetune.reports.reproduction.measurements import (
    STRUCTURES,
    Evidence,
    Tick,
    measure,
    measure_units,
)
from drivetune.reports.reproduction.verdicts import Check, Verdict

SCHEMA = "drivetune.reproduction/1"


@dataclass(frozen=True)
class Reproduction:
    """A finished reproduction: the JSON report and the evidence the figures are drawn from."""

    report: dict[str, Any]
    evidence: Evidence


def _held(checks: list[Check], gains: str) -> dict[str, int] | None:
    mine = [c for c in checks if c.gains == gains]
    if not mine:
        return None
    return {"held": sum(c.holds for c in mine), "of": len(mine)}


def _has_paper(checks: list[Check]) -> bool:
    return any(c.gains != "tuned" for c in checks)


def _primary(checks: list[Check]) -> list[Check]:
    """The checks the verdict is decided on: those of the paper's gains (Table 1 run 5, the
    pole-placement design) and of the method; drivetune's own runs only for the claims that are
    about its optimisers (they have no other checks)."""
    return [c for c in checks if c.gains != "tuned"] if _has_paper(checks) else list(checks)


def claim_row(claim: Claim, evidence: Evidence) -> dict[str, Any]:
    """One row of the report: the claim, its checks, their tallies and the verdict."""
    checks = claim.measure(evidence, VERDICT_GAINS if claim.per_gains else ())
    row: dict[str, Any] = {
        "id": claim.id,
        "sentence": claim.sentence,
        "where": claim.where,
        "quantity": claim.quantity,
        "paper_value": claim.paper_value,
        "figure": claim.figure,
        "rule": claim.rule_text(),
        "verdict": claim.rule.verdict(_primary(checks)).value,
        "verdict_tuned": (
            claim.rule.verdict(tuned).value
            if (tuned := [c for c in checks if c.gains == "tuned"]) and _has_paper(checks)
            else None
        ),
        "paper_gains": _held(checks, "paper") or _held(checks, "none"),
        "tuned_gains": _held(checks, "tuned"),
        "table1_runs": None,
        "checks": [c.to_json_dict() for c in checks],
    }
    if claim.per_gains:
        runs = len(TABLE1[STRUCTURES[0]])
        holding = [
            run
            for run in range(1, runs + 1)
            if all(c.holds for c in claim.measure(evidence, (f"run{run}",)))
        ]
        row["table1_runs"] = {"held": len(holding), "of": runs, "runs": holding}
    return row


def verdict_counts(rows: list[dict[str, Any]]) -> dict[str, int]:
    """How many claims got each verdict."""
    return {v.value: sum(1 for r in rows if r["verdict"] == v.value) for v in Verdict}


def _gains_summary(evidence: Evidence) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for structure in STRUCTURES:
        tuned = evidence.tuned[structure]
        best = tuned.best
        out[str(structure)] = {
            "run5": {
                "gains": evidence.gains(structure, f"run{SELECTED_RUN}"),
                "J": evidence.table1[structure][SELECTED_RUN - 1].J,
            },
            "tuned": {"gains": dict(best.gains), "J": best.J},
            "table1_J": [row.J for row in evidence.table1[structure]],
            "tuned_J": [run.J for run in tuned.runs],
            "tuned_preferred_run": tuned.summary.preferred_run_index,
        }
    return out


def _repeatability_summary(evidence: Evidence) -> dict[str, Any]:
    return {str(s): comparison.to_dict() for s, comparison in evidence.repeatability.items()}


@contextmanager
def progress_bar(total: int, enabled: bool | None) -> Iterator[Tick]:
    """A :data:`Tick` advancing a tqdm bar on stderr (None: only when stderr is a terminal)."""
    disable = None if enabled is None else not enabled
    with tqdm(total=total, desc="reproduce", unit="run", file=sys.stderr, disable=disable) as bar:

        def tick(label: str) -> None:
            bar.set_postfix_str(label, refresh=False)
            bar.update()

        yield tick


def total_units(config: ReproductionConfig) -> int:
    """Progress units of a reproduction (optimiser runs, mostly)."""
    return measure_units(config) + sensitivity_study.units(config) + 1


def reproduce(config: ReproductionConfig, *, progress: bool | None = None) -> Reproduction:
    """Measure everything, decide every claim and run the sensitivity study.

    Parameters
    ----------
    config
        Runs, budget, seed and the figure noise.
    progress
        Show a progress bar on stderr (None: when stderr is a terminal).
    """
    start = time.perf_counter()
    with progress_bar(total_units(config), progress) as tick:
        evidence = measure(config, tick)
        rows = [claim_row(claim, evidence) for claim in CLAIMS]
        tick("claims")
        sensitivity = sensitivity_study.sensitivity(config, tick)
    report = {
        "schema": SCHEMA,
        "config": config.to_json_dict(),
        "environment": environment(),
        "verdict_counts": verdict_counts(rows),
        "claims": rows,
        "gains": _gains_summary(evidence),
        "repeatability": _repeatability_summary(evidence),
        "sensitivity": {
            "rows": [row.to_dict() for row in sensitivity],
            "closest": sensitivity_study.closest(sensitivity),
        },
        "seconds": time.perf_counter() - start,
    }
    return Reproduction(report=report, evidence=evidence)
