"""Claims of §4 (claims 38-41), measured on the simulated bench against the simulation."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from drivetune.reports.reproduction.claims.base import (
    ALL_SPEEDS,
    INERTIAS,
    MARGIN,
    Claim,
    Measure,
    defined,
    gains_label,
    joined,
    name_label,
    s1_s3,
    s3_s1,
)
from drivetune.reports.reproduction.claims.responses import FASTER, S1_LESS_OVERSHOOT
from drivetune.reports.reproduction.measurements import (
    STRUCTURES,
    Evidence,
    inertia_label,
    speed_label,
)
from drivetune.reports.reproduction.verdicts import (
    AtMost,
    Check,
    Less,
    More,
)

#
# The paper's hardware claims are checked on the engine with the bench's imperfections
# (measurements.bench_scenario: Table 2's plant, the 36,000-pulse encoder, the figures' noise, a
# one-sample delay), never as a hardware result: every check's label starts with BENCH_LABEL.

BENCH_LABEL = "simulated bench"


def _on_bench(measure: Measure) -> Measure:
    """``measure`` reading the simulated bench's responses, its checks labelled as such."""

    def on_bench(evidence: Evidence, names: Sequence[str]) -> list[Check]:
        return [
            dataclasses.replace(check, label=f"{BENCH_LABEL}, {check.label}")
            for check in measure(evidence.on_bench(), names)
        ]

    return on_bench


def _speed_ranges(evidence: Evidence, names: Sequence[str]) -> list[Check]:
    """Per structure and speed of the claim: the structure's largest score ratio over the
    inertias, ``score / min(score S1, score S3)`` at each of T2n, 2·T2n, 3·T2n (1 = the better
    structure); effective where it stays within :data:`EFFECTIVE_RATIO`."""
    checks = []
    for name in names:
        figures = {s: evidence.figure(s, name).metrics for s in STRUCTURES}
        for structure, speed, effective in SPEED_RANGES:
            s = speed_label(speed)
            ratios = {}
            for scale in INERTIAS:
                i = inertia_label(scale)
                scores = {k: defined(figures[k][s][i], "score") for k in STRUCTURES}
                ratios[i] = scores[structure] / min(scores.values())
            label = f"{name_label(name)}, S{structure}, {s}"
            worst = max(ratios.values())
            if effective:
                checks.append(
                    EFFECTIVE.check(f"{label}: effective", gains_label(name), value=worst)
                )
            else:
                checks.append(
                    NOT_EFFECTIVE.check(
                        f"{label}: not effective", gains_label(name), a=worst, b=EFFECTIVE_RATIO
                    )
                )
    return checks


def _bench_against_simulation(evidence: Evidence, names: Sequence[str]) -> list[Check]:
    """Per gain set, structure, speed and inertia: the rise time of ω2 and the torque ripple in
    the simulation (the figure scenarios) against the simulated bench (the same scenarios, noise
    and seeds with the bench's encoder and delay)."""
    checks = []
    for name in names:
        for structure in STRUCTURES:
            simulated = evidence.figure(structure, name).metrics
            bench = evidence.bench_figure(structure, name).metrics
            for speed in ALL_SPEEDS:
                for scale in INERTIAS:
                    s, i = speed_label(speed), inertia_label(scale)
                    sim, ben = simulated[s][i], bench[s][i]
                    label = (
                        f"{BENCH_LABEL} against simulation, {name_label(name)}, "
                        f"S{structure}, {s}, {i}"
                    )
                    gains = gains_label(name)
                    checks.append(
                        BENCH_SLOWER.check(label, gains, a=sim["rise_time"], b=ben["rise_time"])
                    )
                    slower = (
                        None
                        if sim["rise_time"] is None or ben["rise_time"] is None
                        else (ben["rise_time"] - sim["rise_time"]) / sim["rise_time"]
                    )
                    checks.append(BENCH_SLIGHTLY.check(label, gains, value=slower))
                    checks.append(
                        BENCH_NOISIER.check(
                            label, gains, a=sim["torque_ripple"], b=ben["torque_ripple"]
                        )
                    )
    return checks


