"""``drivetune.compare``: the J of two or more studies side by side, with the pairwise tests.

The statistics of ``GET /api/v1/compare`` and the dashboard's Compare view, by the same rule
(:func:`drivetune.reports.stats.compare_studies`): per study the J statistics and the success
rate (runs within ``tolerance`` of the best J seen), per pair the two-sided Mann–Whitney U test,
its Holm-adjusted p over all pairs and the Vargha–Delaney A12 effect size. Multi-objective
studies are compared by their runs' hypervolumes instead (larger is better, docs/pareto.md);
a multi-objective study is not compared with a single-objective one.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from drivetune.errors import FieldError
from drivetune.public.tuning import TuneResult

if TYPE_CHECKING:
    import pandas


__all__ = ["Comparison", "compare"]


@dataclass(frozen=True)
class Comparison:
    """The comparison of studies' J (of their runs' hypervolumes, for multi-objective studies).

    Attributes
    ----------
    tolerance : float
        Relative tolerance of a success.
    best_seen : float
        The lowest J of all runs compared (the largest hypervolume).
    success_threshold : float
        J at or below which a run succeeded (hypervolume at or above which).
    samples : dict
        Per study label: ``count``, ``best``, ``median``, ``worst``, ``mean``, ``std``,
        ``finished`` and ``success_rate``.
    pairs : list of dict
        Per pair ``(a, b)``: ``u``, ``p_value``, ``p_holm``, ``a12`` (the probability that a run
        of ``a`` scores higher than one of ``b``), its ``magnitude``, ``lower`` (the label
        whose runs tend to score lower) and ``better`` (whose runs tend to be better: lower J,
        larger hypervolume).
    measure : str
        What is compared: ``"J"`` or ``"hypervolume"``.
    """

    tolerance: float
    best_seen: float | None
    success_threshold: float | None
    samples: dict[str, dict[str, Any]]
    pairs: list[dict[str, Any]]
    measure: str = "J"

    def to_pandas(self) -> tuple[pandas.DataFrame, pandas.DataFrame]:
        """The per-study statistics and the pairwise tests as two DataFrames (needs pandas)."""
        try:
            import pandas
        except ImportError:
            raise ImportError("to_pandas: needs pandas (pip install pandas)") from None
        samples = pandas.DataFrame.from_dict(self.samples, orient="index")
        return samples, pandas.DataFrame(self.pairs)

    def __str__(self) -> str:
        from drivetune.reports.stats import better_label

        measure = self.measure
        lines = [f"best {measure} seen {self.best_seen:.6g}, success within {self.tolerance:g}"]
        for label, stats in self.samples.items():
            lines.append(
                f"  {label}: best {stats['best']:.6g}, median {stats['median']:.6g}, "
                f"worst {stats['worst']:.6g}, success {stats['success_rate']:.2f}"
            )
        for pair in self.pairs:
            if pair["p_value"] is None:
                lines.append(f"  {pair['a']} vs {pair['b']}: not testable")
                continue
            test = f"p {pair['p_value']:.3g} (Holm {pair['p_holm']:.3g})"
            effect = f"A12 {pair['a12']:.2f} ({pair['magnitude']})"
            better = pair["better"] or "tie"
            sense = better_label(measure)
            lines.append(f"  {pair['a']} vs {pair['b']}: {test}, {effect}, {sense}: {better}")
        return "\n".join(lines)


def compare(*results: TuneResult, tolerance: float = 0.01) -> Comparison:
    """Compare the J of two or more tuning results, or the hypervolumes of their runs' fronts
    when every result is multi-objective (as ``GET /api/v1/compare`` does).

    Parameters
    ----------
    *results : TuneResult
        At least two results (of :func:`drivetune.tune` or :meth:`drivetune.Client.result`);
        each is labelled by its optimiser, numbered when two share one.
    tolerance : float
        Relative tolerance of a success: a run within ``tolerance`` of the best J (the largest
        hypervolume) seen.

    Returns
    -------
    Comparison

    Raises
    ------
    ValueError
        For fewer than two results, or multi-objective results mixed with single-objective
        ones (naming ``results``).
    """
    from drivetune.reports.stats import Sample, compare_studies

    if len(results) < 2:
        raise FieldError("results", "at least two are needed")
    for result in results:
        if not isinstance(result, TuneResult):
            kind = type(result).__name__
            raise FieldError("results", f"each must be a TuneResult, got {kind}")
    if isinstance(tolerance, bool) or not isinstance(tolerance, numbers.Real):
        raise FieldError("tolerance", f"must be a number, got {type(tolerance).__name__}")
    labels = _labels([result.label for result in results])
    samples = [
        Sample(label, tuple(result.measured)) for label, result in zip(labels, results, strict=True)
    ]
    done = compare_studies(
        samples, [result.measure for result in results], field="results", tolerance=tolerance
    )
    return Comparison(
        tolerance=float(done["tolerance"]),
        best_seen=done["best_seen"],
        success_threshold=done["success_threshold"],
        samples=done["samples"],
        pairs=done["pairs"],
        measure=done["measure"],
    )


def _labels(labels: Sequence[str]) -> list[str]:
    """Labels made unique: a repeated label gets `` (2)``, `` (3)``… from its second use."""
    seen: dict[str, int] = {}
    unique = []
    for label in labels:
        seen[label] = seen.get(label, 0) + 1
        unique.append(label if seen[label] == 1 else f"{label} ({seen[label]})")
    return unique
