"""Claims of Fig. 9: the closed-loop poles over the inertia sweep."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from drivetune.engine.stability import StabilitySweep
from drivetune.reports.reproduction.claims.base import Claim, Measure, gains_label, name_label
from drivetune.reports.reproduction.measurements import (
    STRUCTURES,
    Evidence,
)
from drivetune.reports.reproduction.verdicts import (
    AtLeast,
    Check,
    Less,
    More,
    Rule,
)


def _poles(evidence: Evidence, structure: int, name: str) -> StabilitySweep:
    return evidence.evaluation(structure, name).stability


def _fig9_stable(evidence: Evidence, names: Sequence[str]) -> list[Check]:
    checks = []
    for name in names:
        for structure in STRUCTURES:
            sweep = _poles(evidence, structure, name)
            for model, stable in (
                ("eqs. (6)-(7)", sweep.reduced.stable),
                ("full sampled-data loop", sweep.full_loop.stable),
            ):
                checks.append(
                    FIG9_STABLE_RULE.check(
                        f"{name_label(name)}, S{structure}, {model}",
                        gains_label(name),
                        value=float(sum(stable)) / len(stable),
                    )
                )
    return checks


def _over_sweep(
    rule: Rule, per_scale: Callable[[StabilitySweep], list[float]], *, a: int, b: int
) -> Measure:
    """Checks of ``rule`` on ``a = per_scale(sweep of S{a})`` against S{b}'s, per inertia."""

    def measure(evidence: Evidence, names: Sequence[str]) -> list[Check]:
        checks = []
        for name in names:
            first, second = (_poles(evidence, s, name) for s in (a, b))
            for scale, va, vb in zip(
                first.t2_scales, per_scale(first), per_scale(second), strict=True
            ):
                checks.append(
                    rule.check(
                        f"{name_label(name)}, T2 = {scale:g}·T2n", gains_label(name), a=va, b=vb
                    )
                )
        return checks

    return measure


def _dominant_poles(sweep: StabilitySweep) -> list[float]:
    """Real part of the rightmost reduced pole at each inertia of a sweep."""
    return [max(p[0] for p in row) for row in sweep.reduced.poles]


def _min_damping(sweep: StabilitySweep) -> list[float]:
    """Minimum damping ratio of the reduced poles at each inertia of a sweep."""
    return list(sweep.reduced.min_damping)


FIG9_STABLE_RULE = AtLeast("the share of the T2n…5·T2n sweep that is stable", 1.0)
FIG9_LEFT_RULE = Less("S1's dominant pole (real part)", "S3's", 0.0)
FIG9_DAMPED_RULE = More("S3's minimum damping ratio", "S1's")


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "fig9_stable",
        "The poles of both structures stay in the left half-plane for T2 from T2n to 5·T2n.",
        "§3.4.2, Fig. 9",
        "share of the sweep T2n…5·T2n (9 points) with every pole in the left half-plane "
        "(reduced model (6)-(7), and the full sampled-data loop with observer and lag)",
        "stable over the whole sweep",
        "fig09_poles",
        FIG9_STABLE_RULE,
        _fig9_stable,
    ),
    Claim(
        "fig9_s1_farther_left",
        "The poles of Structure 1 lie farther to the left, indicating a slightly faster response.",
        "§3.4.2, Fig. 9",
        "real part of the dominant (rightmost) pole of (6)/(7), S1 against S3, over the sweep",
        None,
        "fig09_poles",
        FIG9_LEFT_RULE,
        _over_sweep(FIG9_LEFT_RULE, _dominant_poles, a=1, b=3),
    ),
    Claim(
        "fig9_s3_more_stable",
        "Structure 3's poles are closer to the imaginary axis, a slightly slower but more "
        "stable behaviour.",
        "§3.4.2, Fig. 9",
        "minimum damping ratio of the poles of (6)/(7) (higher = more stable), S3 against S1",
        None,
        "fig09_poles",
        FIG9_DAMPED_RULE,
        _over_sweep(FIG9_DAMPED_RULE, _min_damping, a=3, b=1),
    ),
)
