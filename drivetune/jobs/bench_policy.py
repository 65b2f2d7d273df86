"""A bench study's policy: a pure function from the study's state to what to do next.

The first real policy (issue 20):

1. **Tune the model.** At creation, :func:`initial_state` tunes the study's problem with ``auto``
   at :data:`MODEL_BUDGET` evaluations by default (``DRIVETUNE_BENCH_MODEL_BUDGET``), seeded from
   the study's seed, and keeps the optimum.
2. **Verify.** The model's optimum is the first trial (``verification``), if the safety gate lets
   it through; if the gate refuses it, the study ends: there is nothing safe to start from.
3. **Refine.** A small-step CMA-ES (the ``cmaes`` package's ask/tell, in the problem's box
   normalised to ``[0, 1]^d``, step :data:`REFINE_SIGMA`, population :data:`REFINE_POPULATION`)
   starts at the verified gains and is told the *measured* J of its candidates (``tuning``
   trials). Every candidate passes the gate first; a refused one is stored with its reason and
   told :data:`AVOID` without using an experiment, as is a trial whose measured peaks violated
   the limits (``unsafe``) or that was abandoned, so the search moves away from them.
4. **Stop** when ``max_experiments`` trials have been sent and all have ended, when the gate has
   refused :data:`MAX_REFUSALS` candidates, or when CMA-ES converges.
5. **Recommend** the gains with the best measured J among the safe measured trials.

:func:`decide` replays the whole search from the stored trials on every call (CMA-ES's own
generator is seeded from the study's seed), so the same trials give the same decision, on any
API process, after any restart: the state lives in the database, not in a process. A trial
whose result is outstanding blocks only the telling of its generation; the next candidates of
that generation can still be offered to another bench client.

The seam for identification and the twin (issue 20, items 2-4; after the engine gains the
bench's imperfections): ``decide`` takes the :class:`~drivetune.jobs.bench_twin.Twin` that
predicts and gates. Today it is the model (:class:`~drivetune.jobs.bench_twin.ModelTwin`); the
identified twin, fitted from ``identification`` trials that a future policy places before the
verification, replaces it there and in the shaft-torque estimate, and the refinement then starts
from the optimum tuned on that twin.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from drivetune.engine.problem import Problem
from drivetune.jobs.bench_twin import Limits, Prediction, Twin, gate
from drivetune.jobs.models import TERMINAL_TRIAL_STATUSES, TrialKind, TrialStatus
from drivetune.optimizers import Budget, minimize

MODEL_BUDGET = 3_000
"""Evaluations of the model's ``auto`` tuning at creation, by default
(``DRIVETUNE_BENCH_MODEL_BUDGET``)."""
REFINE_SIGMA = 0.02
"""Initial step of the refinement, as a fraction of each gain's box width."""
REFINE_POPULATION = 4
"""Candidates per refinement generation (CMA-ES's default is 8 for four gains: too many for a
budget of about a dozen experiments)."""
MAX_REFUSALS = 50
"""Refused candidates after which a study stops: the gate keeps the search out of its region."""
AVOID = 1e3
"""The value told to CMA-ES for a refused, unsafe or abandoned candidate (worse than any J)."""


@dataclass(frozen=True)
class TrialState:
    """What the policy knows of one stored trial, in the order the trials were created."""

    kind: str
    status: str
    gains: Mapping[str, float]
    J: float | None = None


@dataclass(frozen=True)
class StudyState:
    """A bench study as the policy sees it."""

    problem: Problem
    experiment: Mapping[str, Any]
    limits: Limits
    max_experiments: int
    seed: int
    model_optimum: Mapping[str, float]
    trials: Sequence[TrialState] = ()


@dataclass(frozen=True)
class Proposal:
    """A new trial: offered when ``refusal`` is None, else stored as refused by the gate."""

    kind: str
    gains: dict[str, float]
    predicted: Prediction
    refusal: str | None


@dataclass(frozen=True)
class Decision:
    """What to do next: trials to add (refused ones first, at most one to offer, last), or
    none; whether the study is done and why; the recommendation so far."""

    proposals: tuple[Proposal, ...] = ()
    done: bool = False
    reason: str = ""
    recommendation: dict[str, Any] | None = field(default=None)


def _seeds(seed: int) -> tuple[np.random.Generator, int]:
    """The model tuning's generator and the refinement's CMA-ES seed, both from ``seed``."""
    tune, refine = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(tune), int(refine.generate_state(1)[0])


def initial_state(problem: Problem, seed: int, budget: int = MODEL_BUDGET) -> dict[str, Any]:
    """Tune the model with ``auto`` for ``budget`` evaluations: what a study keeps from its
    creation on."""
    rng, _ = _seeds(seed)
    result = minimize(
        "auto",
        problem.batch_objective,
        np.asarray(problem.bounds_array, dtype=np.float64),
        budget=Budget(budget),
        rng=rng,
    )
    gains = {name: float(v) for name, v in zip(problem.gain_names, result.x, strict=True)}
    return {"model_optimum": gains, "model_J": float(result.fun), "model_nfev": result.nfev}


