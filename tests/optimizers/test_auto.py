"""The recommended tuner: its phases, the polish's gradient batches, and the drive targets."""

from __future__ import annotations

import numpy as np
import pytest

from drivetune.engine import Problem
from drivetune.optimizers import Budget, Constrained, WithLimits, minimize

from .helpers import BOX, Recorder, wall_objective

BEST_KNOWN = {1: 0.3489091605, 3: 0.3480768886}
"""Lowest J of the long reference runs of ``bench/auto_tuner.py`` (bench/results/)."""

SMALL = 75
"""A small budget for ``BOX`` (three variables): 25 evaluations per variable."""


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


LIMIT = 5.0
"""An active limit on the wall objective: ``x0 <= 5`` (its minimum, unconstrained, is at 7)."""


def _limited_wall(X: np.ndarray) -> Constrained:
    return Constrained(wall_objective(X), np.maximum(X[:, 0] - LIMIT, 0.0), 10.0)


def test_a_first_phase_ending_astride_a_limit_leaves_auto_plain_cmaes() -> None:
    """The ranking jumps at the feasibility boundary, where an active limit's optimum lies:
    when the strategy's last generation before the polish straddles it, no polish runs and
    every batch is plain CMA-ES's."""
    budget = 624  # its first phase ends on a generation with an infeasible candidate (asserted)
    result, auto = run(_limited_wall, BOX, budget)
    plain = Recorder(_limited_wall, BOX)
    expected = minimize("cmaes", plain, BOX, budget=Budget(budget), rng=np.random.default_rng(2))
    first_phase = np.cumsum([b.shape[0] for b in plain.batches]) <= int(0.3 * budget)
    last = plain.batches[int(first_phase.sum()) - 1]
    assert (last[:, 0] > LIMIT).any() and (last[:, 0] <= LIMIT).any()
    assert len(auto.batches) == len(plain.batches)
    for ours, theirs in zip(auto.batches, plain.batches, strict=True):
        np.testing.assert_array_equal(ours, theirs)
    assert result.fun == expected.fun and result.feasible


def _inactive(X: np.ndarray) -> Constrained:
    """A limit no candidate of ``BOX`` reaches (``x0 <= 100``)."""
    return Constrained(wall_objective(X), np.maximum(X[:, 0] - 100.0, 0.0), 10.0)


def _ranked(objective):  # the same values as a plain objective: auto sees no limits
    def ranked(X: np.ndarray) -> np.ndarray:
        return np.asarray(objective(X).ranking())

    return ranked


