"""Statistics for comparing optimisers over independent seeded runs (pure: numpy and scipy).

For samples of J (minimised) from several studies:

- per sample: best, median, mean, worst and sample standard deviation
  (:func:`drivetune.jobs.summary.summarize_fitness`), and the *success rate* — the share of
  finished runs whose J lies within a relative ``tolerance`` of the best J seen in any sample;
- per pair: the two-sided Mann–Whitney U (rank-sum) test, its p-value adjusted for the number of
  pairs by Holm's step-down method, and the Vargha–Delaney A12 effect size;
- for the CI gate, the same test with its *exact* permutation distribution
  (:func:`exact_mann_whitney`, ties included) and the Hodges–Lehmann shift.

The repeatability benchmark reuses this module; nothing here touches a database or HTTP.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from drivetune.jobs.summary import summarize_fitness

A12_THRESHOLDS: tuple[tuple[float, str], ...] = (
    (0.06, "negligible"),
    (0.14, "small"),
    (0.21, "medium"),
)
"""Vargha & Delaney (2000): ``|A12 − 0.5|`` below 0.06 negligible, 0.14 small, 0.21 medium."""


def _finite(values: Sequence[float] | np.ndarray, name: str) -> np.ndarray:
    array = np.asarray(values, dtype=np.float64).ravel()
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: values must be finite")
    return array


def a12(x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray) -> float:
    """Return the Vargha–Delaney effect size ``A12 = P(X > Y) + ½·P(X = Y)``.

    Parameters
    ----------
    x, y
        Two non-empty samples.

    Returns
    -------
    float
        In ``[0, 1]``; 0.5 means no difference. For a minimised J, ``A12 < 0.5`` says runs of
        ``x`` tend to score *lower* (better) than runs of ``y``.
    """
    xs, ys = _finite(x, "x"), _finite(y, "y")
    if xs.size == 0 or ys.size == 0:
        raise ValueError("a12: both samples need at least one value")
    # Counted by binary search in the sorted y (O((n + m) log m), not an n × m comparison):
    # the same integers, so the same value.
    ordered = np.sort(ys)
    below = np.searchsorted(ordered, xs, side="left")
    at_or_below = np.searchsorted(ordered, xs, side="right")
    greater = int(below.sum())
    equal = int((at_or_below - below).sum())
    return float((greater + 0.5 * equal) / (xs.size * ys.size))


def a12_magnitude(value: float) -> str:
    """Return Vargha & Delaney's label of an A12: negligible, small, medium or large."""
    distance = abs(value - 0.5)
    for threshold, label in A12_THRESHOLDS:
        if distance < threshold:
            return label
    return "large"


def holm(pvalues: Sequence[float]) -> list[float]:
    """Adjust p-values for multiple comparisons by Holm's step-down method.

    With the ``m`` p-values sorted ascending, ``p(1) ≤ … ≤ p(m)``, the adjusted value of the
    ``i``-th is ``max_{j ≤ i} min(1, (m − j + 1)·p(j))``; results are returned in input order.

    Parameters
    ----------
    pvalues
        Raw p-values in ``[0, 1]``.

    Returns
    -------
    list of float
        The adjusted p-values, each ≥ its raw value and ≤ 1.
    """
    raw = np.asarray(pvalues, dtype=np.float64).ravel()
    if raw.size and (not np.all(np.isfinite(raw)) or raw.min() < 0.0 or raw.max() > 1.0):
        raise ValueError("pvalues: must lie in [0, 1]")
    m = raw.size
    order = np.argsort(raw, kind="stable")
    adjusted = np.empty(m)
    running = 0.0
    for rank, index in enumerate(order):
        running = max(running, min(1.0, (m - rank) * raw[index]))
        adjusted[index] = running
    return [float(p) for p in adjusted]


def mann_whitney(
    x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray
) -> tuple[float, float]:
    """Return the two-sided Mann–Whitney U statistic of ``x`` and its p-value (scipy).

    The statistic counts the pairs with ``x > y`` (ties count ½), so ``U / (n_x·n_y)`` is
    :func:`a12`.
    """
    from scipy.stats import mannwhitneyu  # here: scipy.stats loads scipy.optimize (slow start-up)

    xs, ys = _finite(x, "x"), _finite(y, "y")
    if xs.size == 0 or ys.size == 0:
        raise ValueError("mann_whitney: both samples need at least one value")
    result = mannwhitneyu(xs, ys, alternative="two-sided")
    pvalue = float(result.pvalue)
    return float(result.statistic), (1.0 if math.isnan(pvalue) else min(1.0, pvalue))


