"""§3.1-3.2's evidence (pole placement, observer) is typed and frozen, and the claims read it."""

from __future__ import annotations

import dataclasses
import types

import pytest

from drivetune.reports.reproduction.claims import CLAIMS
from drivetune.reports.reproduction.measurements import (
    ObserverAnalysis,
    PolePlacement,
    observer_analysis,
    pole_placement,
)

BY_ID = {claim.id: claim for claim in CLAIMS}


def test_pole_placement_is_typed_and_its_claim_holds() -> None:
    placement = pole_placement()
    assert set(placement) == {1, 2}
    for data in placement.values():
        assert isinstance(data, PolePlacement)
        assert len(data.poles) == len(data.desired) == 4 and data.max_distance < 1e-4
    with pytest.raises(dataclasses.FrozenInstanceError):
        placement[1].max_distance = 1.0
    evidence = types.SimpleNamespace(pole_placement=placement)
    checks = BY_ID["pole_placement"].measure(evidence, ())
    assert len(checks) == 2 and all(check.holds for check in checks)
    far = {1: dataclasses.replace(placement[1], max_distance=1.0), 2: placement[2]}
    checks = BY_ID["pole_placement"].measure(
        types.SimpleNamespace(pole_placement=far),
        (),
    )
    assert [check.holds for check in checks] == [False, True]


def test_observer_analysis_is_typed_and_its_claims_read_it() -> None:
    analysis = observer_analysis(seed=0)
    assert isinstance(analysis, ObserverAnalysis)
    assert len(analysis.poles) == len(analysis.tradeoff) > 2
    assert all(row.max_real < 0.0 for row in analysis.poles)
    with pytest.raises(dataclasses.FrozenInstanceError):
        analysis.knee_omega = 0.0
    evidence = types.SimpleNamespace(observer=analysis)
    poles = BY_ID["observer_poles"].measure(evidence, ())
    assert [check.label for check in poles] == [f"ωo = {row.omega:g}" for row in analysis.poles]
    assert all(check.holds for check in poles)
    tradeoff = BY_ID["observer_tradeoff"].measure(evidence, ())
    assert len(tradeoff) == 2
    (knee,) = BY_ID["observer_choice_90"].measure(evidence, ())
    assert knee.holds == (analysis.knee_omega is not None and 72.0 <= analysis.knee_omega <= 112.5)