def _same_batches(ours: Recorder, theirs: Recorder) -> None:
    assert len(ours.batches) == len(theirs.batches)
    for a, b in zip(ours.batches, theirs.batches, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_limit_away_from_the_optimum_leaves_every_batch_as_without_it() -> None:
    _, limited = run(_inactive, BOX, 600)
    _, free = run(wall_objective, BOX, 600)
    _same_batches(limited, free)


def test_a_polish_that_reaches_a_limit_is_not_run_again() -> None:
    """A limit CMA-ES's first phase does not reach (a sliver at the optimum's wall): the first
    polish runs, scores an infeasible point near the wall, and no polish request follows."""
    sliver = BOX[0, 1] - 1e-3 * (BOX[0, 1] - BOX[0, 0])

    def at_the_wall(X: np.ndarray) -> Constrained:
        return Constrained(wall_objective(X), np.maximum(X[:, 0] - sliver, 0.0), 10.0)

    result, limited = run(at_the_wall, BOX, 600)
    batches = limited.batches
    width = BOX[:, 1] - BOX[:, 0]
    polish = [i for i, b in enumerate(batches) if _is_difference_batch(b, width)]
    assert polish, "the first polish ran"
    assert (batches[polish[0] - 1][:, 0] <= sliver).all()  # the generation before: feasible
    reached = next(i for i in range(polish[0], len(batches)) if (batches[i][:, 0] > sliver).any())
    assert all(i <= reached for i in polish)  # no polish request after the one at the limit
    assert result.feasible and result.nfev == 600


def test_declared_limits_make_auto_plain_cmaes_at_small_budgets() -> None:
    """Declared (``WithLimits``), even a limit no candidate reaches: no TPE start, no polish."""
    auto = Recorder(_inactive, BOX)
    minimize("auto", WithLimits(auto), BOX, budget=Budget(SMALL), rng=np.random.default_rng(2))
    plain = Recorder(_inactive, BOX)
    minimize("cmaes", plain, BOX, budget=Budget(SMALL), rng=np.random.default_rng(2))
    _same_batches(auto, plain)


def test_limits_seen_only_in_the_scores_leave_the_small_budget_mode_as_planned() -> None:
    """Undeclared, limits show in the first batch, after the small-budget mode has started: it
    runs batch for batch as on the same values without limits, its polish going on through
    infeasible points."""
    _, limited = run(_limited_wall, BOX, SMALL)
    _, plain = run(_ranked(_limited_wall), BOX, SMALL)
    start = _polish_start(plain.batches)
    assert any((b[:, 0] > LIMIT).any() for b in plain.batches[start:])  # it reaches the limit
    _same_batches(limited, plain)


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
    assert recorder.batches[first_polish + 1].shape == (2, 2)  # the smoothness check's points
    polishing[first_polish + 1] = True
    assert polishing.index(False, first_polish) < len(polishing) - 1  # the strategy resumes
    evolution = [b for b, p in zip(recorder.batches, polishing, strict=True) if not p]
    plain = Recorder(bowl, box)
    minimize("cmaes", plain, box, budget=Budget(3000), rng=np.random.default_rng(2))
    compared = min(len(evolution), len(plain.batches)) - 1  # the last may be truncated
    assert compared > first_polish  # batches after a polish are compared too
    for ours, theirs in zip(evolution[:compared], plain.batches, strict=False):
        np.testing.assert_array_equal(ours, theirs)
    assert result.fun < 1e-12 and result.nfev == 3000


def _rugged(X: np.ndarray) -> np.ndarray:
    """A bowl with a fine ripple: forward differences of the polish's step see only the ripple."""
    width = BOX[:, 1] - BOX[:, 0]
    centre = BOX.mean(axis=1) + 0.1 * width
    bowl = np.sum(((X - centre) / width) ** 2, axis=1)
    return bowl + 1e-4 * np.sum(np.sin(3e4 * X), axis=1)


def _polish_episodes(batches: list[np.ndarray]) -> list[int]:
    """Index of the first request of every polish (a run of difference batches)."""
    width = BOX[:, 1] - BOX[:, 0]
    flags = [_is_difference_batch(b, width) for b in batches]
    return [i for i, f in enumerate(flags) if f and (i == 0 or not flags[i - 1])]


def test_a_polish_that_loses_pace_to_the_strategy_is_not_run_again() -> None:
    """On a rugged landscape every polish stalls; once one has lowered J more slowly per
    evaluation than the strategy's stretch before it, the rest of the budget is the strategy's."""
    result, paced = run(_rugged, BOX, 1500, seed=0, smoothness_step=0.0)
    _, unpaced = run(_rugged, BOX, 1500, seed=0, polish_pace=0.0, smoothness_step=0.0)
    episodes = _polish_episodes(paced.batches)
    assert len(episodes) == 2  # the first polish, and the one that lost pace
    assert len(_polish_episodes(unpaced.batches)) >= 5  # without the rule: after every stretch
    width = BOX[:, 1] - BOX[:, 0]
    last_polish_end = next(
        i
        for i in range(episodes[-1], len(paced.batches))
        if not _is_difference_batch(paced.batches[i], width)
    )
    assert len(paced.batches) - last_polish_end > 20  # generations of the strategy to the end
    assert result.nfev == paced.nfev == 1500


def test_the_smoothness_check_ends_all_polishing_where_differences_see_only_a_ripple() -> None:
    """The first polish's first request, then two points down its gradient (the check): the
    ripple's slopes do not fit, so no polish runs again and the strategy keeps the budget."""
    result, recorder = run(_rugged, BOX, 1500, seed=0)
    width = BOX[:, 1] - BOX[:, 0]
    episodes = _polish_episodes(recorder.batches)
    assert len(episodes) == 1
    first = episodes[0]
    assert not _is_difference_batch(recorder.batches[first + 1], width)
    check = (recorder.batches[first + 1] - recorder.batches[first][0]) / width
    assert check.shape == (2, 3)
    np.testing.assert_allclose(np.linalg.norm(check, axis=1), [1e-4, 2e-4], rtol=1e-6)
    np.testing.assert_allclose(check[1], 2.0 * check[0], rtol=1e-9)  # one direction
    assert len(recorder.batches) - (first + 2) > 100  # the strategy's generations to the end
    assert result.nfev == 1500


@pytest.mark.parametrize("encoder_pulses", [0, 36000])
def test_the_smoothness_check_finds_a_quantised_speed_measurement(encoder_pulses: int) -> None:
    """Structure 3 with a 36,000-pulse encoder: the polish's forward differences see the
    quantisation steps, and the check hands the budget to the strategy after one request;
    without the encoder the same run polishes."""
    scenario = {"rated_speed": 157.0, "delay_samples": 1}
    if encoder_pulses:
        scenario["encoder_pulses"] = encoder_pulses
    problem = Problem.from_dict({"structure": 3, "scenario": scenario})
    box = problem.bounds_array
    _, recorder = run(problem.batch_objective, box, 300)
    width = box[:, 1] - box[:, 0]
    requests = sum(_is_difference_batch(b, width) for b in recorder.batches)
    assert requests == 1 if encoder_pulses else requests >= 5


def test_a_difference_step_too_close_to_the_checks_is_refused_naming_it() -> None:
    from drivetune.optimizers import OptimizerError

    with pytest.raises(OptimizerError, match="step") as refused:
        run(wall_objective, BOX, 300, step=2e-5)  # smoothness_step 1e-4: at most 1e-5
    assert refused.value.field == "step"
    result, _ = run(wall_objective, BOX, 300, step=2e-5, smoothness_step=0.0)  # check off
    assert result.nfev == 300


@pytest.mark.parametrize("config", [{"global_fraction": 1.0}, {"step": 0.05, "smoothness_step": 0}])
@pytest.mark.parametrize("budget", [257, SMALL - 2])
def test_configurations_keep_the_budget(config: dict, budget: int) -> None:
    result, recorder = run(wall_objective, BOX, budget, **config)
    assert result.nfev == recorder.nfev == budget


def _cliff(X: np.ndarray) -> np.ndarray:
    """The wall objective with a stability-like cliff just inside the upper wall of ``x0``."""
    return wall_objective(X) + 1000.0 * (X[:, 0] > 6.9)


def _polish_start(batches: list[np.ndarray]) -> int:
    """Index of the small-budget polish's first request: the start and its differences."""
    width = BOX[:, 1] - BOX[:, 0]
    return next(i for i, b in enumerate(batches) if _is_difference_batch(b, width))


def _tpe_points(batches: list[np.ndarray]) -> np.ndarray:
    """The small-budget mode's first phase as Optuna's TPE sampler asks it, scored by
    ``wall_objective``: its startup points together (one population, 8), then one at a time,
    as many as ``batches`` holds; normalised to the box."""
    import optuna

    seed = int(np.random.default_rng(2).integers(2**32))  # the run's first draw
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(n_startup_trials=8, seed=seed))
    points = []
    for batch in batches:
        trials = [study.ask() for _ in range(batch.shape[0])]
        units = [[t.suggest_float(f"u{j}", 0.0, 1.0) for j in range(BOX.shape[0])] for t in trials]
        points += units
        for trial, value in zip(trials, wall_objective(batch), strict=True):
            study.tell(trial, float(value))
    return np.array(points)


