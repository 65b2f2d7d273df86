"""The comparison statistics against hand-checked values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import mannwhitneyu

from drivetune.reports.stats import (
    Sample,
    a12,
    a12_magnitude,
    compare_samples,
    holm,
    mann_whitney,
    success_rate,
    success_threshold,
)


def test_a12_of_identical_samples_is_one_half() -> None:
    assert a12([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]) == 0.5
    assert a12([4.0], [4.0]) == 0.5


def test_a12_of_disjoint_samples_is_zero_or_one() -> None:
    assert a12([5.0, 6.0], [1.0, 2.0]) == 1.0
    assert a12([1.0, 2.0], [5.0, 6.0]) == 0.0


def test_a12_counts_ties_as_one_half() -> None:
    # pairs (2,2) (2,3) (2,2) (2,3): no x > y, two ties -> 1/4
    assert a12([2.0, 2.0], [2.0, 3.0]) == 0.25
    # pairs (1,2) (3,2): one x > y -> 1/2
    assert a12([1.0, 3.0], [2.0]) == 0.5


def test_a12_is_u_over_mn() -> None:
    x, y = [0.31, 0.35, 0.29, 0.4, 0.33], [0.36, 0.3, 0.41, 0.38]
    u, _ = mann_whitney(x, y)
    assert a12(x, y) == pytest.approx(u / (len(x) * len(y)))
    assert a12(x, y) + a12(y, x) == pytest.approx(1.0)


def test_a12_magnitudes_follow_vargha_delaney() -> None:
    assert a12_magnitude(0.5) == "negligible"
    assert a12_magnitude(0.45) == "negligible"
    assert a12_magnitude(0.6) == "small"
    assert a12_magnitude(0.3) == "medium"
    assert a12_magnitude(0.0) == "large"


def test_holm_step_down_on_a_hand_checked_example() -> None:
    # sorted: 0.005 (x4 = 0.02), 0.01 (x3 = 0.03), 0.03 (x2 = 0.06), 0.04 (x1 = 0.04 -> 0.06)
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])


def test_holm_caps_at_one_and_keeps_order_monotone() -> None:
    assert holm([0.5, 0.6]) == [1.0, 1.0]
    assert holm([0.2]) == [0.2]
    assert holm([]) == []
    adjusted = holm([0.001, 0.2, 0.02, 0.04, 0.9])
    order = sorted(range(5), key=[0.001, 0.2, 0.02, 0.04, 0.9].__getitem__)
    assert [adjusted[i] for i in order] == sorted(adjusted)


def test_holm_rejects_values_outside_unit_interval() -> None:
    with pytest.raises(ValueError, match="pvalues"):
        holm([0.1, 1.5])


def test_mann_whitney_matches_scipy_and_the_exact_small_sample_p() -> None:
    u, p = mann_whitney([1.0, 2.0, 3.0], [4.0, 5.0, 6.0])
    assert u == 0.0
    assert p == pytest.approx(2 / 20)  # both extreme orderings out of C(6, 3) = 20
    x, y = [0.3, 0.5, 0.2, 0.9], [0.4, 0.8, 0.7]
    reference = mannwhitneyu(x, y, alternative="two-sided")
    assert mann_whitney(x, y) == (
        pytest.approx(reference.statistic),
        pytest.approx(reference.pvalue),
    )


def test_mann_whitney_of_constant_samples_is_not_significant() -> None:
    assert mann_whitney([1.0, 1.0], [1.0, 1.0])[1] == 1.0


def test_success_threshold_and_rate() -> None:
    assert success_threshold(2.0, 0.01) == pytest.approx(2.02)
    assert success_threshold(-2.0, 0.5) == pytest.approx(-1.0)
    assert success_rate([1.0, 1.005, 1.2], 1.01) == pytest.approx(2 / 3)
    assert success_rate([1.0, 1.2], 1.01, finished=4) == 0.25
    assert success_rate([], 1.0, finished=0) == 0.0
    with pytest.raises(ValueError, match="finished"):
        success_rate([1.0, 2.0], 3.0, finished=1)


def test_compare_samples_statistics_and_pairs() -> None:
    result = compare_samples(
        [Sample("A", (1.0, 1.005, 1.2)), Sample("B", (1.02, 1.3), finished=3)], tolerance=0.01
    )
    assert result["best_seen"] == 1.0
    assert result["success_threshold"] == pytest.approx(1.01)
    a, b = result["samples"]["A"], result["samples"]["B"]
    assert (a["count"], a["best"], a["median"], a["worst"]) == (3, 1.0, 1.005, 1.2)
    assert a["mean"] == pytest.approx((1.0 + 1.005 + 1.2) / 3)
    assert a["std"] == pytest.approx(0.11406, rel=1e-4)
    assert a["success_rate"] == pytest.approx(2 / 3)
    assert (b["finished"], b["success_rate"]) == (3, 0.0)
    (pair,) = result["pairs"]
    assert (pair["a"], pair["b"]) == ("A", "B")
    assert pair["a12"] == pytest.approx(1 / 6)  # only 1.2 > 1.02 among the 6 pairs
    assert pair["magnitude"] == "large"
    assert pair["lower"] == "A"
    assert pair["p_holm"] == pair["p_value"]  # one pair: nothing to adjust


def test_compare_samples_applies_holm_over_all_pairs() -> None:
    result = compare_samples(
        [
            Sample("x", (1.0, 1.1, 1.2, 1.3, 1.4)),
            Sample("y", (2.0, 2.1, 2.2, 2.3, 2.4)),
            Sample("z", (1.05, 1.15, 1.25, 1.35, 1.45)),
        ]
    )
    raw = [p["p_value"] for p in result["pairs"]]
    assert [p["p_holm"] for p in result["pairs"]] == pytest.approx(holm(raw))
    assert all(p["p_holm"] >= p["p_value"] for p in result["pairs"])
    xy = result["pairs"][0]
    assert (xy["a"], xy["b"], xy["a12"], xy["lower"]) == ("x", "y", 0.0, "x")


def test_compare_samples_with_an_empty_sample_has_no_test() -> None:
    result = compare_samples([Sample("a", (1.0, 2.0)), Sample("b", (), finished=2)])
    (pair,) = result["pairs"]
    assert pair["p_value"] is None and pair["a12"] is None and pair["p_holm"] is None
    assert result["samples"]["b"]["success_rate"] == 0.0
    assert result["samples"]["b"]["best"] is None


def test_compare_samples_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="at least two"):
        compare_samples([Sample("a", (1.0,))])
    with pytest.raises(ValueError, match="unique"):
        compare_samples([Sample("a", (1.0,)), Sample("a", (2.0,))])
    with pytest.raises(ValueError, match="finite"):
        compare_samples([Sample("a", (math.nan,)), Sample("b", (2.0,))])


def test_a12_equals_the_pairwise_count_with_ties() -> None:
    """The binary-search count is the obvious n × m comparison, to the bit."""
    rng = np.random.default_rng(0)
    for n, m in ((1, 1), (10, 10), (7, 13), (100, 50)):
        for _ in range(50):
            x = rng.integers(0, 5, n).astype(float)
            y = rng.integers(0, 5, m).astype(float)
            pairs = np.subtract.outer(x, y)
            expected = (np.count_nonzero(pairs > 0) + 0.5 * np.count_nonzero(pairs == 0)) / (n * m)
            assert a12(x, y) == expected