def recommendation(trials: Sequence[TrialState]) -> dict[str, Any] | None:
    """The safe measured trial of lowest J (the earliest on a tie), by position."""
    best: tuple[float, int] | None = None
    for position, trial in enumerate(trials):
        if trial.status == TrialStatus.MEASURED and trial.J is not None:
            if best is None or trial.J < best[0]:
                best = (trial.J, position)
    if best is None:
        return None
    return {"position": best[1], "gains": dict(trials[best[1]].gains), "J": best[0]}


def _told(trial: TrialState) -> float | None:
    """The value a finished trial tells CMA-ES; None while its result is outstanding."""
    if trial.status == TrialStatus.MEASURED:
        return trial.J
    if trial.status in TERMINAL_TRIAL_STATUSES:
        return AVOID
    return None


def _propose(state: StudyState, twin: Twin, kind: str, gains: dict[str, float]) -> Proposal:
    predicted = twin.predict(gains, state.experiment)
    return Proposal(kind, gains, predicted, gate(predicted, state.limits))


def decide(state: StudyState, twin: Twin) -> Decision:
    """The next step of the study (module docstring), from its state alone."""
    trials = list(state.trials)
    best = recommendation(trials)
    sent = sum(1 for t in trials if t.status != TrialStatus.REFUSED)
    refused = len(trials) - sent
    outstanding = [i for i, t in enumerate(trials) if t.status not in TERMINAL_TRIAL_STATUSES]

    def waiting(why: str, proposals: Sequence[Proposal] = ()) -> Decision:
        """Done with ``why`` once every sent trial has ended; until then, waiting."""
        if outstanding:
            numbers = ", ".join(str(i + 1) for i in outstanding)
            return Decision(
                tuple(proposals),
                reason=f"{why}; waiting for trial(s) {numbers}",
                recommendation=best,
            )
        return Decision(tuple(proposals), done=True, reason=why, recommendation=best)

    if not trials:
        proposal = _propose(state, twin, TrialKind.VERIFICATION, dict(state.model_optimum))
        if proposal.refusal is not None:
            reason = (
                f"the gate refused the model's optimum ({proposal.refusal}): nothing safe to send"
            )
            return Decision((proposal,), done=True, reason=reason)
        return Decision((proposal,), reason="verifying the model's optimum")
    verification = trials[0]
    if verification.status == TrialStatus.REFUSED:
        return Decision(done=True, reason="the gate refused the model's optimum")
    if verification.status not in TERMINAL_TRIAL_STATUSES:
        return waiting("verifying the model's optimum")
    if verification.status != TrialStatus.MEASURED:
        return Decision(
            done=True,
            reason=f"the verification trial is {verification.status}: no safe measured point",
            recommendation=best,
        )
    return _refine(state, twin, trials, best, sent, refused, waiting)


def _refine(
    state: StudyState,
    twin: Twin,
    trials: list[TrialState],
    best: dict[str, Any] | None,
    sent: int,
    refused: int,
    waiting: Callable[..., Decision],
) -> Decision:
    """Replay the refinement's CMA-ES over the stored trials; propose its next candidates."""
    from cmaes import CMA  # loads scipy: on first use

    problem = state.problem
    box = np.asarray(problem.bounds_array, dtype=np.float64)
    low, width = box[:, 0], box[:, 1] - box[:, 0]
    start = np.array([trials[0].gains[name] for name in problem.gain_names])
    _, cma_seed = _seeds(state.seed)
    strategy = CMA(
        mean=np.clip((start - low) / width, 0.0, 1.0),
        sigma=REFINE_SIGMA,
        bounds=np.tile([0.0, 1.0], (len(low), 1)),
        seed=cma_seed % 2**32,
        population_size=REFINE_POPULATION,
    )
    history = trials[1:]
    position = 0
    proposals: list[Proposal] = []
    while True:
        generation = [strategy.ask() for _ in range(REFINE_POPULATION)]
        values: list[float | None] = []
        for u in generation:
            if position < len(history):
                values.append(_told(history[position]))
                position += 1
                continue
            if sent >= state.max_experiments:
                return waiting(f"{sent} of {state.max_experiments} experiments sent", proposals)
            if refused >= MAX_REFUSALS:
                return waiting(f"the gate refused {refused} candidates", proposals)
            x = low + np.clip(u, 0.0, 1.0) * width
            gains = {name: float(v) for name, v in zip(problem.gain_names, x, strict=True)}
            proposal = _propose(state, twin, TrialKind.TUNING, gains)
            proposals.append(proposal)
            if proposal.refusal is None:
                return Decision(
                    tuple(proposals), reason="refining on the bench", recommendation=best
                )
            refused += 1
            values.append(AVOID)
            position += 1
        told = [v for v in values if v is not None]
        if len(told) < len(values):
            return Decision(
                tuple(proposals),
                reason="waiting for the results of this generation's trials",
                recommendation=best,
            )
        strategy.tell(list(zip(generation, told, strict=True)))
        if strategy.should_stop():
            return waiting("the refinement converged")
