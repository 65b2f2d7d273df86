"""Claims 38-41 on the simulated bench: the bench is the engine with the paper's named effects,
and each claim's measurement turns constructed responses into the checks its rule states —
"faster", "smoother", "degrades", "effective", "slower and noisier" — labelled *simulated bench*.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import pytest

from drivetune.engine import Plant, Scenario
from drivetune.reports.reproduction.claims import (
    BENCH_LABEL,
    CLAIMS,
    EFFECTIVE_RATIO,
    MARGIN,
    SLIGHTLY,
)
from drivetune.reports.reproduction.measurements import (
    BENCH_DELAY_SAMPLES,
    BENCH_ENCODER_PULSES,
    FigureMetrics,
    bench_scenario,
    figure_case_metrics,
)
from drivetune.reports.reproduction.verdicts import Verdict

BY_ID = {claim.id: claim for claim in CLAIMS}
SPEEDS = ("0.05 p.u.", "0.25 p.u.", "0.5 p.u.", "1 p.u.")
INERTIAS = ("T2n", "2T2n", "3T2n")
NAMES = ("run5",)


def metrics(**values: float | None) -> dict[str, dict[str, dict[str, float | None]]]:
    """The same metrics at every speed and inertia."""
    return {s: {i: dict(values) for i in INERTIAS} for s in SPEEDS}


@dataclass
class FakeEvidence:
    """Evidence whose figure metrics the test sets: ``sim`` and ``bench`` by structure."""

    sim: dict[int, Any]
    bench: dict[int, Any]
    reading_bench: bool = field(default=False)

    def figure(self, structure: int, _name: str) -> FigureMetrics:
        source = self.bench if self.reading_bench else self.sim
        return FigureMetrics(source[structure], {})

    def bench_figure(self, structure: int, _name: str) -> FigureMetrics:
        return FigureMetrics(self.bench[structure], {})

    def on_bench(self) -> FakeEvidence:
        return FakeEvidence(self.sim, self.bench, reading_bench=True)


def measure(claim_id: str, evidence: FakeEvidence) -> list:
    checks = BY_ID[claim_id].measure(evidence, NAMES)  # type: ignore[arg-type]
    assert checks and all(c.label.startswith(BENCH_LABEL) for c in checks)
    return checks


def test_the_bench_is_table2_with_the_papers_encoder_and_a_one_sample_delay() -> None:
    plant, scenario = Plant(), bench_scenario(Scenario(wref=0.25, noise_sigma=0.002))
    assert (plant.T1, plant.T2n, plant.Tc) == (0.203, 0.285, 0.0026)  # Table 2
    assert scenario.Ts == 0.5e-3  # Table 2: fs = 2 kHz
    assert (scenario.encoder_pulses, scenario.delay_samples) == (36_000, 1)
    assert (BENCH_ENCODER_PULSES, BENCH_DELAY_SAMPLES) == (36_000, 1)
    assert scenario.rated_speed > 0.0
    assert (scenario.wref, scenario.noise_sigma) == (0.25, 0.002)  # the figure's own steps


def test_the_score_and_ripple_metrics_are_what_they_say() -> None:
    from drivetune.engine import simulate
    from drivetune.engine.paper import TABLE1

    scenario = Scenario(horizon=0.4, load_time=0.2, noise_sigma=0.002)
    response = simulate(1, dict(TABLE1[1][4]), t2_scales=(1.0,), scenario=scenario)
    row = figure_case_metrics(response, ("T2n",))["T2n"]
    me = response.torque_motor[0]
    assert row["torque_ripple"] == pytest.approx(
        sum(abs(b - a) for a, b in zip(me[:-1], me[1:], strict=True)) / (me.size - 1)
    )
    w1, w2 = response.omega_motor[0], response.omega_load[0]
    tracking = sum(abs(r - v) for r, v in zip(response.wref, w2, strict=True)) / w2.size
    torsion = sum(abs(a - b) for a, b in zip(w1, w2, strict=True)) / w2.size
    effort = sum(abs(m - load) for m, load in zip(me, response.load, strict=True)) / me.size
    assert row["score"] == pytest.approx(0.8 * (tracking + torsion) + 0.2 * effort)


def test_corroborates_s3_faster_s1_smoother_and_more_damped_on_the_bench() -> None:
    s1 = metrics(rise_time=0.36, torque_ripple=0.070, overshoot_pct=1.0)
    s3 = metrics(rise_time=0.25, torque_ripple=0.080, overshoot_pct=2.0)
    checks = measure("hardware_corroborates", FakeEvidence(sim={}, bench={1: s1, 3: s3}))
    assert len(checks) == 3 * 4 and all(c.holds for c in checks)  # 3 predicates × 4 speeds
    assert BY_ID["hardware_corroborates"].rule.verdict(checks) is Verdict.AGREE
    # S3 not faster by more than MARGIN, ripple and overshoot level: nothing holds
    tie = metrics(rise_time=0.36 * (1 - MARGIN / 2), torque_ripple=0.070, overshoot_pct=1.0)
    checks = measure("hardware_corroborates", FakeEvidence(sim={}, bench={1: s1, 3: tie}))
    assert not any(c.holds for c in checks)


def test_s3_degrades_at_1pu_when_its_score_is_worse_at_every_inertia() -> None:
    s1 = metrics(score=0.14)
    worse, better = metrics(score=0.14 * (1 + 2 * MARGIN)), metrics(score=0.13)
    claim = BY_ID["hardware_s3_degrades_1pu"]
    checks = measure(claim.id, FakeEvidence(sim={}, bench={1: s1, 3: worse}))
    assert len(checks) == 3 and claim.rule.verdict(checks) is Verdict.AGREE
    assert all("1 p.u." in c.label for c in checks)
    checks = measure(claim.id, FakeEvidence(sim={}, bench={1: s1, 3: better}))
    assert claim.rule.verdict(checks) is Verdict.DISAGREE


def test_speed_ranges_effective_means_within_the_ratio_of_the_better_structure() -> None:
    claim = BY_ID["hardware_speed_ranges"]
    s1 = metrics(score=1.0)
    s3 = metrics(score=0.95)  # S1 within 1 / 0.95 = 1.053 of S3: effective
    s3["1 p.u."]["3T2n"]["score"] = EFFECTIVE_RATIO * 1.05  # S3 degrades at 1 p.u., 3·T2n only
    checks = measure(claim.id, FakeEvidence(sim={}, bench={1: s1, 3: s3}))
    held = {c.label.split(", ", 2)[2]: c.holds for c in checks}
    assert held == {
        "S3, 0.25 p.u.: effective": True,
        "S3, 0.5 p.u.: effective": True,
        "S3, 1 p.u.: not effective": True,
        "S1, 0.25 p.u.: effective": True,
        "S1, 0.5 p.u.: effective": True,
        "S1, 1 p.u.: effective": True,
    }
    assert claim.rule.verdict(checks) is Verdict.AGREE
    far = metrics(score=0.85)  # S1 at 1 / 0.85 = 1.18 of S3 everywhere; S3 the better
    checks = measure(claim.id, FakeEvidence(sim={}, bench={1: s1, 3: far}))
    assert [c.holds for c in checks] == [True, True, False, False, False, False]


def test_slower_and_noisier_compares_the_bench_with_the_simulation() -> None:
    claim = BY_ID["hardware_slower_noisier"]
    sim = metrics(rise_time=0.300, torque_ripple=0.070)
    bench = metrics(rise_time=0.310, torque_ripple=0.070 * (1 + 2 * MARGIN))
    checks = measure(claim.id, FakeEvidence(sim={1: sim, 3: sim}, bench={1: bench, 3: bench}))
    assert len(checks) == 3 * 2 * 4 * 3  # 3 predicates × 2 structures × 4 speeds × 3 inertias
    assert claim.rule.verdict(checks) is Verdict.AGREE
    much = metrics(rise_time=0.300 * (1 + 2 * SLIGHTLY), torque_ripple=0.070)
    checks = measure(claim.id, FakeEvidence(sim={1: sim, 3: sim}, bench={1: much, 3: much}))
    held = {(i % 3): c.holds for i, c in enumerate(checks)}
    assert held == {0: True, 1: False, 2: False}  # slower, but not slightly; not noisier
    assert claim.rule.verdict(checks) is Verdict.PARTLY
