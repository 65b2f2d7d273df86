"""A bench study's policy: a pure function from the study's state to what to do next.

The policy of issue 20:

1. **Tune the model.** At creation, :func:`initial_state` tunes the study's problem with ``auto``
   at :data:`MODEL_BUDGET` evaluations by default (``DRIVETUNE_BENCH_MODEL_BUDGET``), seeded from
   the study's seed, and keeps the optimum — tuned again under the gate's limits
   (:func:`gated_objective`) when the gate would refuse it on the identification experiment.
2. **Identify.** The first trial (``identification``) runs the model's optimum, if the safety
   gate on the model lets it through, on the study's experiment with a pseudo-random binary
   sequence on the step (:func:`identification_experiment`, spelled out sample by sample); if
   the gate refuses it, the study ends: there is nothing safe to start from. From its traces the
   caller fits the twin — every effect the engine models — and tunes it with ``auto`` under the
   limits (:func:`drivetune.jobs.bench_calibration.calibrate`, asked for by
   :func:`needs_calibration`, stored with the study as ``calibration``); from then on the twin
   that predicts and gates is the identified one
   (:class:`~drivetune.jobs.bench_twin.IdentifiedTwin`: worst case over the ±2σ corners).
3. **Verify.** The twin's optimum is the second trial (``verification``), on the study's step.
4. **Refine** — unless the verification's measured J agrees with its prediction within
   :data:`AGREEMENT` (the first stop rule: the twin is right where it matters). The prediction
   is like for like with the measurement: the twin's expected J of *recorded* traces, whose
   speeds carry the identified measurement noise
   (:func:`drivetune.engine.metrics.expected_measured_bench_objective`), not J of its
   noise-free states, which sat 1–3 % below every measurement and never agreed. A small-step CMA-ES
   (the ``cmaes`` package's ask/tell, in the problem's box normalised to ``[0, 1]^d``, step
   :data:`REFINE_SIGMA`, population :data:`REFINE_POPULATION`) starts at the better measured of
   the verification (or, if the gate refused it, the model's optimum) and is told the
   *measured* J of its candidates (``tuning`` trials). Every candidate passes the gate first; a
   refused one is stored with its reason and told :data:`AVOID` without using an experiment, as
   is a trial whose measured peaks violated the limits (``unsafe``) or that was abandoned, so
   the search moves away from them.
5. **Stop** when the twin agrees (4); when a whole refinement generation
   (:data:`REFINE_POPULATION` candidates) lowered the best measured J by less than
   :data:`IMPROVEMENT` of it (the second stop rule: refinement stopped paying — a gain below
   the measurement's own scatter is not worth another generation of experiments); when
   ``max_experiments`` trials have been sent and all have ended; when the gate has refused
   :data:`MAX_REFUSALS` candidates; or when CMA-ES converges.
6. **Recommend** the gains with the best measured J among the safe measured trials of the
   study's experiment (the identification's J is of another reference and does not compete).

:func:`decide` replays the whole search from the stored trials on every call (CMA-ES's own
generator is seeded from the study's seed), so the same trials give the same decision, on any
API process, after any restart: the state lives in the database, not in a process. A trial
whose result is outstanding blocks only the telling of its generation; the next candidates of
that generation can still be offered to another bench client.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from drivetune.engine.parameters import sample_count
from drivetune.engine.problem import Problem
from drivetune.identify import step_with_prbs
from drivetune.jobs.bench_twin import Limits, ModelTwin, Prediction, Twin, gate
from drivetune.jobs.chunks import ranking_offset
from drivetune.jobs.models import TERMINAL_TRIAL_STATUSES, TrialKind, TrialStatus
from drivetune.optimizers import Budget, Constrained, WithLimits, minimize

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
AGREEMENT = 0.002
"""The stop rule: a verified twin optimum whose measured J is within this fraction of its
predicted J ends the study (the twin is right where it matters); otherwise the refinement
runs until ``max_experiments``."""
IMPROVEMENT = 0.001
"""The second stop rule: a refinement generation that lowers the best measured J by less than
this fraction of it ends the study (refinement stopped paying)."""
AVOID = 1e3
"""The value told to CMA-ES for a refused, unsafe or abandoned candidate (worse than any J)."""
PRBS_AMPLITUDE = 0.05
"""The identification's binary sequence, as a fraction of the step."""
PRBS_BIT_TIME = 0.01
"""How long each bit of the identification's sequence is held (s)."""


@dataclass(frozen=True)
class TrialState:
    """What the policy knows of one stored trial, in the order the trials were created."""

    kind: str
    status: str
    gains: Mapping[str, float]
    J: float | None = None
    predicted_J: float | None = None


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
    calibration: Mapping[str, Any] | None = None


@dataclass(frozen=True)
class Proposal:
    """A new trial: offered when ``refusal`` is None, else stored as refused by the gate.

    ``experiment`` is the trial's own (the identification's excitation); None: the study's.
    """

    kind: str
    gains: dict[str, float]
    predicted: Prediction
    refusal: str | None
    experiment: Mapping[str, Any] | None = None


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


