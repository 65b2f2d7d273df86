"""The CI regression gate: rerun a reduced repeatability study and compare it with a baseline.

The committed baseline (``bench/baseline/repeatability-gate.json``) holds the reduced study's
configuration and report, the engine throughput ratio measured with it and the floor derived
from that ratio, the gate's thresholds, and the objective at fixed candidates. The gate reruns
the baseline's configuration and fails when

- **determinism** breaks: run 0 of some structure × optimiser, repeated with its seed, does not
  reproduce its history bit for bit;
- an optimiser's **J distribution** on a structure shifts significantly *and* substantially to
  worse values: the exact two-sided Mann–Whitney p (:func:`~drivetune.reports.stats.
  exact_mann_whitney`: every one of the ``C(20, 10) = 184,756`` splits of 10 + 10 runs
  enumerated, ties included) below ``alpha`` after Holm's adjustment over all the structure ×
  optimiser cells (so the whole gate's false-alarm rate, when a change merely reshuffles
  trajectories, stays below ``alpha``); Vargha–Delaney ``A12(current, baseline) − 0.5`` above
  ``a12_margin`` (current runs tend to score higher); and the Hodges–Lehmann shift of J above
  ``min_relative_shift`` of the baseline's median J (so a 1e-10 shift of a converged cell,
  however consistent, is not "substantial");
- the **objective** at the fixed candidates (:data:`FINGERPRINT_ROWS`) differs from the
  baseline's beyond ``objective_rtol``: the J distributions would be compared across different
  objectives; an intended change regenerates the baseline with ``scripts/bench-gate --update``;
- **engine throughput**, as the ratio of :mod:`~drivetune.reports.repeatability.throughput`,
  falls below the baseline's floor;
- the rerun does not use the baseline's configuration.

At 10 runs per side the smallest exact two-sided p is ``2 / 184,756 = 1.08e-5``; after Holm over
``m`` cells the smallest adjusted p is ``m`` times that (16 cells: 1.7e-4), far below ``alpha``
= 0.01, so a lone cell that got consistently worse can fail the gate. :func:`smallest_holm_p`
computes it and the gate prints it. A significant improvement is reported as a note (the
baseline is stale). :func:`compare_to_baseline` decides from JSON alone, so it is tested on
crafted inputs.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from drivetune.reports.repeatability.analysis import without_timing
from drivetune.reports.repeatability.benchmark import run_benchmark
from drivetune.reports.repeatability.study import BenchConfig, problem_of
from drivetune.reports.repeatability.throughput import measure_throughput
from drivetune.reports.stats import (
    a12,
    exact_mann_whitney,
    hodges_lehmann_shift,
    holm,
    smallest_exact_p,
)
from drivetune.strict_json import InvalidJson
from drivetune.strict_json import read_file as read_json_file

GATE_SCHEMA = "drivetune.bench-gate/1"
DEFAULT_BASELINE = Path("bench/baseline/repeatability-gate.json")

DEFAULT_THRESHOLDS: dict[str, Any] = {
    "alpha": 0.01,
    "a12_margin": 0.21,
    "min_relative_shift": 1e-6,
    "p_adjust": "holm",
    "throughput_margin": 0.5,
    "objective_rtol": 1e-9,
}
"""``min_relative_shift``: a tenth of the finest target the benchmark reports (0.001 % of J), so
a shift below it is not worth a red build whatever its p. ``throughput_margin``: the floor is
this fraction of the ratio measured with the baseline — generous, because the CI machine is
shared and its timings noisy."""

FINGERPRINT_ROWS: dict[int, tuple[int, ...]] = {1: (1, 3, 5, 7), 3: (3, 5, 10, 12)}
"""Rows (1-based) of the paper's Table 1 (:data:`drivetune.engine.paper.TABLE1`) at which the
objective is fingerprinted: published gains, so each structure has its own candidates; every
one a stable loop with a J below the penalty (a penalised candidate would hide a change of the
objective behind the penalty), and their J pairwise distinct (checked by the tests). Structure
3's set includes a bound value (k1 = −0.5) and the short lag (td = 0.08)."""


@dataclass(frozen=True)
class GateResult:
    """The gate's verdict and the figures it compared.

    Attributes
    ----------
    failures
        One line per reason to fail; empty when the gate passes.
    notes
        Things worth knowing that do not fail the gate.
    distributions
        Per structure × optimiser: baseline and current median J, A12, raw and adjusted p,
        and the verdict (``ok``, ``worse``, ``better``).
    throughput
        Current ratio, baseline ratio and floor.
    determinism
        Cells checked and cells that broke.
    smallest_p
        The smallest Holm-adjusted p the comparison could reach (:func:`smallest_holm_p`).
    """

    failures: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    distributions: list[dict[str, Any]] = field(default_factory=list)
    throughput: dict[str, Any] = field(default_factory=dict)
    determinism: dict[str, Any] = field(default_factory=dict)
    smallest_p: float | None = None

    @property
    def passed(self) -> bool:
        """Whether nothing failed."""
        return not self.failures

    def to_json_dict(self) -> dict[str, Any]:
        """Return the verdict as JSON-safe data."""
        return {
            "passed": self.passed,
            "failures": list(self.failures),
            "notes": list(self.notes),
            "distributions": list(self.distributions),
            "throughput": dict(self.throughput),
            "determinism": dict(self.determinism),
            "smallest_p": self.smallest_p,
        }


