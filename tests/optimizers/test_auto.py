"""The recommended tuner: its phases, the polish's gradient batches, and the drive targets."""

from __future__ import annotations

import numpy as np
import pytest

from drivetune.engine import Problem
from drivetune.optimizers import Budget, minimize

from .helpers import BOX, Recorder, wall_objective

BEST_KNOWN = {1: 0.3489091605, 3: 0.3480768886}
"""Lowest J of the long reference runs of ``bench/auto_tuner.py`` (bench/results/)."""


def run(objective, box, budget: int, seed: int = 2, **config):
    recorder = Recorder(objective, box)
    result = minimize(
        "auto", recorder, box, budget=Budget(budget), rng=np.random.default_rng(seed), config=config
    )
    return result, recorder


def _is_difference_batch(batch: np.ndarray, width: np.ndarray, step: float = 1e-6) -> bool:
    """A polish request: the point, then one ±step (of the box width) move per coordinate."""
    if batch.shape[0] != batch.shape[1] + 1:
        return False
    moves = (batch[1:] - batch[0]) / width
    diagonal = np.abs(np.diag(moves))
    return bool(
        np.allclose(diagonal, step, rtol=1e-6) and not (moves - np.diag(np.diag(moves))).any()
    )


def test_the_evolution_phase_is_plain_cmaes_generation_for_generation() -> None:
    """Until the first polish, auto sends exactly the candidates the registry's cmaes sends."""
    _, auto = run(wall_objective, BOX, 600)
    plain = Recorder(wall_objective, BOX)
    minimize("cmaes", plain, BOX, budget=Budget(600), rng=np.random.default_rng(2))
    width = BOX[:, 1] - BOX[:, 0]
    first_polish = next(i for i, b in enumerate(auto.batches) if _is_difference_batch(b, width))
    assert first_polish >= 10
    for ours, theirs in zip(auto.batches[:first_polish], plain.batches, strict=False):
        np.testing.assert_array_equal(ours, theirs)
    spent = sum(b.shape[0] for b in auto.batches[:first_polish])
    assert 0.3 * 600 - 8 < spent <= 0.3 * 600 + 8  # global_fraction of the budget


def test_the_polish_sends_forward_difference_batches_and_lands_on_the_wall() -> None:
    result, recorder = run(wall_objective, BOX, 600)
    width = BOX[:, 1] - BOX[:, 0]
    polish = [b for b in recorder.batches if _is_difference_batch(b, width)]
    assert len(polish) >= 3
    for batch in polish:
        steps = np.diag((batch[1:] - batch[0]) / width)
        at_upper = batch[0] + 1e-6 * width > BOX[:, 1]
        assert np.all((steps < 0) == at_upper)  # backward only at the upper wall
    assert result.x[0] == BOX[0, 1]  # the optimum is on the wall, and the polish finds it
    assert result.nfev == 600


def test_a_converged_polish_resumes_the_same_evolution_strategy() -> None:
    """Between polishes the strategy goes on where it was: its batches stay plain cmaes's."""

    def bowl(X: np.ndarray) -> np.ndarray:
        return np.sum((X - np.array([0.3, -0.2])) ** 2, axis=1)

    box = np.array([[-1.0, 1.0], [-1.0, 1.0]])
    result, recorder = run(bowl, box, 3000)
    width = box[:, 1] - box[:, 0]
    polishing = [_is_difference_batch(b, width) for b in recorder.batches]
    first_polish = polishing.index(True)
    assert polishing.index(False, first_polish) < len(polishing) - 1  # the strategy resumes
    evolution = [b for b, p in zip(recorder.batches, polishing, strict=True) if not p]
    plain = Recorder(bowl, box)
    minimize("cmaes", plain, box, budget=Budget(3000), rng=np.random.default_rng(2))
    compared = min(len(evolution), len(plain.batches)) - 1  # the last may be truncated
    assert compared > first_polish  # batches after a polish are compared too
    for ours, theirs in zip(evolution[:compared], plain.batches, strict=False):
        np.testing.assert_array_equal(ours, theirs)
    assert result.fun < 1e-12 and result.nfev == 3000


@pytest.mark.parametrize("config", [{"global_fraction": 1.0}, {"step": 0.05}])
def test_configurations_keep_the_budget(config: dict) -> None:
    result, recorder = run(wall_objective, BOX, 257, **config)
    assert result.nfev == recorder.nfev == 257


@pytest.mark.slow
@pytest.mark.parametrize("structure", [1, 3])
@pytest.mark.parametrize(("budget", "tolerance"), [(300, 1e-3), (1000, 1e-4)])
def test_all_twelve_drive_runs_reach_the_target(
    structure: int, budget: int, tolerance: float
) -> None:
    """The issue's target: 12 seeded runs within 0.1 % at 300 and 0.01 % at 1000 evaluations."""
    problem = Problem(structure=structure)
    finals = [
        minimize(
            "auto",
            problem.batch_objective,
            problem.bounds_array,
            budget=Budget(budget),
            rng=np.random.default_rng(seed),
        ).fun
        for seed in np.random.SeedSequence(0).spawn(12)
    ]
    gaps = np.array(finals) / BEST_KNOWN[structure] - 1.0
    assert gaps.max() <= tolerance, gaps