def initial_state(
    problem: Problem,
    seed: int,
    budget: int = MODEL_BUDGET,
    *,
    experiment: Mapping[str, Any] | None = None,
    limits: Limits | None = None,
) -> dict[str, Any]:
    """Tune the model with ``auto`` for ``budget`` evaluations: what a study keeps from its
    creation on (the twin's tuning after the identification uses the same ``budget``).

    With the study's ``experiment`` and ``limits``: when the gate would refuse the optimum on
    the identification experiment, the model is tuned again (``budget`` more evaluations, its own
    generator from ``seed``) under the gate's limits on that experiment
    (:func:`gated_objective`), so a study whose limits the unconstrained optimum exceeds starts
    from gains it can send when that tuning finds some (when it finds none, its best gains are
    kept, and the gate refuses them as before); the first optimum and its refusal are kept as
    ``model_unconstrained``. An optimum the gate lets through is kept as it was, bit for bit.
    ``model_limited`` says which happened (absent without ``experiment`` and ``limits``).
    """
    rng, _ = _seeds(seed)
    bounds = np.asarray(problem.bounds_array, dtype=np.float64)
    result = minimize("auto", problem.batch_objective, bounds, budget=Budget(budget), rng=rng)
    state = _model_state(problem, result.x, float(result.fun), result.nfev, budget)
    if experiment is None or limits is None:
        return state
    probe = identification_experiment(experiment, seed)
    refusal = gate(ModelTwin(problem).predict(state["model_optimum"], probe), limits)
    if refusal is None:
        return {**state, "model_limited": False}
    limited = minimize(
        "auto",
        gated_objective(problem, probe, limits),
        bounds,
        budget=Budget(budget),
        rng=np.random.default_rng(np.random.SeedSequence(seed).spawn(_LIMITED_STREAM + 1)[-1]),
    )
    unconstrained = {key: state[key] for key in ("model_optimum", "model_J", "model_nfev")}
    return {
        **_model_state(problem, limited.x, float(limited.fun), result.nfev + limited.nfev, budget),
        "model_limited": True,
        "model_unconstrained": {**unconstrained, "refusal": refusal},
    }


_LIMITED_STREAM = 4
"""Index of the limited tuning's stream in ``SeedSequence(seed).spawn``: after the model's
tuning and refinement (0, 1; :func:`_seeds`), the calibration (2) and the identification's
sequence (3)."""


def _model_state(
    problem: Problem, x: np.ndarray, J: float, nfev: int, budget: int
) -> dict[str, Any]:
    gains = {name: float(v) for name, v in zip(problem.gain_names, x, strict=True)}
    return {"model_optimum": gains, "model_J": J, "model_nfev": nfev, "budget": budget}


def gated_objective(problem: Problem, experiment: Mapping[str, Any], limits: Limits) -> WithLimits:
    """The model's J under the gate's limits: ``Constrained`` scores whose violation is the
    relative excess of the model twin's predicted peaks on ``experiment`` (both inertias, as
    :func:`~drivetune.jobs.bench_twin.gate` judges them) over ``limits``; a diverging response
    counts as far beyond them."""
    twin = ModelTwin(problem)
    offset = ranking_offset(problem)

    def objective(X: np.ndarray) -> Constrained:
        violation = np.empty(len(X))
        for i, x in enumerate(X):
            gains = dict(zip(problem.gain_names, map(float, x), strict=True))
            predicted = twin.predict(gains, experiment)
            excess = max(predicted.torque_peak / limits.torque_peak - 1.0, 0.0) + max(
                predicted.shaft_torque_peak / limits.shaft_torque_peak - 1.0, 0.0
            )
            violation[i] = excess if np.isfinite(excess) and np.isfinite(predicted.J) else offset
        return Constrained(problem.batch_objective(X), violation, offset)

    return WithLimits(objective)


def identification_experiment(experiment: Mapping[str, Any], seed: int) -> dict[str, Any]:
    """The identification trial's experiment: the study's, its step reference with a
    pseudo-random binary sequence of ±:data:`PRBS_AMPLITUDE` of the step on it (bits of
    :data:`PRBS_BIT_TIME`, from the study's seed), spelled out sample by sample."""
    Ts, level = float(experiment["Ts"]), float(experiment["wref"])
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(4)[3])
    wref = step_with_prbs(
        sample_count(float(experiment["horizon"]), Ts),
        Ts,
        level=level,
        amplitude=PRBS_AMPLITUDE * abs(level),
        bit_time=max(PRBS_BIT_TIME, Ts),
        rng=rng,
    )
    return {**experiment, "wref": wref}


def recommendation(trials: Sequence[TrialState]) -> dict[str, Any] | None:
    """The safe measured trial of lowest J (the earliest on a tie), by position, among the
    trials of the study's experiment (not the identification's excitation)."""
    best: tuple[float, int] | None = None
    for position, trial in enumerate(trials):
        if trial.kind == TrialKind.IDENTIFICATION:
            continue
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