def test_small_budgets_start_with_half_the_budget_of_optunas_tpe_sampler() -> None:
    """The first phase: the points a user's own TPE study with the run's seed asks."""
    _, auto = run(wall_objective, BOX, SMALL)
    first = _polish_start(auto.batches)
    tpe = auto.batches[:first]
    assert sum(b.shape[0] for b in tpe) == int(0.5 * SMALL)  # small_global_fraction
    assert [b.shape[0] for b in tpe] == [8] + [1] * (len(tpe) - 1)
    width = BOX[:, 1] - BOX[:, 0]
    np.testing.assert_allclose(
        np.concatenate(tpe), BOX[:, 0] + width * _tpe_points(tpe), rtol=1e-15
    )
    _, larger = run(wall_objective, BOX, SMALL + 1)  # 26 per variable: the ordinary phases
    assert all(b.shape[0] != 1 for b in larger.batches)


def test_the_small_budget_polish_scores_a_trial_alone_and_skips_rejected_gradients() -> None:
    result, recorder = run(_cliff, BOX, SMALL)
    width = BOX[:, 1] - BOX[:, 0]
    batches = recorder.batches
    start = _polish_start(batches)
    gradients, rejected = 1, 0  # the start's gradient, computed with its value (one batch)
    for i in range(start, len(batches) - 1):
        point, following = batches[i], batches[i + 1]
        if point.shape[0] != 1:
            continue
        if following.shape[0] == BOX.shape[0]:  # the forward differences of that point
            moves = (following - point[0]) / width
            np.testing.assert_allclose(np.abs(np.diag(moves)), 1e-6, rtol=1e-6)
            assert not (moves - np.diag(np.diag(moves))).any()
            gradients += 1
        elif following.shape[0] == 1:  # a trial worse than the best: one evaluation, no gradient
            assert _cliff(point)[0] > result.fun
            rejected += 1
    assert gradients >= 2 and rejected >= 1
    assert result.nfev == recorder.nfev == SMALL