# The simulated bench's rules (claims 38-41). "Faster": S3's rise time below S1's by more than
# MARGIN; "smoother": S1's torque ripple mean|Δme| below S3's by more than MARGIN; "more heavily
# damped": S1's overshoot of ω2 below S3's by more than 0.1 percentage point; "control quality"
# of one plant: its score 0.8·(mean|ωr − ω2| + mean|ω1 − ω2|) + 0.2·mean|me − mL| (lower is
# better); "degrades": S3's score above S1's by more than MARGIN; "effective" at a speed: its
# score within EFFECTIVE_RATIO of the better structure's at every inertia; "slower": a longer rise
# time on the bench than in the simulation, "slightly": by at most SLIGHTLY; "noisier": a torque
# ripple on the bench above the simulation's by more than MARGIN.
SMOOTHER = Less("S1's torque ripple mean|Δme| (p.u. per sample)", "S3's", MARGIN)
S3_DEGRADES = Less("S1's per-plant score", "S3's", MARGIN)
#: Largest score / the better structure's score at which a structure counts as effective.
EFFECTIVE_RATIO = 1.10
EFFECTIVE = AtMost(
    "the structure's largest score / the better structure's over T2n, 2·T2n, 3·T2n",
    EFFECTIVE_RATIO,
)
NOT_EFFECTIVE = More(
    "the structure's largest score / the better structure's over T2n, 2·T2n, 3·T2n",
    f"{EFFECTIVE_RATIO:g}",
)
#: (structure, speed, effective there): §4.2's ranges, S3 25-50 %, S1 25-100 % of rated speed.
SPEED_RANGES: tuple[tuple[int, float, bool], ...] = (
    (3, 0.25, True),
    (3, 0.5, True),
    (3, 1.0, False),
    (1, 0.25, True),
    (1, 0.5, True),
    (1, 1.0, True),
)
#: Largest relative lengthening of the rise time on the bench that is "slightly slower".
SLIGHTLY = 0.25
BENCH_SLOWER = Less("the simulation's rise time of ω2", "the simulated bench's", 0.0)
BENCH_SLIGHTLY = AtMost("(bench − simulated rise time) / simulated rise time", SLIGHTLY)
BENCH_NOISIER = Less("the simulation's torque ripple mean|Δme|", "the simulated bench's", MARGIN)


#: The figure of the simulated bench's claims: ω2 and me of S1 and S3 at T2n, every speed, on
#: the bench and in the simulation.
BENCH_FIGURE = "bench_simulated"


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "hardware_corroborates",
        "The test-bench waveforms corroborate the simulation: Structure 3 faster, Structure 1 "
        "smoother and more heavily damped.",
        "§4.2, Figs. 15-18",
        f"{BENCH_LABEL} (Table 2, 36,000-pulse encoder, noise, one-sample delay), every speed, "
        "T2n: rise time of ω2, torque ripple mean|Δme|, overshoot of ω2",
        None,
        BENCH_FIGURE,
        FASTER,
        _on_bench(
            joined(
                s3_s1(FASTER, "rise_time", ALL_SPEEDS, (1.0,)),
                s1_s3(SMOOTHER, "torque_ripple", ALL_SPEEDS, (1.0,)),
                s1_s3(S1_LESS_OVERSHOOT, "overshoot_pct", ALL_SPEEDS, (1.0,)),
            )
        ),
        also=(SMOOTHER, S1_LESS_OVERSHOOT),
    ),
    Claim(
        "hardware_s3_degrades_1pu",
        "On the test bench at full rated speed Structure 3's control quality degrades at every "
        "load inertia.",
        "§4.2, Fig. 18",
        f"{BENCH_LABEL}, 1 p.u., T2n, 2·T2n, 3·T2n: the per-plant score "
        "0.8·(mean|ωr − ω2| + mean|ω1 − ω2|) + 0.2·mean|me − mL| of S3 against S1",
        None,
        BENCH_FIGURE,
        S3_DEGRADES,
        _on_bench(s1_s3(S3_DEGRADES, "score", (1.0,), INERTIAS)),
    ),
    Claim(
        "hardware_speed_ranges",
        "Structure 3 is effective for 25-50 % of rated speed, Structure 1 for 25-100 %.",
        "§4.2, Figs. 15-18",
        f"{BENCH_LABEL}, 0.25, 0.5 and 1 p.u.: each structure's per-plant score over the "
        "better structure's, its largest over T2n, 2·T2n, 3·T2n",
        None,
        BENCH_FIGURE,
        EFFECTIVE,
        _on_bench(_speed_ranges),
        also=(NOT_EFFECTIVE,),
    ),
    Claim(
        "hardware_slower_noisier",
        "The experimental transients are slightly slower and noisier than the simulated ones.",
        "§4.2, Figs. 15-18",
        f"{BENCH_LABEL} against the simulation (the same scenarios, noise and seeds), every "
        "speed and inertia: rise time of ω2 and torque ripple mean|Δme|",
        None,
        BENCH_FIGURE,
        BENCH_SLOWER,
        _bench_against_simulation,
        also=(BENCH_SLIGHTLY, BENCH_NOISIER),
    ),
)