EXACT_SPLITS_LIMIT = 2_000_000
"""Largest number of splits :func:`exact_mann_whitney` enumerates (``C(20, 10)`` is 184,756)."""


@functools.lru_cache(maxsize=4)
def _splits(total: int, first: int) -> np.ndarray:
    """Every choice of ``first`` of ``total`` positions, ``(C(total, first), first)``."""
    return np.array(list(itertools.combinations(range(total), first)), dtype=np.int16)


def exact_mann_whitney(x: Sequence[float], y: Sequence[float]) -> tuple[float, float]:
    """Return the Mann–Whitney U of ``x`` and its exact two-sided permutation p-value.

    Under the null hypothesis every split of the pooled values into groups of ``len(x)`` and
    ``len(y)`` is equally likely; all ``C(n + m, n)`` splits are enumerated and the p-value is
    twice the smaller tail share, ``2·min(P(U ≥ u), P(U ≤ u))`` capped at 1 (scipy's two-sided
    convention). Ties get mid-ranks and are permuted with everything else, so the distribution
    is exact with ties too, where scipy's ``method="exact"`` assumes none: it equals
    ``mannwhitneyu(x, y, method="exact")`` without ties and
    ``mannwhitneyu(x, y, method=PermutationMethod(n_resamples=inf))`` (about 5 s at 10 + 10
    here, against milliseconds) with them. The smallest p it can give is ``2 / C(n + m, n)``
    (:func:`smallest_exact_p`).

    Raises
    ------
    ValueError
        For an empty sample, non-finite values, or more than :data:`EXACT_SPLITS_LIMIT` splits.
    """
    xs, ys = _finite(x, "x"), _finite(y, "y")
    n, m = xs.size, ys.size
    if n == 0 or m == 0:
        raise ValueError("exact_mann_whitney: both samples need at least one value")
    if math.comb(n + m, n) > EXACT_SPLITS_LIMIT:
        raise ValueError(f"exact_mann_whitney: C({n + m}, {n}) splits are too many to enumerate")
    from scipy.stats import rankdata  # here: scipy.stats loads scipy.optimize (slow start-up)

    ranks = rankdata(np.concatenate([xs, ys]))
    offset = n * (n + 1) / 2
    u_all = ranks[_splits(n + m, n)].sum(axis=1) - offset
    u_observed = float(ranks[:n].sum() - offset)
    # mid-ranks are multiples of 1/2, so these sums are exact; the margin only guards rounding
    upper = np.count_nonzero(u_all >= u_observed - 1e-9) / u_all.size
    lower = np.count_nonzero(u_all <= u_observed + 1e-9) / u_all.size
    return u_observed, float(min(1.0, 2.0 * min(upper, lower)))


def smallest_exact_p(n: int, m: int) -> float:
    """Return the smallest two-sided p :func:`exact_mann_whitney` can give: ``2 / C(n+m, n)``
    (every value of one sample below every value of the other, no ties)."""
    return min(1.0, 2.0 / math.comb(n + m, n))


def hodges_lehmann_shift(x: Sequence[float], y: Sequence[float]) -> float:
    """Return the Hodges–Lehmann estimate of the shift of ``x`` against ``y``: the median of
    all pairwise differences ``x_i − y_j`` (the location shift that goes with the rank-sum
    test; positive when ``x`` tends to be larger)."""
    xs, ys = _finite(x, "x"), _finite(y, "y")
    if xs.size == 0 or ys.size == 0:
        raise ValueError("hodges_lehmann_shift: both samples need at least one value")
    return float(np.median(xs[:, None] - ys[None, :]))


def success_threshold(best: float, tolerance: float) -> float:
    """Return the largest J counted as a success: ``best + tolerance·|best|``."""
    if not (math.isfinite(tolerance) and tolerance >= 0.0):
        raise ValueError(f"tolerance: must be finite and >= 0, got {tolerance}")
    return best + tolerance * abs(best)


def success_rate(
    values: Sequence[float] | np.ndarray, threshold: float, finished: int | None = None
) -> float:
    """Return the share of ``finished`` runs whose J is at most ``threshold``.

    Parameters
    ----------
    values
        J of the succeeded runs.
    threshold
        See :func:`success_threshold`.
    finished
        Runs that ended (failed runs count as failures); ``len(values)`` when omitted.

    Returns
    -------
    float
        In ``[0, 1]``; 0 when nothing finished.
    """
    array = _finite(values, "values")
    total = array.size if finished is None else finished
    if total < array.size:
        raise ValueError(f"finished: {total} is fewer than the {array.size} values")
    return float(np.count_nonzero(array <= threshold) / total) if total else 0.0