def final_J(report: dict[str, Any], structure: str, optimizer: str) -> list[float]:
    """Return the J of every run of one cell of a report."""
    return [run["J"] for run in report["structures"][structure]["optimizers"][optimizer]["runs"]]


def compare_distributions(
    baseline: dict[str, Any], current: dict[str, Any], thresholds: dict[str, Any]
) -> list[dict[str, Any]]:
    """Compare every cell's J distribution of two reports of the same configuration.

    Returns
    -------
    list of dict
        ``structure``, ``optimizer``, ``baseline_median``, ``current_median``, ``a12``
        (``A12(current, baseline)``: above 0.5 the current runs score higher, i.e. worse),
        ``p_value``, ``p_adjusted`` and ``verdict``.
    """
    rows = []
    for structure, section in current["structures"].items():
        for optimizer in section["optimizers"]:
            old = final_J(baseline, structure, optimizer)
            new = final_J(current, structure, optimizer)
            _, p_value = exact_mann_whitney(new, old)
            baseline_median = _median(old)
            rows.append(
                {
                    "structure": int(structure),
                    "optimizer": optimizer,
                    "baseline_median": baseline_median,
                    "current_median": _median(new),
                    "a12": a12(new, old),
                    "relative_shift": hodges_lehmann_shift(new, old) / (abs(baseline_median) or 1),
                    "p_value": p_value,
                    "identical": old == new,
                }
            )
    raw = [row["p_value"] for row in rows]
    adjusted = holm(raw) if thresholds["p_adjust"] == "holm" else raw
    for row, p_adjusted in zip(rows, adjusted, strict=True):
        row["p_adjusted"] = p_adjusted
        shift = row["a12"] - 0.5
        substantial = (
            abs(shift) > thresholds["a12_margin"]
            and abs(row["relative_shift"]) > thresholds["min_relative_shift"]
            and (row["relative_shift"] > 0) == (shift > 0)
        )
        significant = p_adjusted < thresholds["alpha"] and substantial
        row["verdict"] = ("worse" if shift > 0 else "better") if significant else "ok"
    return rows


def smallest_holm_p(runs: int, cells: int) -> float:
    """Return the smallest Holm-adjusted p a gate of ``cells`` cells of ``runs`` runs per side
    can reach: ``cells × 2 / C(2·runs, runs)`` (capped at 1)."""
    return min(1.0, cells * smallest_exact_p(runs, runs))


def _median(values: Sequence[float]) -> float:
    ordered = sorted(values)
    middle = len(ordered) // 2
    if len(ordered) % 2:
        return ordered[middle]
    return 0.5 * (ordered[middle - 1] + ordered[middle])


def _fingerprint_failures(
    baseline: dict[str, Any], current: dict[str, Any], rtol: float
) -> list[str]:
    failures = []
    old, new = baseline.get("objective", {}), current.get("objective", {})
    for structure in sorted(set(old) | set(new)):
        before, values = old.get(structure), new.get(structure)
        if before is None or values is None or len(before) != len(values):
            failures.append(
                f"objective: the fixed candidates of Structure {structure} are not the "
                f"baseline's (baseline {before}, now {values}); regenerate the baseline "
                f"(scripts/bench-gate --update)"
            )
        elif any(not math.isclose(a, b, rel_tol=rtol) for a, b in zip(before, values, strict=True)):
            failures.append(
                f"objective: Structure {structure} at the fixed candidates scored "
                f"{_short(before)} with the baseline and {_short(values)} now, so the J "
                f"distributions would be compared across different objectives; if the change "
                f"is intended, regenerate the baseline (scripts/bench-gate --update) and commit it"
            )
    return failures


def _short(values: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:.9g}" for v in values) + "]"


