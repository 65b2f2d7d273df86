"""Claims of §3.1-3.3: pole placement (eqs. 6-16), the observer (eq. 18, Fig. 6) and Fig. 7."""

from __future__ import annotations

from collections.abc import Sequence

from drivetune.reports.reproduction.claims.base import MARGIN, Claim, defined
from drivetune.reports.reproduction.measurements import (
    Evidence,
)
from drivetune.reports.reproduction.verdicts import (
    AtMost,
    Between,
    Check,
    Decreasing,
    Increasing,
    Less,
    Similar,
)


def _pole_placement(evidence: Evidence, _names: Sequence[str]) -> list[Check]:
    rule = POLE_RULE
    return [
        rule.check(
            f"S{structure}" + (" (and S3, same gains)" if structure == 2 else ""),
            "none",
            value=data.max_distance,
        )
        for structure, data in evidence.pole_placement.items()
    ]


def _observer_poles(evidence: Evidence, _names: Sequence[str]) -> list[Check]:
    return [
        OBSERVER_POLE_RULE.check(
            f"ωo = {row.omega:g}",
            "none",
            value=row.max_distance if row.max_real < 0.0 else None,
        )
        for row in evidence.observer.poles
    ]


def _observer_tradeoff(evidence: Evidence, _names: Sequence[str]) -> list[Check]:
    rows = evidence.observer.tradeoff
    settle = {f"ωo={r.omega:g}": r.settling_time for r in rows}
    noise = {f"ωo={r.omega:g}": r.rms_error for r in rows}
    return [
        OBSERVER_SETTLE_RULE.check("settling time of m̂s over ωo", "none", **settle),
        OBSERVER_NOISE_RULE.check("steady-state RMS error of m̂s over ωo", "none", **noise),
    ]


def _observer_knee(evidence: Evidence, _names: Sequence[str]) -> list[Check]:
    knee = evidence.observer.knee_omega
    return [
        OBSERVER_KNEE_RULE.check(
            "ωo nearest the ideal corner of Fig. 6d",
            "none",
            value=None if knee is None else float(knee),
        )
    ]


def _fig7_s3_best(evidence: Evidence, _names: Sequence[str]) -> list[Check]:
    itae = {s: defined(evidence.fig7[s].metrics, "itae_track") for s in (1, 2, 3)}
    better = 1 if itae[1] < itae[2] else 2
    return [
        FIG7_BEST_RULE.check(
            f"ITAE of tracking, S3 against the better of S1 and S2 (S{better})",
            "paper",
            a=itae[3],
            b=min(itae[1], itae[2]),
        ),
        FIG7_OVERSHOOT_RULE.check(
            "overshoot of ω2, S3", "paper", value=evidence.fig7[3].metrics["overshoot_pct"]
        ),
    ]


def _fig7_similar(evidence: Evidence, _names: Sequence[str]) -> list[Check]:
    checks = []
    for metric, label in (("itae_track", "ITAE of tracking"), ("rise_time", "rise time")):
        checks.append(
            FIG7_SIMILAR_RULE.check(
                f"{label}, S1 and S2",
                "paper",
                a=evidence.fig7[1].metrics[metric],
                b=evidence.fig7[2].metrics[metric],
            )
        )
    return checks


def _fig7_delay(evidence: Evidence, _names: Sequence[str]) -> list[Check]:
    return [
        FIG7_DELAY_RULE.check(
            f"ITAE of {label}, S3 (lag) against S2",
            "paper",
            a=evidence.fig7[3].metrics[metric],
            b=evidence.fig7[2].metrics[metric],
        )
        for metric, label in (("itae_track", "tracking"), ("itae_tors", "torsion"))
    ]