def _propose(
    state: StudyState,
    twin: Twin,
    kind: str,
    gains: dict[str, float],
    experiment: Mapping[str, Any] | None = None,
) -> Proposal:
    predicted = twin.predict(gains, experiment or state.experiment)
    return Proposal(kind, gains, predicted, gate(predicted, state.limits), experiment)


def needs_calibration(state: StudyState) -> bool:
    """Whether the identification trial is measured and the twin not yet identified from it:
    the caller then stores :func:`drivetune.jobs.bench_calibration.calibrate` of its traces in
    ``calibration`` before it asks :func:`decide` again."""
    return (
        state.calibration is None
        and bool(state.trials)
        and state.trials[0].kind == TrialKind.IDENTIFICATION
        and state.trials[0].status == TrialStatus.MEASURED
    )


def decide(state: StudyState, twin: Twin) -> Decision:
    """The next step of the study (module docstring), from its state alone.

    ``twin`` is the model's twin until the calibration, the identified twin after it.
    """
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
        proposal = _propose(
            state,
            twin,
            TrialKind.IDENTIFICATION,
            dict(state.model_optimum),
            identification_experiment(state.experiment, state.seed),
        )
        if proposal.refusal is not None:
            reason = (
                f"the gate refused the model's optimum ({proposal.refusal}): nothing safe to send"
            )
            return Decision((proposal,), done=True, reason=reason)
        return Decision((proposal,), reason="identifying the bench with the model's optimum")
    identification = trials[0]
    if identification.status == TrialStatus.REFUSED:
        return Decision(done=True, reason="the gate refused the model's optimum")
    if identification.status not in TERMINAL_TRIAL_STATUSES:
        return waiting("identifying the bench with the model's optimum")
    if identification.status != TrialStatus.MEASURED:
        return Decision(
            done=True,
            reason=f"the identification trial is {identification.status}: no safe measured point",
            recommendation=best,
        )
    if state.calibration is None:
        return Decision(reason="identifying the twin from trial 1", recommendation=best)
    if len(trials) == 1:
        if sent >= state.max_experiments:
            return waiting(f"{sent} of {state.max_experiments} experiments sent")
        # the twin's optimum; the model's, when the twin could not be identified
        gains = dict(state.calibration.get("twin_optimum", state.model_optimum))
        proposal = _propose(state, twin, TrialKind.VERIFICATION, gains)
        if proposal.refusal is None:
            why = state.calibration.get("error", "verifying the twin's optimum")
            return Decision((proposal,), reason=why, recommendation=best)
        trials.append(TrialState(proposal.kind, TrialStatus.REFUSED, gains))
        refused += 1
        decision = _refine(state, twin, trials, best, sent, refused, waiting)
        return replace(decision, proposals=(proposal, *decision.proposals))
    verification = trials[1]
    if verification.status not in TERMINAL_TRIAL_STATUSES:
        return waiting("verifying the twin's optimum")
    if _twin_agrees(verification):
        return waiting(
            f"the twin's optimum measured J {verification.J:.6g} agrees with its prediction "
            f"within {AGREEMENT:.1%}: no refinement needed"
        )
    return _refine(state, twin, trials, best, sent, refused, waiting)


def _twin_agrees(verification: TrialState) -> bool:
    """The stop rule after the verification: measured and predicted J within AGREEMENT."""
    if verification.status != TrialStatus.MEASURED or verification.J is None:
        return False
    predicted = verification.predicted_J
    return predicted is not None and abs(verification.J - predicted) <= AGREEMENT * verification.J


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
    first = recommendation(trials[:2]) or {"gains": state.model_optimum}
    start = np.array([first["gains"][name] for name in problem.gain_names])
    _, cma_seed = _seeds(state.seed)
    strategy = CMA(
        mean=np.clip((start - low) / width, 0.0, 1.0),
        sigma=REFINE_SIGMA,
        bounds=np.tile([0.0, 1.0], (len(low), 1)),
        seed=cma_seed % 2**32,
        population_size=REFINE_POPULATION,
    )
    history = trials[2:]
    position = 0
    proposals: list[Proposal] = []
    generations = 0
    while True:
        before = _best_J(trials[: 2 + position])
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
        generations += 1
        after = _best_J(trials[: 2 + position])
        if before is not None and after is not None and before - after < IMPROVEMENT * before:
            return waiting(
                f"refinement stopped paying: generation {generations} lowered the best measured "
                f"J by {(before - after) / before:.3%} (< {IMPROVEMENT:.1%}), to {after:.6g}"
            )
        if strategy.should_stop():
            return waiting("the refinement converged")


def _best_J(trials: Sequence[TrialState]) -> float | None:
    """The lowest measured J of the safe trials of the study's experiment, if any."""
    best = recommendation(trials)
    return None if best is None else float(best["J"])
