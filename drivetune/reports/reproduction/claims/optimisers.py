"""Claims of the optimiser comparison: BiOA against PSO and GWO, and its repeatability."""

from __future__ import annotations

from collections.abc import Sequence

from drivetune.reports.reproduction.claims.base import Claim
from drivetune.reports.reproduction.measurements import (
    Evidence,
)
from drivetune.reports.reproduction.verdicts import (
    AtMost,
    Check,
    Significant,
)


def _bioa_superior(evidence: Evidence, _names: Sequence[str]) -> list[Check]:
    checks = []
    for structure, comparison in evidence.repeatability.items():
        for pair in comparison.pairs:
            if pair.a != "bioa":
                continue
            checks.append(
                BIOA_RULE.check(
                    f"S{structure}, BiOA against {pair.b.upper()}",
                    "tuned",
                    a12=pair.a12,
                    p_holm=pair.p_holm,
                )
            )
    return checks


def _bioa_repeatable(evidence: Evidence, _names: Sequence[str]) -> list[Check]:
    checks = []
    for structure, comparison in evidence.repeatability.items():
        J = comparison.optimizers["bioa"].J
        if J.worst is None or J.best is None:
            raise ValueError(f"S{structure}: BiOA has no runs")
        checks.append(
            BIOA_SPREAD_RULE.check(
                f"S{structure}, {J.count} BiOA runs", "tuned", value=(J.worst - J.best) / J.best
            )
        )
    return checks


BIOA_RULE = Significant("BiOA's J tends to be lower")
BIOA_SPREAD_RULE = AtMost("(worst − best) / best J of BiOA's runs", 0.001)


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "bioa_superior",
        "BiOA is superior to GWO and PSO (after [35]), so it is used to tune the gains.",
        "§3.4.1",
        "J of 12 runs each at equal budgets, with drivetune's tuned BiOA (bioa's ablation-chosen "
        "defaults, not Algorithm 1 as printed: bioa:paper): A12 and Holm-adjusted Mann-Whitney p",
        None,
        "optimizers",
        BIOA_RULE,
        _bioa_superior,
        per_gains=False,
    ),
    Claim(
        "bioa_repeatable",
        "Small, similar errors over all runs confirm the accuracy and stability of BiOA.",
        "§3.4.1, Fig. 8",
        "relative spread of J over the runs of drivetune's tuned BiOA (bioa's ablation-chosen "
        "defaults, not Algorithm 1 as printed)",
        None,
        "optimizers",
        BIOA_SPREAD_RULE,
        _bioa_repeatable,
        per_gains=False,
    ),
)
