"""Claims of Figs. 10-13 and the conclusions: the responses of S1 and S3 over speed and inertia."""

from __future__ import annotations

from collections.abc import Sequence

from drivetune.reports.reproduction.claims.base import (
    ALL_SPEEDS,
    INERTIAS,
    LOW,
    LOW_MODERATE,
    MARGIN,
    SATURATED,
    Claim,
    Measure,
    compare,
    each_structure,
    gains_label,
    joined,
    name_label,
    s1_s3,
    s3_s1,
    series_over_inertia,
)
from drivetune.reports.reproduction.measurements import (
    Evidence,
)
from drivetune.reports.reproduction.verdicts import (
    AtLeast,
    Between,
    Check,
    Increasing,
    Less,
    Similar,
)


def _inertia_sensitivity(evidence: Evidence, names: Sequence[str]) -> list[Check]:
    checks = []
    for name in names:
        s1, s3 = (evidence.figure(s, name).inertia_sensitivity for s in (1, 3))
        for speed in s1:
            checks.append(
                ROBUST_RULE.check(
                    f"{name_label(name)}, {speed}", gains_label(name), a=s1[speed], b=s3[speed]
                )
            )
    return checks


ROBUST_RULE = Less("S1's mean |ω2(T2n) − ω2(3·T2n)|", "S3's", MARGIN)

FASTER = Less("S3's rise time (10-90 % of ω2)", "S1's", MARGIN)
SETTLES_FASTER = Less("S3's 2 % settling time", "S1's", MARGIN)
LESS_OVERSHOOT = Less("S3's overshoot of ω2 (%)", "S1's", 0.1, relative=False)
S1_LESS_OVERSHOOT = Less("S1's overshoot of ω2 (%)", "S3's", 0.1, relative=False)
S1_SETTLES_FASTER = Less("S1's 2 % settling time", "S3's", MARGIN)
SPIKE_START = Less("S1's peak |me| before the load step", "S3's", MARGIN)
SPIKE_LOAD = Less("S1's peak |me| after the load step", "S3's", MARGIN)
SPIKE_PEAK = Less("S1's peak |me|", "S3's", MARGIN)
SPIKE_SHAFT = Less("S1's peak |ms|", "S3's", MARGIN)
DEEPER_NEGATIVE = Less("S3's minimum me", "S1's", 0.02, relative=False)
SPIKE_GROWS = Increasing("peak |me| before the load step, T2n → 2·T2n → 3·T2n")
AT_LIMIT = AtLeast("peak |me| (p.u.)", 3.0 * SATURATED)
NEAR_2_5 = Between("peak |me| (p.u.) ('about 2.5')", 2.25, 2.75)
STEADY = Between("mean me over the last 10 % of the horizon (p.u.)", 0.98, 1.02)


def _similar_peaks(speeds: Sequence[float]) -> Measure:
    rule = NOMINAL_COMPARABLE
    return compare(rule, "peak_me_start", speeds, (1.0,), a=3, b=1)


NOMINAL_COMPARABLE = Similar("peak |me| before the load step of S1 and S3 at T2n", 0.20)


