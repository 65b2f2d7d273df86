"""Preferred-run selection (MODEL.md §9), seeds and the study summary: pure functions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivetune.jobs.errors import InvalidJobArgument
from drivetune.jobs.seeds import run_rng, run_seed, run_seed_sequence
from drivetune.jobs.selection import Candidate, feedback_size, near_best, select_preferred_run
from drivetune.jobs.summary import Selection, StudySummary, study_summary, summarize_fitness

S1_BOUNDS = {"kp": [0, 30], "ki": [0, 300], "k1": [-0.5, 0.5], "k4": [-0.05, 0.05]}
S3_BOUNDS = {
    "kp": [0, 30],
    "ki": [0, 300],
    "k1": [-0.5, 0.5],
    "k7": [-0.01, 0.01],
    "td": [0.001, 0.203],
}


def s3(index: int, J: float, k1: float, k7: float) -> Candidate:
    return Candidate(index, J, {"kp": 30.0, "ki": 200.0, "k1": k1, "k7": k7, "td": 0.203})


def test_feedback_size_normalises_each_gain_by_its_bound_width() -> None:
    gains = {"kp": 30.0, "ki": 150.0, "k1": -0.25, "k4": 0.01}
    assert feedback_size(gains, S1_BOUNDS) == pytest.approx(0.25 / 1.0 + 0.01 / 0.1)
    assert feedback_size({"kp": 1.0}, S1_BOUNDS) == 0.0
    with pytest.raises(ValueError, match="k7"):
        feedback_size({"k7": 0.001}, S1_BOUNDS)


def test_smallest_feedback_among_near_equal_runs_is_preferred() -> None:
    runs = [
        s3(0, 1.000, 0.50, 0.0050),  # best J, large feedback
        s3(1, 1.009, -0.0145, 0.0015),  # within 1 %: small feedback
        s3(2, 1.0095, 0.0, 0.0),  # within 1 %: zero feedback
        s3(3, 1.02, 0.0, 0.0),  # 2 % worse: not near-equal
    ]
    assert select_preferred_run(runs, S3_BOUNDS) == 2
    assert select_preferred_run(runs, S3_BOUNDS, tolerance=0.0) == 0
    assert select_preferred_run(runs, S3_BOUNDS, tolerance=0.005) == 0
    assert select_preferred_run(runs, S3_BOUNDS, tolerance=0.05) == 2
    assert select_preferred_run(runs, S3_BOUNDS, rule="lowest_j") == 0
    assert [c.index for c in near_best(runs, 0.01)] == [0, 1, 2]


def test_ties_go_to_lower_J_then_lower_index() -> None:
    runs = [s3(4, 1.001, 0.1, 0.0), s3(2, 1.0, 0.1, 0.0), s3(1, 1.0, 0.1, 0.0)]
    assert select_preferred_run(runs, S3_BOUNDS) == 1


def test_paper_table1_structure3_prefers_a_small_feedback_run() -> None:
    # Table 1 (S3), equal J assumed: the rule picks the run with the smallest |k1|, |k7|.
    table = [(1, 0.1692, 7.0e-5), (2, 0.1509, 0.0002), (5, -0.0145, 0.0015), (12, 0.0643, 0.001)]
    runs = [s3(i, 1.0, k1, k7) for i, k1, k7 in table]
    assert select_preferred_run(runs, S3_BOUNDS) == 5


def test_bad_selection_inputs_are_refused() -> None:
    assert select_preferred_run([], S1_BOUNDS) is None
    with pytest.raises(ValueError, match="selection.rule"):
        select_preferred_run([], S1_BOUNDS, rule="fancy")
    with pytest.raises(ValueError, match="selection.tolerance"):
        select_preferred_run([], S1_BOUNDS, tolerance=math.nan)
    with pytest.raises(ValueError, match="non-finite"):
        select_preferred_run([Candidate(0, math.inf, {})], S1_BOUNDS)


def test_summary_statistics() -> None:
    values = [0.3, 0.1, 0.2, 0.4]
    summary = summarize_fitness(values)
    assert summary == {
        "count": 4,
        "best": 0.1,
        "median": pytest.approx(0.25),
        "worst": 0.4,
        "mean": pytest.approx(0.25),
        "std": pytest.approx(float(np.std(values, ddof=1))),
    }
    assert summarize_fitness([2.0])["std"] == 0.0
    assert summarize_fitness([])["best"] is None
    with pytest.raises(ValueError, match="finite"):
        summarize_fitness([1.0, math.nan])
    full = study_summary(
        [Candidate(0, 0.2, {"k1": 0.4}), Candidate(1, 0.201, {"k1": 0.0})],
        S1_BOUNDS,
        tolerance=0.01,
        rule="smallest_feedback",
        run_counts={"succeeded": 2},
    )
    assert full.best_run_index == 0 and full.preferred_run_index == 1
    assert full.selection == Selection(tolerance=0.01, rule="smallest_feedback")
    assert full.measure == "J" and full.runs == {"succeeded": 2}
    assert full.to_dict() == {
        "count": 2,
        "best": 0.2,
        "median": full.median,
        "worst": 0.201,
        "mean": full.mean,
        "std": full.std,
        "measure": "J",
        "best_run_index": 0,
        "preferred_run_index": 1,
        "selection": {"tolerance": 0.01, "rule": "smallest_feedback"},
        "runs": {"succeeded": 2},
    }
    assert StudySummary.from_dict(full.to_dict()) == full


def test_a_multi_objective_summary_is_by_hypervolume_largest_best() -> None:
    # J is the recommended point's first objective: run 2 has the lowest but the smallest front
    runs = [
        Candidate(0, 0.35, {"k1": 0.4}, hypervolume=0.100),
        Candidate(1, 0.36, {"k1": 0.0}, hypervolume=0.0995),
        Candidate(2, 0.30, {"k1": 0.0}, hypervolume=0.050),
    ]
    summary = study_summary(runs, S1_BOUNDS, tolerance=0.01, rule="smallest_feedback")
    assert summary.measure == "hypervolume"
    assert (summary.best, summary.median, summary.worst) == (0.100, 0.0995, 0.050)
    assert summary.best_run_index == 0
    assert summary.preferred_run_index == 1  # within 1 % of the largest, smaller feedback
    lowest = study_summary(runs, S1_BOUNDS, tolerance=0.01, rule="lowest_j")
    assert lowest.preferred_run_index == 0  # "lowest" reads minus the hypervolume
    assert [c.index for c in near_best(runs, 0.6)] == [0, 1, 2]
    assert [c.index for c in near_best(runs, 0.4)] == [0, 1]
    assert summarize_fitness([0.1, 0.3], maximise=True)["best"] == 0.3
    with pytest.raises(ValueError, match="hypervolume"):
        study_summary([runs[0], Candidate(3, 0.2, {})], S1_BOUNDS, tolerance=0.01, rule="lowest_j")


def test_run_seeds_follow_seedsequence_spawn() -> None:
    children = np.random.SeedSequence(42).spawn(12)
    for index in (0, 5, 11):
        expected = np.random.default_rng(children[index]).random(5)
        assert np.array_equal(run_rng(42, 12, index).random(5), expected)
        assert run_seed_sequence(42, 12, index).spawn_key == (index,)
    seeds = {run_seed(42, 12, i) for i in range(12)}
    assert len(seeds) == 12 and all(0 <= s < 2**63 for s in seeds)
    assert run_seed(42, 12, 3) == run_seed(42, 5, 3)  # a run's stream does not depend on N
    with pytest.raises(InvalidJobArgument, match="run_index: must be in") as caught:
        run_seed(42, 12, 12)
    assert caught.value.field == "run_index"