@dataclass(frozen=True)
class Sample:
    """The J values of one study (or any labelled group of runs)."""

    label: str
    values: tuple[float, ...]
    finished: int | None = None


def compare_samples(
    samples: Sequence[Sample], *, tolerance: float = 0.01, maximise: bool = False
) -> dict[str, Any]:
    """Compare samples of J: per-sample statistics and pairwise tests.

    Parameters
    ----------
    samples
        At least two labelled samples (labels unique).
    tolerance
        Relative tolerance of a success (see :func:`success_threshold`).
    maximise
        The values are better when larger (the hypervolumes of multi-objective runs, issue
        22): ``best_seen`` is the largest, a success lies at or above
        ``best_seen − tolerance·|best_seen|`` and each sample's ``best`` is its largest.

    Returns
    -------
    dict
        ``best_seen`` and ``success_threshold``; ``samples``: per label, the
        :func:`~drivetune.jobs.summary.summarize_fitness` statistics, ``finished`` and
        ``success_rate``; ``pairs``: for every pair ``(a, b)`` in input order, ``u`` (of ``a``),
        ``p_value``, ``p_holm`` (Holm over all testable pairs), ``a12`` and its ``magnitude``,
        ``lower`` (the label whose runs tend to score lower, None when A12 = 0.5) and
        ``better`` (``lower``, or with ``maximise`` the other label of a decided pair). A pair
        with an empty sample has None for the tests.
    """
    if len(samples) < 2:
        raise ValueError("samples: at least two are needed")
    labels = [s.label for s in samples]
    if len(set(labels)) != len(labels):
        raise ValueError("samples: labels must be unique")
    arrays = {s.label: _finite(s.values, s.label) for s in samples}
    sign = -1.0 if maximise else 1.0  # the success band is read on minimised values
    pooled = np.concatenate(list(arrays.values()))
    best = sign * float((sign * pooled).min()) if pooled.size else None
    threshold = sign * success_threshold(sign * best, tolerance) if best is not None else None
    per_sample: dict[str, dict[str, Any]] = {}
    for sample in samples:
        values = arrays[sample.label]
        finished = values.size if sample.finished is None else sample.finished
        stats: dict[str, Any] = dict(summarize_fitness(values.tolist(), maximise=maximise))
        stats["finished"] = int(finished)
        stats["success_rate"] = (
            success_rate(sign * values, sign * threshold, finished)
            if threshold is not None
            else None
        )
        per_sample[sample.label] = stats
    pairs = [_pair(a, b, arrays[a], arrays[b]) for a, b in itertools.combinations(labels, 2)]
    for pair in pairs:
        decided = pair["lower"] is not None
        other = pair["b"] if pair["lower"] == pair["a"] else pair["a"]
        pair["better"] = (other if maximise else pair["lower"]) if decided else None
    tested = [pair for pair in pairs if pair["p_value"] is not None]
    for pair, adjusted in zip(tested, holm([p["p_value"] for p in tested]), strict=True):
        pair["p_holm"] = adjusted
    return {
        "tolerance": tolerance,
        "best_seen": best,
        "success_threshold": threshold,
        "samples": per_sample,
        "pairs": pairs,
    }


def better_label(measure: str) -> str:
    """How a comparison names the better side of a pair: ``"lower J"``, or ``"larger
    hypervolume"`` (a :func:`compare_studies` ``measure``)."""
    return "lower J" if measure == "J" else f"larger {measure}"


class IncomparableStudies(ValueError):
    """Multi-objective and single-objective studies given to one comparison."""


