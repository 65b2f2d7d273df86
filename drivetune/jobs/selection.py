"""Choice of a study's preferred run (MODEL.md §9, the paper's §3.4.1).

The paper keeps, among its 12 runs of near-equal error, the one whose additional-feedback gains
(k1, k4, k7) are smallest, because those gains multiply noisy derivative estimates. Here:

1. the *near-equal* runs are those with ``J - J_best <= tolerance * |J_best|`` (relative
   tolerance, default 1 %);
2. rule ``"smallest_feedback"`` (default) ranks them by ``sum(|g| / (hi - lo))`` over the
   feedback gains ``k1``, ``k4``, ``k7`` the structure has, each normalised by the width of its
   search bound so gains of different scales weigh alike; rule ``"lowest_j"`` ranks by J only;
3. ties go to the lower J, then the lower run index.

A multi-objective study's runs (issue 22) carry their front's hypervolume, and "near-equal"
and "lowest" are then read on the hypervolume, larger being better (:attr:`Candidate.score`);
rule ``"smallest_feedback"`` ranks by the gains of each run's recommended point.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from drivetune.jobs.errors import InvalidJobArgument

FEEDBACK_GAINS: tuple[str, ...] = ("k1", "k4", "k7")
DEFAULT_TOLERANCE = 0.01
DEFAULT_RULE = "smallest_feedback"
SELECTION_RULES: tuple[str, ...] = ("smallest_feedback", "lowest_j")


@dataclass(frozen=True)
class Candidate:
    """A finished run as seen by the selection: its index, fitness and gains, and for a
    multi-objective run its front's hypervolume (``J`` is then the recommended point's first
    objective)."""

    index: int
    J: float
    gains: Mapping[str, float]
    hypervolume: float | None = None

    @property
    def score(self) -> float:
        """What the selection minimises: J, or minus the hypervolume when there is one."""
        return self.J if self.hypervolume is None else -self.hypervolume


def is_multi_objective(candidates: Sequence[Candidate]) -> bool:
    """Whether the candidates are multi-objective runs (each has a hypervolume); mixing runs
    with and without one is an error."""
    with_volume = [c.hypervolume is not None for c in candidates]
    if any(with_volume) and not all(with_volume):
        raise InvalidJobArgument("candidates", "some runs have a hypervolume and some do not")
    return bool(with_volume) and all(with_volume)


def feedback_size(gains: Mapping[str, float], bounds: Mapping[str, Sequence[float]]) -> float:
    """Return ``sum(|g| / (hi - lo))`` over the feedback gains present in ``gains``.

    Parameters
    ----------
    gains
        Gain values by name.
    bounds
        Search bounds ``(lo, hi)`` by gain name; every feedback gain present needs one.

    Returns
    -------
    float
        The normalised size of the additional-feedback gains (0 when there are none).
    """
    total = 0.0
    for name in FEEDBACK_GAINS:
        if name not in gains:
            continue
        if name not in bounds:
            raise InvalidJobArgument("bounds", f"missing the bound of feedback gain {name!r}")
        lo, hi = (float(v) for v in bounds[name])
        if not hi > lo:
            raise InvalidJobArgument(f"bounds.{name}", f"need lo < hi, got ({lo}, {hi})")
        total += abs(float(gains[name])) / (hi - lo)
    return total


def check_selection(tolerance: float, rule: str) -> None:
    """Raise :class:`InvalidJobArgument` (a ``ValueError``) unless ``tolerance`` is finite and
    ≥ 0 and ``rule`` is known."""
    if not (math.isfinite(tolerance) and tolerance >= 0.0):
        raise InvalidJobArgument("selection.tolerance", f"must be finite and >= 0, got {tolerance}")
    if rule not in SELECTION_RULES:
        raise InvalidJobArgument(
            "selection.rule", f"must be one of {SELECTION_RULES}, got {rule!r}"
        )


def near_best(candidates: Sequence[Candidate], tolerance: float) -> list[Candidate]:
    """Return the candidates whose :attr:`~Candidate.score` (J, or minus the hypervolume) is
    within the relative ``tolerance`` of the best."""
    if not candidates:
        return []
    is_multi_objective(candidates)
    best = min(c.score for c in candidates)
    return [c for c in candidates if c.score - best <= tolerance * abs(best)]


def select_preferred_run(
    candidates: Sequence[Candidate],
    bounds: Mapping[str, Sequence[float]],
    *,
    tolerance: float = DEFAULT_TOLERANCE,
    rule: str = DEFAULT_RULE,
) -> int | None:
    """Return the index of the preferred run, or None when there is no candidate.

    Parameters
    ----------
    candidates
        The succeeded runs (finite J).
    bounds
        Search bounds by gain name (normalise the feedback gains).
    tolerance
        Relative tolerance on J defining "near-equal error".
    rule
        ``"smallest_feedback"`` or ``"lowest_j"``.

    Returns
    -------
    int or None
        The chosen run's ``index``.
    """
    check_selection(tolerance, rule)
    for candidate in candidates:
        if not math.isfinite(candidate.score):
            raise InvalidJobArgument("candidates", f"run {candidate.index} has a non-finite score")
    pool = near_best(candidates, tolerance)
    if not pool:
        return None
    if rule == "lowest_j":
        chosen = min(pool, key=lambda c: (c.score, c.index))
    else:
        chosen = min(pool, key=lambda c: (feedback_size(c.gains, bounds), c.score, c.index))
    return chosen.index
