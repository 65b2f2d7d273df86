"""The held-out suite of ``bench/auto_tuner.py``: its parts are disjoint problems that build."""

from __future__ import annotations

import numpy as np
import pytest

from bench.auto_tuner import (
    DESIGN,
    FIFTH,
    FOURTH,
    FRESH,
    HELD_OUT,
    PARTS,
    SEVENTH,
    SIXTH,
    SUITES,
    ranked_objective,
)
from drivetune.engine import Problem

LATER = {
    "fresh": FRESH,
    "fourth": FOURTH,
    "fifth": FIFTH,
    "sixth": SIXTH,
    "seventh": SEVENTH,
}
LIMITED = {
    k: data for part in (FIFTH, SIXTH, SEVENTH) for k, (_, data) in part.items() if "limits" in data
}


def test_the_suite_is_its_seven_disjoint_parts() -> None:
    assert list(PARTS.values()) == [DESIGN, HELD_OUT, FRESH, FOURTH, FIFTH, SIXTH, SEVENTH]
    keys = [key for part in PARTS.values() for key in part]
    assert len(keys) == len(set(keys)) == len(SUITES["suite"]) == 80
    assert SUITES["suite"] == {
        **DESIGN,
        **HELD_OUT,
        **FRESH,
        **FOURTH,
        **FIFTH,
        **SIXTH,
        **SEVENTH,
    }
    assert all(SUITES[name] is part for name, part in PARTS.items())


@pytest.mark.parametrize("part", list(LATER.values()), ids=list(LATER))
def test_a_later_part_holds_at_least_twelve_variants_of_every_structure(part: dict) -> None:
    assert len(part) >= 12
    assert {data["structure"] for _, data in part.values()} == {1, 2, 3}


def _random_gains(problem: Problem, n: int = 64) -> np.ndarray:
    box = problem.bounds_array
    rng = np.random.default_rng(0)
    return box[:, 0] + (box[:, 1] - box[:, 0]) * rng.random((n, box.shape[0]))


def _without_limits(data: dict) -> dict:
    return {k: v for k, v in data.items() if k != "limits"}


@pytest.mark.parametrize("key", list(SUITES["suite"]))
def test_every_variant_builds_and_its_box_holds_some_gains_below_the_penalty(key: str) -> None:
    """Unconstrained, some random gains are stable; the benchmark's values are finite."""
    _, data = SUITES["suite"][key]
    problem = Problem.from_dict(data)
    free = Problem.from_dict(_without_limits(data))
    candidates = _random_gains(problem)
    assert np.isfinite(ranked_objective(problem)(candidates)).all()
    assert (free.batch_objective(candidates) < free.penalty).any(), "every gain is penalised"


def test_the_fifth_part_holds_limits_and_the_sixth_only_limits() -> None:
    assert sum("limits" in data for _, data in FIFTH.values()) >= 6
    assert all("limits" in data for _, data in SIXTH.values())


@pytest.mark.parametrize("key", list(LIMITED))
def test_a_variant_s_limits_exclude_some_gains_the_unconstrained_problem_accepts(
    key: str,
) -> None:
    problem = Problem.from_dict(LIMITED[key])
    free = Problem.from_dict(_without_limits(LIMITED[key]))
    candidates = _random_gains(problem)
    stable = free.batch_objective(candidates) < free.penalty
    feasible = ranked_objective(problem)(candidates) < problem.penalty
    assert (stable & ~feasible).any()