POLE_RULE = AtMost("the largest distance of a root of (6)/(7) from a root of (8), over ωrf", 1e-4)
OBSERVER_POLE_RULE = AtMost(
    "every root of (18) lies in the left half-plane within 1 % of −ωo (distance / ωo)", 0.01
)
OBSERVER_SETTLE_RULE = Decreasing("the settling time of m̂s as ωo rises")
OBSERVER_NOISE_RULE = Increasing("the noise (RMS error of m̂s) as ωo rises")
OBSERVER_KNEE_RULE = Between("the ωo of the trade-off's knee (s⁻¹)", 72.0, 112.5)
FIG7_BEST_RULE = Less("S3's value", "the better of S1's and S2's", MARGIN)
FIG7_OVERSHOOT_RULE = AtMost("the overshoot (%) ('no overshoot')", 0.5)
FIG7_SIMILAR_RULE = Similar("the measured quantity", 0.10)
FIG7_DELAY_RULE = Less("S3's value (with the lag)", "S2's (without)", MARGIN)


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "pole_placement",
        "The gains of eqs. (9)-(16) place the four closed-loop poles of (6)/(7) at the double "
        "pair of the desired polynomial (8) (ωrf = 30 s⁻¹, ξr = 0.7).",
        "§3.1, eqs. (6)-(16)",
        "distance of the roots of (6)/(7) with the gains from the roots of (8), / ωrf",
        "poles −21 ± 21.42j (double), from (8)",
        "fig07_pole_placement",
        POLE_RULE,
        _pole_placement,
        per_gains=False,
    ),
    Claim(
        "observer_poles",
        "For every ωo > 0 at ξo = 1 the observer's poles lie in the left half-plane, a repeated "
        "root at −ωo.",
        "§3.2, eq. (18), Fig. 6c",
        "roots of (18) over ωo = 30…300 s⁻¹: distance from −ωo / ωo",
        "repeated root at −ωo",
        "fig06_observer",
        OBSERVER_POLE_RULE,
        _observer_poles,
        per_gains=False,
    ),
    Claim(
        "observer_tradeoff",
        "As ωo increases the observer settles faster but amplifies measurement noise.",
        "§3.2, Fig. 6d",
        "settling time of m̂s after a torque step and its RMS error with 2 % noise, over ωo",
        None,
        "fig06_observer",
        OBSERVER_SETTLE_RULE,
        _observer_tradeoff,
        per_gains=False,
        also=(OBSERVER_NOISE_RULE,),
    ),
    Claim(
        "observer_choice_90",
        "ωo = 90 s⁻¹ balances settling time against noise amplification.",
        "§3.2, Fig. 6d",
        "ωo of the point of the normalised trade-off curve nearest the ideal corner",
        "90 s⁻¹",
        "fig06_observer",
        OBSERVER_KNEE_RULE,
        _observer_knee,
        per_gains=False,
    ),
    Claim(
        "fig7_s3_best",
        "With the pole-placement gains Structure 3 works better than the others: a fast "
        "response with no overshoot.",
        "§3.3, Fig. 7a,b",
        "ITAE of tracking and overshoot of ω2 at T2n, 1 p.u. step (S3 with td = 0.203 s)",
        None,
        "fig07_pole_placement",
        FIG7_BEST_RULE,
        _fig7_s3_best,
        per_gains=False,
        also=(FIG7_OVERSHOOT_RULE,),
    ),
    Claim(
        "fig7_s1_s2_similar",
        "Structures 1 and 2 perform similarly.",
        "§3.3, Fig. 7",
        "ITAE of tracking and rise time of S1 and S2 with the pole-placement gains",
        None,
        "fig07_pole_placement",
        FIG7_SIMILAR_RULE,
        _fig7_similar,
        per_gains=False,
    ),
    Claim(
        "fig7_delay_improves",
        "Introducing the time delay into Structure 3 improves the system's performance.",
        "§3.3, Fig. 7",
        "ITAE of tracking and of torsion, S3 (lag td = 0.203 s) against S2 (no lag), same gains",
        None,
        "fig07_pole_placement",
        FIG7_DELAY_RULE,
        _fig7_delay,
        per_gains=False,
    ),
)
