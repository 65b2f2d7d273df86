"""Claims of §3.4.1: Table 1's runs (eq. 23), their metrics (Fig. 8, eqs. 24-25) and run 5."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from drivetune.engine import DEFAULT_BOUNDS, METRIC_INERTIAS
from drivetune.engine.metrics import Metrics
from drivetune.engine.paper import SELECTED_RUN
from drivetune.jobs.selection import Candidate, select_preferred_run
from drivetune.reports.reproduction.claims.base import Claim
from drivetune.reports.reproduction.measurements import (
    STRUCTURES,
    Evidence,
)
from drivetune.reports.reproduction.verdicts import (
    AtLeast,
    AtMost,
    Check,
    Equals,
    RankAtMost,
)


def _table1_J(evidence: Evidence, structure: int) -> np.ndarray:
    return np.array([row.J for row in evidence.table1[structure]])


def _table1_spread(evidence: Evidence, _names: Sequence[str]) -> list[Check]:
    checks = []
    for structure in STRUCTURES:
        J = _table1_J(evidence, structure)
        checks.append(
            TABLE1_SPREAD_RULE.check(
                f"Table 1, S{structure}", "paper", value=float((J.max() - J.min()) / J.min())
            )
        )
        tuned = np.array([run.J for run in evidence.tuned[structure].runs])
        checks.append(
            TABLE1_SPREAD_RULE.check(
                f"drivetune's {tuned.size} runs, S{structure}",
                "tuned",
                value=float((tuned.max() - tuned.min()) / tuned.min()),
            )
        )
    return checks


def _table1_optimal(evidence: Evidence, _names: Sequence[str]) -> list[Check]:
    checks = []
    for structure in STRUCTURES:
        J = _table1_J(evidence, structure)
        optimum = evidence.tuned[structure].best.J
        for label, value in (
            (f"run {SELECTED_RUN}", J[SELECTED_RUN - 1]),
            ("best run of Table 1", J.min()),
        ):
            checks.append(
                TABLE1_OPTIMAL_RULE.check(
                    f"S{structure}, {label}",
                    "paper",
                    value=float((value - optimum) / optimum),
                )
            )
    return checks


def _gain_range(gains: Sequence[dict[str, float]], name: str, structure: int) -> float:
    values = np.array([g[name] for g in gains])
    lo, hi = DEFAULT_BOUNDS[structure][name]
    return float((values.max() - values.min()) / (hi - lo))


def _table1_differ(evidence: Evidence, _names: Sequence[str]) -> list[Check]:
    checks = []
    for structure in STRUCTURES:
        feedback = [n for n in ("k1", "k4", "k7") if n in DEFAULT_BOUNDS[structure]]
        for label, gains, kind in (
            ("Table 1", [row.gains for row in evidence.table1[structure]], "paper"),
            ("drivetune's runs", [run.gains for run in evidence.tuned[structure].runs], "tuned"),
        ):
            widest = max(feedback, key=lambda n: _gain_range(gains, n, structure))
            checks.append(
                TABLE1_DIFFER_RULE.check(
                    f"{label}, S{structure}, widest feedback gain {widest}",
                    kind,
                    value=_gain_range(gains, widest, structure),
                )
            )
    return checks


def _fig8_metrics(evidence: Evidence, structure: int, kind: str) -> list[Mapping[str, Metrics]]:
    if kind == "paper":
        return [row.metrics for row in evidence.table1[structure]]
    return [run.metrics.by_inertia for run in evidence.tuned[structure].runs]


FIG8_METRICS: tuple[str, ...] = ("rmse_track", "rmse_tors", "itae_track", "itae_tors")


def _fig8_similar(evidence: Evidence, _names: Sequence[str]) -> list[Check]:
    checks = []
    for kind in ("paper", "tuned"):
        for structure in STRUCTURES:
            runs = _fig8_metrics(evidence, structure, kind)
            for inertia in METRIC_INERTIAS:
                for metric in FIG8_METRICS:
                    values = np.array([m[inertia][metric] for m in runs])
                    checks.append(
                        FIG8_RULE.check(
                            f"{'Table 1' if kind == 'paper' else 'drivetune'}, S{structure}, "
                            f"{inertia}, {metric}",
                            kind,
                            value=float((values.max() - values.min()) / np.median(values)),
                        )
                    )
    return checks


def _run5_errors(evidence: Evidence, _names: Sequence[str]) -> list[Check]:
    checks = []
    for structure in STRUCTURES:
        runs = _fig8_metrics(evidence, structure, "paper")
        for inertia in METRIC_INERTIAS:
            for metric in FIG8_METRICS:
                values = np.array([m[inertia][metric] for m in runs])
                rank = int(np.sum(values < values[SELECTED_RUN - 1])) + 1
                checks.append(
                    RUN5_ERRORS_RULE.check(
                        f"S{structure}, {inertia}, {metric}",
                        "paper",
                        rank=float(rank),
                        value=float(values[SELECTED_RUN - 1]),
                        best=float(values.min()),
                    )
                )
    return checks


def _run5_selection(evidence: Evidence, _names: Sequence[str]) -> list[Check]:
    checks = []
    for structure in STRUCTURES:
        candidates = [
            Candidate(index=i, J=row.J, gains=row.gains)
            for i, row in enumerate(evidence.table1[structure])
        ]
        bounds = {n: list(b) for n, b in DEFAULT_BOUNDS[structure].items()}
        for tolerance in (0.01, 0.05):
            chosen = select_preferred_run(candidates, bounds, tolerance=tolerance)
            checks.append(
                RUN5_SELECTION_RULE.check(
                    f"S{structure}, smallest feedback gains within {tolerance:.0%} of the best J",
                    "paper",
                    value=None if chosen is None else float(chosen + 1),
                )
            )
    return checks


TABLE1_SPREAD_RULE = AtMost("(max J − min J) / min J over the runs", 0.01)
TABLE1_OPTIMAL_RULE = AtMost("the gap (J − optimum) / optimum", 0.005)
TABLE1_DIFFER_RULE = AtLeast("the widest range of a feedback gain across runs / its box", 0.05)
FIG8_RULE = AtMost("(max − min) / median of the metric over the runs", 0.10)
RUN5_ERRORS_RULE = RankAtMost("run 5's metric (rank 1 = smallest of 12)", 3)
RUN5_SELECTION_RULE = Equals("the run drivetune's rule picks (MODEL.md §9)", float(SELECTED_RUN))


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "table1_near_equal",
        "The 12 BiOA runs of Table 1 reach near-equal results.",
        "§3.4.1, Table 1",
        "relative spread of J (eq. 23) over the runs",
        None,
        "table1_J",
        TABLE1_SPREAD_RULE,
        _table1_spread,
        per_gains=False,
    ),
    Claim(
        "table1_optimal",
        "Table 1's gains are the optimum of the objective (eq. 23) BiOA was run on.",
        "§3.4.1, Table 1, eq. (23)",
        "gap of Table 1's J to the best J of drivetune's study",
        None,
        "table1_J",
        TABLE1_OPTIMAL_RULE,
        _table1_optimal,
        per_gains=False,
    ),
    Claim(
        "table1_gains_differ",
        "Although the errors are similar, the optimised gains differ from run to run, "
        "especially the additional-feedback gains.",
        "§3.4.1, Table 1",
        "range of the most spread feedback gain across runs, as a share of its search box",
        None,
        "table1_J",
        TABLE1_DIFFER_RULE,
        _table1_differ,
        per_gains=False,
    ),
    Claim(
        "fig8_similar",
        "RMSE and ITAE of tracking and torsion are small and similar for all runs at T2n, "
        "3·T2n and 5·T2n.",
        "§3.4.1, Fig. 8, eqs. (24)-(25)",
        "relative spread (max − min) / median of each metric over the runs",
        None,
        "fig08_metrics",
        FIG8_RULE,
        _fig8_similar,
        per_gains=False,
    ),
    Claim(
        "run5_minimal_errors",
        "Run 5 is selected for its minimal trajectory-tracking and torsional errors.",
        "§3.4.1, Fig. 8",
        "rank of run 5 among Table 1's 12 runs in each metric at each inertia",
        "run 5",
        "fig08_metrics",
        RUN5_ERRORS_RULE,
        _run5_errors,
        per_gains=False,
    ),
    Claim(
        "run5_smallest_feedback",
        "Run 5 is selected because its additional-feedback gains are the smallest, which "
        "minimises noise.",
        "§3.4.1, Table 1",
        "the run the rule of MODEL.md §9 (smallest normalised k1, k4, k7 among runs within "
        "1 % / 5 % of the best J) picks from Table 1",
        "run 5",
        "table1_J",
        RUN5_SELECTION_RULE,
        _run5_selection,
        per_gains=False,
    ),
)
