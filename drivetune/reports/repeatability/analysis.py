"""The statistics of a repeatability study, as JSON-safe data (pure: no engine, no files).

Per structure, the *best seen* is the lowest J any optimiser reached; a run *succeeds* at
tolerance ``t`` when its J is at most ``best + t·|best|``. Per structure × optimiser the report
holds the J statistics, the spread of each gain, the success rate, the evaluations every run
needed to reach each target with COCO's expected running time (the data of the runtime ECDF),
the best-so-far J at fixed budgets (evaluations), and the runs themselves. Per structure,
every pair of optimisers is compared by a two-sided Mann–Whitney U test (Holm-adjusted over
the structure's pairs) and the Vargha–Delaney A12. All statistics come from
:mod:`drivetune.reports.stats`.

A multi-objective problem (issue 22) is compared by the hypervolume of each run's front
instead of J (``"measure": "hypervolume"``): per optimiser its distribution over the runs
(``best`` the largest), the pairs' tests on it, and with a reference front each run's IGD+
against it (smaller is better). The best seen, targets, fixed-target and fixed-budget read-outs
are then of the run's history, which holds minus the hypervolume (a run succeeds at ``t`` when
its hypervolume is at least ``(1 − t)`` times the largest seen).
"""

from __future__ import annotations

import math
import os
import platform
from collections.abc import Sequence
from typing import Any, cast

import numpy as np

from drivetune.host import cpu_description
from drivetune.jobs.summary import summarize_fitness
from drivetune.reports.repeatability.study import BenchConfig, RunRecord, StudyRuns
from drivetune.reports.stats import (
    Sample,
    best_at_evaluations,
    compare_samples,
    evaluations_to_target,
    expected_running_time,
    success_rate,
    success_threshold,
)

SCHEMA = "drivetune.repeatability/2"


def percent_label(fraction: float) -> str:
    """Return ``0.001 -> "0.1%"``, ``0.3 -> "30%"``: the key of a tolerance or budget fraction."""
    return f"{fraction * 100:g}%"


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None


def gain_spread(
    records: Sequence[RunRecord], names: Sequence[str], bounds: np.ndarray
) -> dict[str, dict[str, float]]:
    """Return per gain the min, median, max and sample std across runs, and the range's share of
    the box width (``(max − min) / (hi − lo)``)."""
    gains = np.array([r.x for r in records], dtype=np.float64)
    spread: dict[str, dict[str, float]] = {}
    for column, name in enumerate(names):
        values = gains[:, column]
        width = float(bounds[column, 1] - bounds[column, 0])
        spread[name] = {
            "min": float(values.min()),
            "median": float(np.median(values)),
            "max": float(values.max()),
            "std": float(values.std(ddof=1)) if values.size > 1 else 0.0,
            "range_of_box": float((values.max() - values.min()) / width),
        }
    return spread


def fixed_target(records: Sequence[RunRecord], target: float) -> dict[str, Any]:
    """Return the success rate, per-run evaluations to ``target`` and the ERT (None if inf)."""
    runtimes = [evaluations_to_target(r.history, target) for r in records]
    ert = expected_running_time(runtimes, [r.nfev for r in records])
    return {
        "target": target,
        "rate": success_rate([r.score for r in records], target),
        "evaluations": runtimes,
        "ert": _finite_or_none(ert),
    }


def fixed_budget(
    records: Sequence[RunRecord], evaluations: float, best: float | None = None
) -> dict[str, Any]:
    """Return every run's best-so-far J after ``evaluations``, their median and worst (None
    when some run had not finished its first iteration), and with ``best`` the same as relative
    gaps ``(J − best) / |best|``."""
    values = [best_at_evaluations(r.history, evaluations) for r in records]
    complete = all(v is not None for v in values)
    known = np.array([v for v in values if v is not None], dtype=np.float64)
    summary: dict[str, Any] = {
        "evaluations": evaluations,
        "values": values,
        "median": float(np.median(known)) if complete else None,
        "worst": float(known.max()) if complete else None,
    }
    if best is not None:
        scale = abs(best) or 1.0
        for key in ("median", "worst"):
            value = summary[key]
            summary[f"{key}_gap"] = None if value is None else (value - best) / scale
    return summary


def run_json(record: RunRecord, names: Sequence[str]) -> dict[str, Any]:
    """Return one run as JSON-safe data (without its wall time)."""
    return {
        "index": record.index,
        "seed": record.seed,
        "study_seed": record.study_seed,
        "J": record.J,
        **({} if record.hypervolume is None else {"hypervolume": record.hypervolume}),
        "gains": dict(zip(names, record.x, strict=True)),
        "nfev": record.nfev,
        "nit": record.nit,
        "history": [list(row) for row in record.history],
    }