def compare_to_baseline(baseline: dict[str, Any], current: dict[str, Any]) -> GateResult:
    """Decide the gate from the baseline and the current rerun (both JSON).

    Parameters
    ----------
    baseline
        The committed baseline: ``report``, ``throughput`` (``ratio``, ``floor``),
        ``thresholds`` and ``objective``.
    current
        The rerun: ``report``, ``throughput`` (``ratio``) and ``objective``.

    Returns
    -------
    GateResult
        Failures, notes and every figure compared.
    """
    thresholds = {**DEFAULT_THRESHOLDS, **baseline.get("thresholds", {})}
    result = GateResult()
    old, new = baseline["report"], current["report"]
    if old["config"] != new["config"]:
        result.failures.append(
            f"configuration: the rerun used {new['config']}, the baseline {old['config']}"
        )
        return result
    broken = [
        f"S{c['structure']} {c['optimizer']}" for c in new["determinism"] if not c["identical"]
    ]
    result.determinism.update(cells=len(new["determinism"]), broken=broken)
    if broken:
        result.failures.append(
            "determinism: run 0 repeated with its seed gave a different history in "
            + ", ".join(broken)
        )
    rows = compare_distributions(old, new, thresholds)
    result.distributions.extend(rows)
    cells = len(rows) if thresholds["p_adjust"] == "holm" else 1
    result = dataclasses.replace(result, smallest_p=smallest_holm_p(new["config"]["runs"], cells))
    for row in rows:
        cell = f"S{row['structure']} {row['optimizer']}"
        figures = (
            f"median J {row['baseline_median']:.9g} -> {row['current_median']:.9g}, "
            f"A12 {row['a12']:.2f}, p {row['p_value']:.2g} (Holm {row['p_adjusted']:.2g})"
        )
        if row["verdict"] == "worse":
            result.failures.append(f"J distribution: {cell} is worse than the baseline: {figures}")
        elif row["verdict"] == "better":
            result.notes.append(
                f"J distribution: {cell} is better than the baseline ({figures}); "
                f"consider scripts/bench-gate --update"
            )
    ratio = current["throughput"]["ratio"]
    floor = baseline["throughput"]["floor"]
    result.throughput.update(
        ratio=ratio, baseline_ratio=baseline["throughput"]["ratio"], floor=floor
    )
    if not ratio >= floor:
        result.failures.append(
            f"throughput: {ratio:.4g} kernel evaluations per reference call, below the floor "
            f"{floor:.4g} ({thresholds['throughput_margin']:g} × the baseline's "
            f"{baseline['throughput']['ratio']:.4g})"
        )
    result.failures.extend(_fingerprint_failures(baseline, current, thresholds["objective_rtol"]))
    return result


def fingerprint_candidates(structure: int) -> np.ndarray:
    """Return the fixed candidates of a structure (:data:`FINGERPRINT_ROWS` of Table 1) in the
    problem's gain order, ``(k, d)``."""
    from drivetune.engine.paper import TABLE1

    if structure not in FINGERPRINT_ROWS:
        raise ValueError(f"structures: the gate fingerprints {sorted(FINGERPRINT_ROWS)} only")
    names = problem_of(structure).gain_names
    rows = [TABLE1[structure][row - 1] for row in FINGERPRINT_ROWS[structure]]
    return np.array([[gains[name] for name in names] for gains in rows], dtype=np.float64)


def objective_fingerprint(structures: Sequence[int]) -> dict[str, list[float]]:
    """Return J at the fixed candidates (:func:`fingerprint_candidates`) of every structure."""
    fingerprint = {}
    for structure in structures:
        values = problem_of(structure).batch_objective(fingerprint_candidates(structure))
        fingerprint[str(structure)] = [float(v) for v in values]
    return fingerprint


def load_baseline(path: Path) -> dict[str, Any]:
    """Read a baseline file, checking its schema."""
    if not path.exists():
        raise ValueError(f"--baseline: {path} does not exist (create it with --update)")
    try:
        data = read_json_file(path)
    except InvalidJson as exc:
        raise ValueError(f"--baseline: {exc}") from None
    if not isinstance(data, dict) or data.get("schema") != GATE_SCHEMA:
        raise ValueError(f"--baseline: {path} is not a {GATE_SCHEMA} file")
    return data


def make_baseline(
    current: dict[str, Any], thresholds: dict[str, Any] | None = None, command: str = ""
) -> dict[str, Any]:
    """Return a baseline built from a rerun: its report, its throughput and a floor below it.

    The runs' histories and the timing are left out (the gate compares final J only; the rerun
    checks its own histories for determinism), which keeps the committed file small and its
    diffs readable.
    """
    chosen = {**DEFAULT_THRESHOLDS, **(thresholds or {})}
    throughput = dict(current["throughput"])
    throughput["floor"] = chosen["throughput_margin"] * throughput["ratio"]
    return {
        "schema": GATE_SCHEMA,
        "command": command,
        "thresholds": chosen,
        "throughput": throughput,
        "objective": current["objective"],
        "report": _without_histories(without_timing(current["report"])),
    }


def _without_histories(report: dict[str, Any]) -> dict[str, Any]:
    stripped = copy.deepcopy(report)
    for section in stripped["structures"].values():
        for cell in section["optimizers"].values():
            for run in cell["runs"]:
                run.pop("history", None)
    return stripped


def gate_config() -> BenchConfig:
    """The reduced configuration a new baseline records: Structures 1 and 3, every label of
    the benchmark (every registered optimiser, ``cmaes`` and ``auto`` included, and
    ``bioa:paper``), 10 runs of 1000 evaluations (10 runs keep the smallest exact two-sided
    Mann–Whitney p, 2/184756, far below ``alpha`` after Holm over all cells:
    :func:`smallest_holm_p`)."""
    return BenchConfig(structures=(1, 3), runs=10, budget=1000, seed=0)


def rerun(config: BenchConfig, *, progress: bool | None = None) -> dict[str, Any]:
    """Run ``config`` and measure what the gate compares: report, throughput, objective."""
    report = run_benchmark(config, progress=progress)
    return {
        "report": report,
        "throughput": measure_throughput(),
        "objective": objective_fingerprint(config.structures),
    }
