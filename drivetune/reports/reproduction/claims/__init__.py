"""The paper's claims, one entry each: its sentence, where it is, what is measured, the rule.

Every :class:`Claim` names the section, figure or table it comes from, the quantity drivetune
measures for it, the paper's own number where the paper gives one, the figure file of this report
that shows it, and its :class:`~drivetune.reports.reproduction.verdicts.Rule`. ``measure`` turns
the :class:`~drivetune.reports.reproduction.measurements.Evidence` into checks. Claims about the
responses of a gain set are measured with Table 1's run 5 and with drivetune's tuned gains (both
count towards the verdict) and, for the spread, with every run of Table 1 on its own.

Sentences are condensed from Kahsay et al., *Energies* 2026, 19(1), 32.
"""

from __future__ import annotations

from drivetune.reports.reproduction.claims import (
    bench,
    design,
    optimisers,
    poles,
    responses,
    table1,
)
from drivetune.reports.reproduction.claims.base import MARGIN, VERDICT_GAINS, Claim
from drivetune.reports.reproduction.claims.bench import (
    BENCH_FIGURE,
    BENCH_LABEL,
    EFFECTIVE_RATIO,
    SLIGHTLY,
)

__all__ = [
    "BENCH_FIGURE",
    "BENCH_LABEL",
    "CLAIMS",
    "EFFECTIVE_RATIO",
    "MARGIN",
    "SLIGHTLY",
    "VERDICT_GAINS",
    "Claim",
]

#: Every claim, in the paper's order: one group a module.
CLAIMS: tuple[Claim, ...] = (
    *design.CLAIMS,
    *table1.CLAIMS,
    *poles.CLAIMS,
    *responses.CLAIMS,
    *optimisers.CLAIMS,
    *bench.CLAIMS,
)