def structure_report(
    config: BenchConfig,
    structure: int,
    cells: dict[str, list[RunRecord]],
    names: Sequence[str],
    bounds: np.ndarray,
) -> dict[str, Any]:
    """Return the report of one structure: best seen, targets, per-optimiser statistics, pairs
    (by hypervolume for a multi-objective problem, with IGD+ given a reference front)."""
    by_hypervolume = all(r.hypervolume is not None for o in config.optimizers for r in cells[o])
    best = min(r.score for o in config.optimizers for r in cells[o])
    samples = [
        Sample(o, tuple(cast(float, r.hypervolume) if by_hypervolume else r.J for r in cells[o]))
        for o in config.optimizers
    ]
    pairs = compare_samples(samples, maximise=by_hypervolume)["pairs"] if len(samples) > 1 else []
    targets = {percent_label(t): success_threshold(best, t) for t in config.tolerances}
    optimizers: dict[str, Any] = {}
    for optimizer, sample in zip(config.optimizers, samples, strict=True):
        records = cells[optimizer]
        J = summarize_fitness([r.score for r in records])
        optimizers[optimizer] = {
            "J": summarize_fitness([r.J for r in records]),
            **(front_quality(config, records, sample) if by_hypervolume else {}),
            "median_gap": (cast(float, J["median"]) - best) / abs(best),
            "gains": gain_spread(records, names, bounds),
            "success": {label: fixed_target(records, t) for label, t in targets.items()},
            "fixed_budget": {str(n): fixed_budget(records, n, best) for n in config.fixed_budgets},
            "runs": [run_json(r, names) for r in records],
        }
    return {
        "measure": "hypervolume" if by_hypervolume else "J",
        "gain_names": list(names),
        "bounds": {n: [float(lo), float(hi)] for n, (lo, hi) in zip(names, bounds, strict=True)},
        "best_seen": best,
        "targets": targets,
        "optimizers": optimizers,
        "pairs": pairs,
    }


def front_quality(
    config: BenchConfig, records: Sequence[RunRecord], sample: Sample
) -> dict[str, Any]:
    """Return the hypervolume distribution of one optimiser's runs and, given the config's
    reference front, the IGD+ of every run's front against it (pymoo's indicators)."""
    from drivetune.engine.objectives import to_minimised
    from drivetune.optimizers.front import igd_plus

    quality: dict[str, Any] = {"hypervolume": summarize_fitness(sample.values, maximise=True)}
    if config.reference_front is not None:
        names = (config.problem or {})["objectives"]
        reference = to_minimised(names, np.array(config.reference_front, dtype=np.float64))
        values = [igd_plus(np.array(r.front, dtype=np.float64), reference) for r in records]
        quality["igd_plus"] = {**summarize_fitness(values), "values": values}
    return quality


def determinism(study: StudyRuns) -> list[dict[str, Any]]:
    """Return, per cell, whether run 0 repeated with its seed reproduced itself bit for bit."""
    return [
        {
            "structure": structure,
            "optimizer": optimizer,
            "run": 0,
            "identical": study.runs[(structure, optimizer)][0].same_result(repeat),
        }
        for (structure, optimizer), repeat in study.repeats.items()
    ]


def environment() -> dict[str, str]:
    """Return the versions that a result depends on."""
    import numba
    import scipy

    import drivetune

    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "drivetune": getattr(drivetune, "__version__", "unknown"),
        "machine": platform.machine(),
        "cpu": cpu_description(),
        "cores": str(
            len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
        ),
    }


def build_report(
    config: BenchConfig,
    study: StudyRuns,
    problems: dict[int, tuple[Sequence[str], np.ndarray]],
) -> dict[str, Any]:
    """Assemble the JSON report of a finished study.

    Parameters
    ----------
    config
        The study.
    study
        Its runs and determinism repeats.
    problems
        Per structure, the gain names and the ``(d, 2)`` box.

    Returns
    -------
    dict
        ``schema``, ``config``, ``environment``, ``structures`` (by structure number as a string,
        see :func:`structure_report`), ``determinism`` and ``timing`` — the only section that
        differs between two executions of the same configuration.
    """
    structures = {}
    for structure in config.structures:
        cells = {o: study.runs[(structure, o)] for o in config.optimizers}
        names, bounds = problems[structure]
        structures[str(structure)] = structure_report(config, structure, cells, names, bounds)
    return {
        "schema": SCHEMA,
        "config": config.to_json_dict(),
        "environment": environment(),
        "structures": structures,
        "determinism": determinism(study),
        "timing": {
            "study_seconds": study.seconds,
            "median_run_seconds": {
                f"{s}/{o}": float(np.median([r.seconds for r in records]))
                for (s, o), records in study.runs.items()
            },
        },
    }


def without_timing(report: dict[str, Any]) -> dict[str, Any]:
    """Return the report without its ``timing`` section (what must repeat exactly)."""
    return {k: v for k, v in report.items() if k != "timing"}