def compare_studies(
    samples: Sequence[Sample], measures: Sequence[str], *, field: str, tolerance: float = 0.01
) -> dict[str, Any]:
    """Compare studies by what they are measured by: :func:`compare_samples` of their J, or of
    their runs' hypervolumes (larger is better) when every study is multi-objective.

    The one rule of ``GET /api/v1/compare`` and :func:`drivetune.compare`.

    Parameters
    ----------
    samples
        One sample per study: J of its succeeded runs, or their hypervolumes.
    measures
        Per study, ``"J"`` or ``"hypervolume"``
        (:func:`drivetune.engine.parameters.measure_of` of its problem).
    field
        The argument the studies came in, named when they are refused.
    tolerance
        Relative tolerance of a success.

    Returns
    -------
    dict
        :func:`compare_samples`'s answer and ``measure``.

    Raises
    ------
    IncomparableStudies
        Naming ``field`` when multi-objective and single-objective studies are mixed.
    """
    kinds = set(measures)
    if len(kinds) > 1:
        raise IncomparableStudies(
            f"{field}: multi-objective studies (compared by hypervolume) and single-objective "
            "ones (by J) cannot be compared"
        )
    measure = kinds.pop() if kinds else "J"
    result = compare_samples(samples, tolerance=tolerance, maximise=measure == "hypervolume")
    return {"measure": measure, **result}


def _pair(a: str, b: str, x: np.ndarray, y: np.ndarray) -> dict[str, Any]:
    pair: dict[str, Any] = {
        "a": a,
        "b": b,
        "u": None,
        "p_value": None,
        "p_holm": None,
        "a12": None,
        "magnitude": None,
        "lower": None,
    }
    if x.size == 0 or y.size == 0:
        return pair
    u, p = mann_whitney(x, y)
    effect = a12(x, y)
    pair.update(u=u, p_value=p, a12=effect, magnitude=a12_magnitude(effect))
    pair["lower"] = a if effect < 0.5 else b if effect > 0.5 else None
    return pair


# -- anytime statistics of a convergence history (COCO, Hansen et al. 2021) --------------------


def _history_rows(history: Sequence[Sequence[float]]) -> np.ndarray:
    rows = np.asarray(history, dtype=np.float64)
    if rows.size == 0:
        return np.empty((0, 3))
    if rows.ndim != 2 or rows.shape[1] != 3:
        raise ValueError("history: expected rows of (iteration, nfev, best_f)")
    if np.any(np.diff(rows[:, 1]) < 0):
        raise ValueError("history: nfev must not decrease")
    return rows


def evaluations_to_target(history: Sequence[Sequence[float]], target: float) -> int | None:
    """Return the evaluations a run needed to reach ``best_f <= target`` (fixed target).

    Parameters
    ----------
    history
        ``(iteration, nfev, best_f)`` rows in order (an optimiser's best-so-far history).
    target
        The J to reach.

    Returns
    -------
    int or None
        ``nfev`` of the first row whose best-so-far is at most ``target`` — resolved to whole
        iterations, since the history has one row per iteration; None when never reached.
    """
    rows = _history_rows(history)
    reached = np.flatnonzero(rows[:, 2] <= target)
    return int(rows[reached[0], 1]) if reached.size else None


def best_at_evaluations(history: Sequence[Sequence[float]], evaluations: float) -> float | None:
    """Return the best-so-far J after at most ``evaluations`` evaluations (fixed budget).

    Parameters
    ----------
    history
        ``(iteration, nfev, best_f)`` rows in order.
    evaluations
        The budget at which to read the history.

    Returns
    -------
    float or None
        ``best_f`` of the last row with ``nfev <= evaluations``; None when the first iteration
        needed more evaluations than that.
    """
    rows = _history_rows(history)
    within = np.flatnonzero(rows[:, 1] <= evaluations)
    return float(rows[within[-1], 2]) if within.size else None


def expected_running_time(runtimes: Sequence[int | None], spent: Sequence[int]) -> float:
    """Return COCO's expected running time (ERT) of a set of runs for one target.

    ``ERT = (Σ evaluations of the successful runs to reach the target + Σ evaluations spent by
    the unsuccessful runs) / number of successful runs`` — an unsuccessful run counts all the
    evaluations it spent (its whole budget).

    Parameters
    ----------
    runtimes
        Per run, the evaluations it needed to reach the target (:func:`evaluations_to_target`),
        or None when it never did.
    spent
        Per run, the evaluations it spent in total.

    Returns
    -------
    float
        The ERT in evaluations; ``inf`` when no run reached the target.
    """
    if len(runtimes) != len(spent):
        raise ValueError("runtimes and spent: need one entry per run")
    total = 0.0
    successes = 0
    for needed, used in zip(runtimes, spent, strict=True):
        if used < 0 or (needed is not None and not 0 <= needed <= used):
            raise ValueError("runtimes: each must lie in [0, spent]; spent must be >= 0")
        if needed is None:
            total += used
        else:
            total += needed
            successes += 1
    return total / successes if successes else math.inf