def test_the_small_budget_polish_computes_its_first_gradient_whatever_the_rounding() -> None:
    """The polish's start is the best point, not a trial: its gradient is always computed.

    The round trip into the polish's scaled coordinates and back moves the start by an ulp or
    so, and where J is steep (noise on the measured speed, squared errors) its value there can
    come out above the best one (seen on the suite's ``s2-squared-noise`` at 100 evaluations).
    Taken for a rejected trial, the start used to get a zero gradient, so L-BFGS-B stopped at
    once, "converged", after one evaluation: the first polish was lost. Here a start scored
    alone comes out a little above its value in the strategy's batch.
    """

    def rounding(X: np.ndarray) -> np.ndarray:
        return wall_objective(X) * (1.0 + 1e-12 * (X.shape[0] == 1))  # bits, at this scale

    _, recorder = run(rounding, BOX, SMALL)
    batches = recorder.batches
    spent = np.cumsum([0] + [b.shape[0] for b in batches])
    first = int(np.flatnonzero(spent == SMALL // 2)[0])  # the batch after the TPE phase
    assert _is_difference_batch(batches[first], BOX[:, 1] - BOX[:, 0])
    assert sum(b.shape[0] == 1 for b in batches[first:]) >= 2  # then the trials, alone


def test_the_small_budget_polish_steps_at_the_scale_of_the_tpe_phases_best_points() -> None:
    """L-BFGS-B works in coordinates scaled by the spread of the TPE phase's 10 best points:
    its first step (from a box-bounded start, the Cauchy point: minus the gradient in its
    coordinates) is the normalised gradient times the spread squared, per coordinate."""
    width = BOX[:, 1] - BOX[:, 0]
    centre = BOX[:, 0] + np.array([0.3, 0.6, 0.7]) * width

    def bowl(X: np.ndarray) -> np.ndarray:
        return np.sum(((X - centre) / width) ** 2, axis=1)

    _, recorder = run(bowl, BOX, SMALL)
    batches = recorder.batches
    start = _polish_start(batches)
    tpe = np.concatenate(batches[:start])
    best = np.argsort(bowl(tpe), kind="stable")[:10]  # small_spread_points
    spread = ((tpe[best] - BOX[:, 0]) / width).std(axis=0)
    origin = (batches[start][0] - BOX[:, 0]) / width
    differences = (batches[start][1:] - batches[start][0]) / width
    gradient = (bowl(batches[start][1:]) - bowl(batches[start][:1])) / np.diag(differences)
    assert batches[start + 1].shape[0] == 1  # the trial, alone: no smoothness check here
    trial = (batches[start + 1][0] - BOX[:, 0]) / width
    np.testing.assert_allclose(trial - origin, -(spread**2) * gradient, rtol=1e-4)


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


def _unit_score(objective):
    """``objective`` on normalised points of ``BOX`` (the check's ``score``)."""
    width = BOX[:, 1] - BOX[:, 0]
    return lambda points: objective(BOX[:, 0] + points * width)


def _forward_differences(score, u: np.ndarray, step: float = 1e-6):
    values = score(np.vstack([u, u + step * np.eye(u.size)]))
    return float(values[0]), (values[1:] - values[0]) / step


@pytest.mark.parametrize("at", [0.3, 0.5 + 1e-5])  # a slope, and next to the bowl's minimum
def test_the_smoothness_mismatch_is_small_on_a_smooth_bowl_even_near_its_minimum(at) -> None:
    from drivetune.optimizers.auto import smoothness_mismatch

    score = _unit_score(lambda X: np.sum(((X - BOX.mean(axis=1)) / 7.0) ** 2, axis=1))
    u = np.full(3, at)
    value, gradient = _forward_differences(score, u)
    assert smoothness_mismatch(score, u, value, gradient, 1e-4) < 0.05


def test_the_smoothness_mismatch_is_about_one_on_a_staircase() -> None:
    """Quantised J whose next step lies within the forward differences' reach: they see the
    step (slopes a thousand times the ramp's), the secants over a hundred times that reach see
    the ramp, so ``predicted`` dominates the mismatch."""
    from drivetune.optimizers.auto import smoothness_mismatch

    width = BOX[:, 1] - BOX[:, 0]
    u = np.full(3, 0.3)
    edge = np.sum(BOX[:, 0] + u * width) + 0.5e-6 * width.min()  # the next step of J

    def staircase(X: np.ndarray) -> np.ndarray:
        return np.floor((np.sum(X, axis=1) - edge) * 1e3) / 1e3

    score = _unit_score(staircase)
    value, gradient = _forward_differences(score, u)
    assert np.all(gradient > 100.0 * width)  # the ramp's slope is the width
    assert smoothness_mismatch(score, u, value, gradient, 1e-4) > 0.9


def test_the_smoothness_mismatch_of_no_change_and_of_a_corner() -> None:
    from drivetune.optimizers.auto import smoothness_mismatch

    def never(points: np.ndarray) -> np.ndarray:
        raise AssertionError("no evaluation expected")

    u = np.ones(3)
    assert smoothness_mismatch(never, u, 1.0, np.zeros(3), 1e-4) == np.inf  # a plateau
    corner = smoothness_mismatch(never, u, 1.0, -np.ones(3), 1e-4)  # descent leaves the box
    assert corner == 0.0