def _response_figure(speed: float) -> str:
    number = {0.05: 10, 0.25: 11, 0.5: 12, 1.0: 13}[speed]
    return f"fig{number}_{speed:g}pu"


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "fig10_s3_faster",
        "At 0.05 p.u. Structure 3 responds faster than Structure 1.",
        "§4.1, Fig. 10a-c",
        "rise time of ω2 at T2n, 2·T2n, 3·T2n",
        None,
        _response_figure(0.05),
        FASTER,
        s3_s1(FASTER, "rise_time", LOW, INERTIAS),
    ),
    Claim(
        "fig10_s3_damps_faster",
        "At 0.05 p.u. Structure 3 damps the overshoot faster.",
        "§4.1, Fig. 10a-c",
        "2 % settling time of ω2",
        None,
        _response_figure(0.05),
        SETTLES_FASTER,
        s3_s1(SETTLES_FASTER, "settling_time", LOW, INERTIAS),
    ),
    Claim(
        "fig10_s1_higher_overshoot",
        "At 0.05 p.u. Structure 1 exhibits slightly higher overshoot.",
        "§4.1, Fig. 10a-c",
        "overshoot of ω2 (%)",
        None,
        _response_figure(0.05),
        LESS_OVERSHOOT,
        s3_s1(LESS_OVERSHOOT, "overshoot_pct", LOW, INERTIAS),
    ),
    Claim(
        "fig10_spike_grows",
        "As the load inertia increases, the torque spike also increases.",
        "§4.1, Fig. 10d-f",
        "peak |me| at the start, at T2n, 2·T2n, 3·T2n (0.05 p.u.)",
        None,
        _response_figure(0.05),
        SPIKE_GROWS,
        series_over_inertia(SPIKE_GROWS, "peak_me_start", 0.05),
    ),
    Claim(
        "fig10_s3_higher_spike",
        "At higher inertia the torque spike is higher for Structure 3 than for Structure 1.",
        "§4.1, Fig. 10e,f",
        "peak |me| at the start, 2·T2n and 3·T2n (0.05 p.u.)",
        None,
        _response_figure(0.05),
        SPIKE_START,
        s1_s3(SPIKE_START, "peak_me_start", LOW, (2.0, 3.0)),
    ),
    Claim(
        "fig11_12_s3_faster",
        "At 0.25 and 0.5 p.u. Structure 3 provides a faster response than Structure 1.",
        "§4.1, Figs. 11a-c, 12a-c",
        "rise time of ω2 at T2n, 2·T2n, 3·T2n",
        None,
        _response_figure(0.25),
        FASTER,
        s3_s1(FASTER, "rise_time", LOW_MODERATE, INERTIAS),
    ),
    Claim(
        "fig11_12_s3_damps_faster",
        "At 0.25 and 0.5 p.u. Structure 3 damps oscillations faster than Structure 1.",
        "§4.1, Figs. 11a-c, 12a-c",
        "2 % settling time of ω2",
        None,
        _response_figure(0.5),
        SETTLES_FASTER,
        s3_s1(SETTLES_FASTER, "settling_time", LOW_MODERATE, INERTIAS),
    ),
    Claim(
        "fig11_12_s3_higher_spikes",
        "At 0.25 and 0.5 p.u. the torque spikes at the start and after the load step are "
        "higher for Structure 3.",
        "§4.1, Figs. 11d-f, 12d-f",
        "peak |me| before and after the load step",
        None,
        _response_figure(0.25),
        SPIKE_START,
        joined(
            s1_s3(SPIKE_START, "peak_me_start", LOW_MODERATE, INERTIAS),
            s1_s3(SPIKE_LOAD, "peak_me_load", LOW_MODERATE, INERTIAS),
        ),
        also=(SPIKE_LOAD,),
    ),
    Claim(
        "fig13_s3_faster_nominal",
        "At 1 p.u. and nominal inertia Structure 3 responds faster and damps oscillations faster.",
        "§4.1, Fig. 13a",
        "rise time and 2 % settling time of ω2 at T2n",
        None,
        _response_figure(1.0),
        FASTER,
        joined(
            s3_s1(FASTER, "rise_time", (1.0,), (1.0,)),
            s3_s1(SETTLES_FASTER, "settling_time", (1.0,), (1.0,)),
        ),
        also=(SETTLES_FASTER,),
    ),
    Claim(
        "fig13_s3_saturates_nominal",
        "At 1 p.u. and T2n Structure 3's torque reaches the 3 p.u. limit, Structure 1's "
        "peaks at about 2.5 p.u.",
        "§4.1, Fig. 13d",
        "peak |me| at T2n, 1 p.u.",
        "S3: 3 p.u.; S1: about 2.5 p.u.",
        _response_figure(1.0),
        AT_LIMIT,
        joined(
            each_structure(AT_LIMIT, "peak_torque_motor", 1.0, (1.0,), (3,)),
            each_structure(NEAR_2_5, "peak_torque_motor", 1.0, (1.0,), (1,)),
        ),
        also=(NEAR_2_5,),
    ),
    Claim(
        "fig13_both_saturate",
        "At 1 p.u. and 2·T2n or 3·T2n the torque of both structures reaches the saturation limit.",
        "§4.1, Fig. 13e,f",
        "peak |me| at 2·T2n and 3·T2n, 1 p.u.",
        "3 p.u.",
        _response_figure(1.0),
        AT_LIMIT,
        each_structure(AT_LIMIT, "peak_torque_motor", 1.0, (2.0, 3.0), (1, 3)),
    ),
    Claim(
        "fig13_s3_overshoot_3T2n",
        "At 1 p.u. and 3·T2n Structure 3 introduces a larger speed overshoot, Structure 1 a "
        "minimal one.",
        "§4.1, Fig. 13c",
        "overshoot of ω2 (%) at 3·T2n, 1 p.u.",
        None,
        _response_figure(1.0),
        S1_LESS_OVERSHOOT,
        s1_s3(S1_LESS_OVERSHOOT, "overshoot_pct", (1.0,), (3.0,)),
    ),
    Claim(
        "torque_steady_state",
        "Both structures reach the same steady-state torque of 1 p.u.",
        "§4.1, Figs. 10-13d-f",
        "mean me over the last 10 % of the horizon, every speed and inertia",
        "1 p.u.",
        _response_figure(0.5),
        STEADY,
        joined(*(each_structure(STEADY, "steady_me", s, INERTIAS, (1, 3)) for s in ALL_SPEEDS)),
    ),
    Claim(
        "torque_nominal_comparable",
        "At nominal inertia and low speeds both controllers give comparable torques, "
        "Structure 3 slightly larger peaks.",
        "§4.1, Figs. 10d, 11d",
        "peak |me| at the start at T2n, 0.05 and 0.25 p.u.: within 20 % of each other",
        None,
        _response_figure(0.25),
        NOMINAL_COMPARABLE,
        joined(
            _similar_peaks((0.05, 0.25)), s1_s3(SPIKE_START, "peak_me_start", (0.05, 0.25), (1.0,))
        ),
        also=(SPIKE_START,),
    ),
    Claim(
        "torque_s3_larger_at_high_inertia",
        "At 2·T2n and 3·T2n Structure 3 generates larger electromagnetic and torsional torque "
        "peaks.",
        "§4.1, Figs. 10-13e,f",
        "peak |me| and peak |ms|, every speed, 2·T2n and 3·T2n",
        None,
        _response_figure(0.5),
        SPIKE_PEAK,
        joined(
            s1_s3(SPIKE_PEAK, "peak_torque_motor", ALL_SPEEDS, (2.0, 3.0)),
            s1_s3(SPIKE_SHAFT, "peak_torque_shaft", ALL_SPEEDS, (2.0, 3.0)),
        ),
        also=(SPIKE_SHAFT,),
    ),
    Claim(
        "torque_s3_negative_3T2n",
        "At 3·T2n Structure 3 shows deeper negative torque excursions.",
        "§4.1, Figs. 10-13f",
        "minimum me, every speed, 3·T2n",
        None,
        _response_figure(1.0),
        DEEPER_NEGATIVE,
        s3_s1(DEEPER_NEGATIVE, "min_me", ALL_SPEEDS, (3.0,)),
    ),
    Claim(
        "conclusion_s3_faster_low_speeds",
        "Structure 3 provides a faster response for low to moderate speeds (25-50 % of rated) "
        "at nominal and moderately increased inertia.",
        "§5 Conclusions; §4.1",
        "rise time of ω2 at 0.25 and 0.5 p.u., T2n and 2·T2n",
        None,
        _response_figure(0.25),
        FASTER,
        s3_s1(FASTER, "rise_time", LOW_MODERATE, (1.0, 2.0)),
    ),
    Claim(
        "conclusion_s1_robust_high_inertia",
        "Structure 1 is more robust at high inertia and near 1 p.u.: smoother responses with "
        "reduced overshoot and oscillations.",
        "§5 Conclusions; §4.1",
        "overshoot and 2 % settling time of ω2 at 3·T2n (every speed) and at 1 p.u. (every "
        "inertia)",
        None,
        _response_figure(1.0),
        S1_LESS_OVERSHOOT,
        joined(
            s1_s3(S1_LESS_OVERSHOOT, "overshoot_pct", (0.05, 0.25, 0.5), (3.0,)),
            s1_s3(S1_LESS_OVERSHOOT, "overshoot_pct", (1.0,), INERTIAS),
            s1_s3(S1_SETTLES_FASTER, "settling_time", (0.05, 0.25, 0.5), (3.0,)),
            s1_s3(S1_SETTLES_FASTER, "settling_time", (1.0,), INERTIAS),
        ),
        also=(S1_SETTLES_FASTER,),
    ),
    Claim(
        "conclusion_s1_less_inertia_sensitive",
        "Structure 1 is the more robust to load-inertia variation.",
        "§5 Conclusions",
        "mean |ω2(T2n) − ω2(3·T2n)| of the figure scenarios, per speed",
        None,
        _response_figure(1.0),
        ROBUST_RULE,
        _inertia_sensitivity,
    ),
)
