"""The :class:`Claim` record and the building blocks its measures are made of (comparisons per
condition, per structure, over inertia), shared by every group of claims."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from drivetune.engine.metrics import Metrics
from drivetune.engine.paper import SELECTED_RUN
from drivetune.reports.reproduction.measurements import (
    STRUCTURES,
    Evidence,
    inertia_label,
    speed_label,
)
from drivetune.reports.reproduction.verdicts import (
    AGGREGATION,
    CannotCheck,
    Check,
    Rule,
)

#: The gain sets whose checks decide a response claim: the paper's run 5 and drivetune's optimum.
VERDICT_GAINS: tuple[str, ...] = (f"run{SELECTED_RUN}", "tuned")
#: Relative margin below which two response numbers count as a tie, not as "faster"/"higher".
MARGIN = 0.02
#: Torque at or above this share of the 3 p.u. limit "reaches the saturation limit".
SATURATED = 0.99

Measure = Callable[[Evidence, Sequence[str]], list[Check]]


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and how it is checked.

    Attributes
    ----------
    id
        Stable identifier (``fig10_s3_faster``).
    sentence
        The claim in one sentence.
    where
        Section, figure or table.
    quantity
        What drivetune measures.
    paper_value
        The paper's own number or statement of the quantity, when it gives one.
    figure
        The stem of this report's PNG that shows the evidence.
    rule
        The verdict rule.
    measure
        Evidence and gain-set names → checks.
    per_gains
        Whether the checks depend on a gain set (then the spread over Table 1's runs is shown).
    also
        Further rules some of the checks use (a claim with two predicates, e.g. faster *and*
        without overshoot); the verdict aggregates all checks alike.
    """

    id: str
    sentence: str
    where: str
    quantity: str
    paper_value: str | None
    figure: str | None
    rule: Rule
    measure: Measure
    per_gains: bool = True
    also: tuple[Rule, ...] = ()

    def rule_text(self) -> str:
        """Every predicate of the claim in words, then the aggregation."""
        statements = [r.statement() for r in (self.rule, *self.also)]
        if isinstance(self.rule, CannotCheck):
            return self.rule.describe()
        return "; ".join(statements) + f"; {AGGREGATION}"


def defined(metrics: Metrics, name: str) -> float:
    """A metric that every response defines (an ITAE, the score), as a float."""
    value = metrics[name]
    if value is None:
        raise ValueError(f"{name}: undefined for this response")
    return value


def gains_label(name: str) -> str:
    return "tuned" if name == "tuned" else "paper"


def name_label(name: str) -> str:
    return "drivetune optimum" if name == "tuned" else name.replace("run", "run ")


def compare(
    rule: Rule,
    metric: str,
    speeds: Sequence[float],
    inertias: Sequence[float],
    *,
    a: int,
    b: int,
) -> Measure:
    """Checks of ``rule`` on ``a = metric(S{a})`` against ``b = metric(S{b})`` per condition."""

    def measure(evidence: Evidence, names: Sequence[str]) -> list[Check]:
        checks = []
        for name in names:
            fa, fb = evidence.figure(a, name), evidence.figure(b, name)
            for speed in speeds:
                for scale in inertias:
                    s, i = speed_label(speed), inertia_label(scale)
                    checks.append(
                        rule.check(
                            f"{name_label(name)}, {s}, {i}",
                            gains_label(name),
                            a=fa.metrics[s][i][metric],
                            b=fb.metrics[s][i][metric],
                        )
                    )
        return checks

    return measure


def each_structure(
    rule: Rule, metric: str, speed: float, inertias: Sequence[float], structures: Sequence[int]
) -> Measure:
    """Checks of a one-value rule on ``metric`` per structure and inertia."""

    def measure(evidence: Evidence, names: Sequence[str]) -> list[Check]:
        checks = []
        for name in names:
            for structure in structures:
                figure = evidence.figure(structure, name)
                for scale in inertias:
                    s, i = speed_label(speed), inertia_label(scale)
                    checks.append(
                        rule.check(
                            f"{name_label(name)}, S{structure}, {s}, {i}",
                            gains_label(name),
                            value=figure.metrics[s][i][metric],
                        )
                    )
        return checks

    return measure


def series_over_inertia(rule: Rule, metric: str, speed: float) -> Measure:
    """Checks of a sequence rule on ``metric`` at T2n, 2·T2n, 3·T2n, per structure."""

    def measure(evidence: Evidence, names: Sequence[str]) -> list[Check]:
        checks = []
        for name in names:
            for structure in STRUCTURES:
                rows = evidence.figure(structure, name).metrics[speed_label(speed)]
                values = {label: rows[label][metric] for label in ("T2n", "2T2n", "3T2n")}
                checks.append(
                    rule.check(
                        f"{name_label(name)}, S{structure}, {speed_label(speed)}",
                        gains_label(name),
                        **values,
                    )
                )
        return checks

    return measure


def joined(*measures: Measure) -> Measure:
    def measure(evidence: Evidence, names: Sequence[str]) -> list[Check]:
        return [check for m in measures for check in m(evidence, names)]

    return measure


LOW = (0.05,)
LOW_MODERATE = (0.25, 0.5)
ALL_SPEEDS = (0.05, 0.25, 0.5, 1.0)
INERTIAS = (1.0, 2.0, 3.0)


def s1_s3(rule: Rule, metric: str, speeds: Sequence[float], inertias: Sequence[float]) -> Measure:
    """``a`` = S1, ``b`` = S3: claims that Structure 1 is lower."""
    return compare(rule, metric, speeds, inertias, a=1, b=3)


def s3_s1(rule: Rule, metric: str, speeds: Sequence[float], inertias: Sequence[float]) -> Measure:
    """``a`` = S3, ``b`` = S1: claims that Structure 3 is lower."""
    return compare(rule, metric, speeds, inertias, a=3, b=1)
