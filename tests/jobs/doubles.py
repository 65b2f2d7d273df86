"""Test doubles for the jobs tests: a problem describer and a tiny seeded executor.

``fake_execute_run`` stands in for :func:`drivetune.jobs.runner.execute_run` where a test is about
the queue, not the physics: a seeded random search on a shifted sphere, calling the callback once
per iteration exactly like the optimisers do, with an optional sleep per iteration
(``optimizer.config.sleep``) so process tests can kill a worker mid-run, and an option to ignore
the callback's request to stop (``optimizer.config.ignore_stop``), as a worker frozen in the
middle of its computation would, and a sleep after the last iteration with no callback
(``optimizer.config.final_sleep``), as the final evaluation of the best gains computes.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from drivetune.jobs.errors import RunStopped
from drivetune.jobs.outcome import RunMetrics, RunOutcome
from drivetune.jobs.problems import ProblemInfo
from drivetune.jobs.seeds import run_rng, run_seed
from drivetune.jobs.spec import StudySpec, parse_spec
from tests.helpers.outcomes import small_sweep

BOUNDS = {
    1: {"kp": [0.0, 30.0], "ki": [0.0, 300.0], "k1": [-0.5, 0.5], "k4": [-0.05, 0.05]},
    2: {"kp": [0.0, 30.0], "ki": [0.0, 300.0], "k1": [-0.5, 0.5], "k7": [-0.01, 0.01]},
    3: {
        "kp": [0.0, 30.0],
        "ki": [0.0, 300.0],
        "k1": [-0.5, 0.5],
        "k7": [-0.01, 0.01],
        "td": [0.001, 0.203],
    },
}


def fake_describe(problem: Mapping[str, Any]) -> ProblemInfo:
    """Describe a problem without the engine (hash = structure)."""
    structure = int(problem["structure"])
    return ProblemInfo(
        problem=dict(problem),
        problem_hash=f"fake-{structure}",
        structure=structure,
        gain_bounds=BOUNDS[structure],
    )


class FakeProgress:
    """Mimics ``drivetune.optimizers.Progress``."""

    def __init__(self, iteration: int, nfev: int, best_x: np.ndarray, best_f: float) -> None:
        self.iteration = iteration
        self.nfev = nfev
        self.best_x = best_x
        self.best_f = best_f


def fake_execute_run(
    spec: StudySpec | Mapping[str, Any],
    run_index: int,
    callback: Callable[[Any], bool | None] | None = None,
) -> RunOutcome:
    """Seeded random search on a shifted sphere; same contract as ``execute_run``."""
    spec = parse_spec(spec)
    bounds = BOUNDS[spec.structure]
    names = tuple(bounds)
    box = np.array([bounds[n] for n in names])
    rng = run_rng(spec.seed, spec.runs, run_index)
    config = spec.optimizer.config
    population = int(config.get("population", 10))
    sleep = float(config.get("sleep", 0.0))
    if config.get("fail"):
        raise ValueError("optimizer.config.fail: asked to fail")
    centre = box.mean(axis=1) + 0.1 * (box[:, 1] - box[:, 0])
    best_x, best_f, nfev, iteration = box[:, 0].copy(), np.inf, 0, 0
    history: list[tuple[int, int, float]] = []
    while nfev + population <= spec.budget.max_evals:
        X = rng.uniform(box[:, 0], box[:, 1], size=(population, len(names)))
        f = (((X - centre) / (box[:, 1] - box[:, 0])) ** 2).sum(axis=1)
        nfev += population
        iteration += 1
        if f.min() < best_f:
            best_f, best_x = float(f.min()), X[int(f.argmin())].copy()
        history.append((iteration, nfev, best_f))
        if sleep:
            time.sleep(sleep)
        stop = callback is not None and callback(FakeProgress(iteration, nfev, best_x, best_f))
        if stop and not config.get("ignore_stop"):
            raise RunStopped(f"run {run_index} stopped by its callback at iteration {iteration}")
    time.sleep(float(config.get("final_sleep", 0.0)))
    return RunOutcome(
        index=run_index,
        seed=run_seed(spec.seed, spec.runs, run_index),
        gains={n: float(v) for n, v in zip(names, best_x, strict=True)},
        J=best_f,
        nfev=nfev,
        nit=iteration,
        history=tuple(history),
        stable=True,
        metrics=RunMetrics(by_inertia={"fake": {"rmse": best_f}}),
        stability=small_sweep(),
        message="budget exhausted",
        config={"population": population},
    )
