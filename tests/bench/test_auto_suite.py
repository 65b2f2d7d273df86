"""The held-out suite of ``bench/auto_tuner.py``: its parts are disjoint problems that build."""

from __future__ import annotations

import numpy as np
import pytest

from bench.auto_tuner import DESIGN, FIFTH, FOURTH, FRESH, HELD_OUT, SUITES, ranked_objective
from drivetune.engine import Problem

PARTS = {"design": DESIGN, "held-out": HELD_OUT, "fresh": FRESH, "fourth": FOURTH, "fifth": FIFTH}


def test_the_suite_is_its_five_disjoint_parts() -> None:
    keys = [key for part in PARTS.values() for key in part]
    assert len(keys) == len(set(keys))
    assert SUITES["suite"] == {**DESIGN, **HELD_OUT, **FRESH, **FOURTH, **FIFTH}
    assert all(SUITES[name] is part for name, part in PARTS.items())


@pytest.mark.parametrize("part", [FRESH, FOURTH, FIFTH], ids=["fresh", "fourth", "fifth"])
def test_a_later_part_holds_at_least_twelve_variants_of_every_structure(part: dict) -> None:
    assert len(part) >= 12
    assert {data["structure"] for _, data in part.values()} == {1, 2, 3}


@pytest.mark.parametrize("key", list(SUITES["suite"]))
def test_every_variant_builds_and_scores_some_gains_below_the_penalty(key: str) -> None:
    """Below the penalty: stable and, with limits, feasible (the benchmark's ranking value)."""
    _, data = SUITES["suite"][key]
    problem = Problem.from_dict(data)
    box = problem.bounds_array
    rng = np.random.default_rng(0)
    candidates = box[:, 0] + (box[:, 1] - box[:, 0]) * rng.random((64, box.shape[0]))
    scores = ranked_objective(problem)(candidates)
    assert np.isfinite(scores).all()
    assert (scores < problem.penalty).any(), "a box in which every gain is penalised"


@pytest.mark.parametrize("key", [k for k, (_, data) in FIFTH.items() if "limits" in data])
def test_a_limit_of_the_fifth_part_excludes_some_gains_the_unconstrained_problem_accepts(
    key: str,
) -> None:
    _, data = FIFTH[key]
    problem = Problem.from_dict(data)
    free = Problem.from_dict({k: v for k, v in data.items() if k != "limits"})
    box = problem.bounds_array
    rng = np.random.default_rng(0)
    candidates = box[:, 0] + (box[:, 1] - box[:, 0]) * rng.random((64, box.shape[0]))
    stable = free.batch_objective(candidates) < free.penalty
    feasible = ranked_objective(problem)(candidates) < problem.penalty
    assert (stable & ~feasible).any()
