"""Durable bench studies: trials offered to bench clients under leases, fenced results.

The run queue's patterns (:mod:`drivetune.jobs.queue`) applied to experiments on a bench:

- **suggest = claim.** One short transaction locks the study row (PostgreSQL ``FOR UPDATE``;
  SQLite's ``BEGIN IMMEDIATE`` write lock serialises the same), sweeps the study's expired
  leases back (a trial whose lease expired is offered again, up to ``max_attempts`` leases, then
  abandoned), gives a client that already holds a lease that same trial again, else leases the
  oldest pending trial, asking the policy (:func:`drivetune.jobs.bench_policy.decide`) for new
  trials when none is pending. A lease is a random token, an owner (the client's id) and an
  expiry.
- **result = fenced finish.** A result is stored only while the client's lease is valid (its
  owner, not expired); otherwise it is refused (:class:`LeaseConflict`) and stored nowhere. The
  same result again is answered as the first time (idempotent, by the traces' digest).
- **fail** returns the candidate to be offered again, **abandon** ends it; both fenced.

Every bench route is authorised by the study's bench token, of which only the SHA-256 is stored
(:func:`check_token` compares digests in constant time). Functions take the request's session and
the time; the caller commits (the service's request transaction, or :func:`run_transaction`),
and each event's log line is printed once that commit succeeds (:func:`log_after_commit`).
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import secrets
import uuid
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from drivetune.engine.errors import EngineError
from drivetune.engine.parameters import Scenario
from drivetune.engine.problem import Problem
from drivetune.jobs.bench_calibration import calibrate, calibrated_twin
from drivetune.jobs.bench_policy import (
    MODEL_BUDGET,
    StudyState,
    TrialState,
    decide,
    initial_state,
    needs_calibration,
)
from drivetune.jobs.bench_traces import measure, parse_traces, traces_dict, traces_digest
from drivetune.jobs.bench_twin import Limits, ModelTwin, Twin
from drivetune.jobs.committed_log import log_after_commit
from drivetune.jobs.errors import (
    BenchStudyNotFound,
    BenchTokenRejected,
    InvalidJobArgument,
    LeaseConflict,
)
from drivetune.jobs.models import (
    TERMINAL_TRIAL_STATUSES,
    BenchCompute,
    BenchStudy,
    BenchStudyStatus,
    BenchTrial,
    TrialStatus,
)

log = logging.getLogger(__name__)

EXPERIMENT_FIELDS = ("Ts", "horizon", "wref", "load", "load_time")


@dataclass(frozen=True)
class BenchStudyRequest:
    """A checked request for a bench study."""

    problem: Problem
    experiment: dict[str, Any]
    limits: Limits
    max_experiments: int
    seed: int


def parse_request(
    body: Mapping[str, Any], *, budget: int, max_model_samples: int
) -> BenchStudyRequest:
    """Check a creation body's fields (their JSON types are the caller's); name a bad one.

    The model's tuning (``budget`` evaluations of the problem) must stay within
    ``max_model_samples`` simulated samples.
    """
    try:
        problem = Problem.from_dict(dict(body["problem"]))
    except EngineError as exc:
        raise InvalidJobArgument("problem." + exc.field, exc.detail) from None
    if problem.limits is not None:  # the study's tuning and gate would silently ignore them
        raise InvalidJobArgument(
            "problem.limits",
            "a bench study's limits are its own `limits` (torque_peak, shaft_torque_peak), "
            "which the model's tuning, the twin's tuning and the gate all apply; the problem "
            "takes none",
        )
    if problem.objectives:
        raise InvalidJobArgument(
            "problem.objectives",
            "a bench study tunes the one bench objective; several objectives are for runs "
            "(their Pareto fronts)",
        )
    samples = budget * problem.scenario.steps * len(problem.inertia)
    if samples > max_model_samples:
        raise InvalidJobArgument(
            "problem.scenario.horizon",
            f"tuning the model would simulate {samples:,} samples "
            f"({budget} evaluations of {problem.scenario.steps:,} samples at "
            f"{len(problem.inertia)} inertias); at most {max_model_samples:,}",
        )
    experiment = dict(body["experiment"])
    if not isinstance(experiment.get("wref"), int | float):
        raise InvalidJobArgument(
            "experiment.wref",
            "a bench study's experiment is a step (a number); a reference per "
            "sample is what the service itself sends for identification",
        )
    try:
        scenario = Scenario(**experiment)
    except EngineError as exc:  # it names scenario.<field>
        field = exc.field.replace("scenario.", "experiment.", 1)
        raise InvalidJobArgument(field, exc.detail) from None
    if not scenario.load_step_in_horizon:  # as a study's problem refuses it
        raise InvalidJobArgument(  # the twin's problem is built from it (bench_twin), and a
            "experiment.load_time",  # nonzero load there would never act
            f"must lie inside the horizon [0, {scenario.horizon:g}) (before its last sample), "
            f"got {scenario.load_time:g}",
        )
    limits = Limits(**{k: float(v) for k, v in dict(body["limits"]).items()})
    return BenchStudyRequest(
        problem=problem,
        experiment={name: getattr(scenario, name) for name in EXPERIMENT_FIELDS},
        limits=limits,
        max_experiments=int(body["max_experiments"]),
        seed=int(body["seed"]),
    )


def token_digest(token: str) -> str:
    """The stored form of a bench token."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def new_bench_token() -> str:
    """A fresh bench token: 32 random bytes, URL-safe, never starting with "-".

    ``secrets.token_urlsafe`` begins with "-" once in 64 tokens, and a command line then reads
    ``--token -x…`` as an option without its value; such a draw is simply drawn again.
    """
    while True:
        token = secrets.token_urlsafe(32)
        if not token.startswith("-"):
            return token


def create_bench_study(
    session: Session,
    request: BenchStudyRequest,
    *,
    now: datetime,
    budget: int = MODEL_BUDGET,
) -> tuple[BenchStudy, str]:
    """Store the study with its model's tuning (``budget`` evaluations) left to a worker
    (:mod:`drivetune.jobs.bench_work`); return it and its bench token.

    The token is returned once and stored only as its digest.
    """
    token = new_bench_token()
    study = BenchStudy(
        problem=request.problem.to_dict(),
        experiment=request.experiment,
        limits=request.limits.to_dict(),
        max_experiments=request.max_experiments,
        seed=request.seed,
        token_hash=token_digest(token),
        status=BenchStudyStatus.RUNNING.value,
        policy_state={"budget": budget},
        created_at=now,
        updated_at=now,
    )
    _request_compute(study, BenchCompute.MODEL)
    session.add(study)
    session.flush()
    log_after_commit(
        session,
        log,
        "created bench study %d (structure %d, %d experiments, seed %d); its model's tuning "
        "waits for a worker",
        study.id,
        request.problem.structure,
        request.max_experiments,
        request.seed,
    )
    return study, token


#: What a study waits for while its computation is pending, by :class:`BenchCompute`.
COMPUTE_DOING = {
    BenchCompute.MODEL: "tuning the model",
    BenchCompute.CALIBRATION: "calibrating the twin from trial 1 (the fit and its tuning)",
}


def _request_compute(study: BenchStudy, task: BenchCompute) -> None:
    """Leave ``task`` to a worker: no lease yet, no attempt used."""
    study.compute = task.value
    study.compute_owner = study.compute_token = study.compute_expires_at = None
    study.compute_attempts = 0


def compute_reason(study: BenchStudy, now: datetime) -> str:
    """What a study with a pending computation is doing, or waiting for: a worker that has
    leased it, or one to lease it (none has, or the last one's lease expired)."""
    assert study.compute is not None
    doing = COMPUTE_DOING[BenchCompute(study.compute)]
    expires = study.compute_expires_at
    if study.compute_token is not None and expires is not None and expires >= now:
        return (
            f"{doing}: worker {study.compute_owner} is computing it (attempt "
            f"{study.compute_attempts}, lease until {expires.isoformat(timespec='seconds')})"
        )
    if study.compute_attempts:
        return (
            f"{doing}: waiting for a worker (the lease of {study.compute_owner} expired on "
            f"attempt {study.compute_attempts}; another worker will redo it)"
        )
    return (
        f"{doing}: waiting for a worker (none has claimed it yet; is `drivetune worker` or "
        "`drivetune serve` with workers running?)"
    )


def compute_inputs(study: BenchStudy) -> dict[str, Any]:
    """Everything :func:`run_compute` needs of the study, JSON-safe (a worker reads it in its
    claim's transaction and computes after that transaction ended)."""
    inputs: dict[str, Any] = {
        "problem": study.problem,
        "experiment": study.experiment,
        "limits": study.limits,
        "seed": study.seed,
        "budget": int(study.policy_state.get("budget", MODEL_BUDGET)),
    }
    if study.compute == BenchCompute.CALIBRATION:
        trial = study.trials[0]
        inputs["traces"] = trial.traces
        inputs["trial_experiment"] = trial.experiment
    return inputs


def run_compute(task: str, inputs: Mapping[str, Any]) -> dict[str, Any]:
    """A study's computation from :func:`compute_inputs` alone (no database): the model's
    tuning (:func:`~drivetune.jobs.bench_policy.initial_state`) or the calibration
    (:func:`~drivetune.jobs.bench_calibration.calibrate`). Deterministic in its inputs."""
    problem = Problem.from_dict(inputs["problem"])
    budget = int(inputs["budget"])
    if task == BenchCompute.MODEL:
        return initial_state(
            problem,
            int(inputs["seed"]),
            budget,
            experiment=inputs["experiment"],
            limits=Limits(**inputs["limits"]),
        )
    traces = parse_traces(inputs["traces"], inputs["trial_experiment"])
    return calibrate(
        problem,
        inputs["experiment"],
        Limits(**inputs["limits"]),
        [traces],
        seed=int(inputs["seed"]),
        budget=budget,
    )


def store_compute(
    session: Session, study: BenchStudy, result: Mapping[str, Any], *, now: datetime
) -> None:
    """Keep a finished computation's ``result`` (the caller has checked the lease) and go on:
    the study offers its next trial. A model whose tuning failed (``{"error"}``) ends the
    study; a failed calibration leaves the model as the twin (:func:`calibrated_twin`)."""
    task = BenchCompute(str(study.compute))
    study.compute = study.compute_owner = study.compute_token = study.compute_expires_at = None
    study.updated_at = now
    if task == BenchCompute.MODEL:
        study.policy_state = {**study.policy_state, **result}
        if "error" in result:
            study.status = BenchStudyStatus.DONE.value
            study.finished_at = now
            study.reason = f"tuning the model failed: {result['error']}"
            log_after_commit(session, log, "bench study %d: %s", study.id, study.reason)
            return
        log_after_commit(
            session,
            log,
            "bench study %d: the model tuned (J %.6g, %d evaluations)",
            study.id,
            result["model_J"],
            result["model_nfev"],
        )
    else:
        study.policy_state = {**study.policy_state, "calibration": dict(result)}
        _log_calibration(session, study, result)
    _advance(session, study, now)


def get_bench_study(session: Session, study_id: int, *, lock: bool = False) -> BenchStudy:
    """The study ``study_id`` (locked for the transaction with ``lock``)."""
    query = select(BenchStudy).where(BenchStudy.id == study_id)
    if lock:
        query = query.with_for_update()
    study = session.execute(query).scalar_one_or_none()
    if study is None:
        raise BenchStudyNotFound(f"bench study {study_id} does not exist")
    return study


def check_token(session: Session, study_id: int, token: str | None) -> None:
    """Refuse (:class:`BenchTokenRejected`) anything but study ``study_id``'s bench token."""
    stored = session.execute(
        select(BenchStudy.token_hash).where(BenchStudy.id == study_id)
    ).scalar_one_or_none()
    if stored is None:
        raise BenchStudyNotFound(f"bench study {study_id} does not exist")
    given = token_digest(token or "")
    if not hmac.compare_digest(given.encode(), stored.encode()):
        raise BenchTokenRejected(
            f"wrong bench token for bench study {study_id}"
            if token
            else "a bench token is required"
        )


def study_twin(study: BenchStudy) -> Twin:
    """The twin the study's policy predicts and gates with: the model until the calibration,
    the identified twin after it."""
    problem = Problem.from_dict(study.problem)
    return calibrated_twin(problem, study.experiment, study.policy_state.get("calibration"))


def _state(study: BenchStudy, problem: Problem) -> StudyState:
    trials = tuple(
        TrialState(
            kind=t.kind,
            status=t.status,
            gains=t.gains,
            J=None if t.measured is None else float(t.measured["J"]),
            predicted_J=None if not t.predicted else float(t.predicted["J"]),
        )
        for t in study.trials
    )
    return StudyState(
        problem=problem,
        experiment=study.experiment,
        limits=Limits(**study.limits),
        max_experiments=study.max_experiments,
        seed=study.seed,
        model_optimum=study.policy_state["model_optimum"],
        trials=trials,
        calibration=study.policy_state.get("calibration"),
    )


def _advance(session: Session, study: BenchStudy, now: datetime) -> None:
    """Ask the policy what next unless a trial is pending or a computation is; store its
    trials and verdict, or leave the calibration to a worker when it is due."""
    if study.status == BenchStudyStatus.DONE or study.compute is not None:
        return
    if any(t.status == TrialStatus.PENDING for t in study.trials):
        return
    problem = Problem.from_dict(study.problem)
    state = _state(study, problem)
    if needs_calibration(state):  # a worker's job: no computation inside a transaction
        _request_compute(study, BenchCompute.CALIBRATION)
        study.reason = COMPUTE_DOING[BenchCompute.CALIBRATION]
        study.updated_at = now
        return
    decision = decide(state, study_twin(study))
    for proposal in decision.proposals:
        refused = proposal.refusal is not None
        trial = BenchTrial(
            study_id=study.id,
            position=len(study.trials),
            kind=str(proposal.kind),
            status=(TrialStatus.REFUSED if refused else TrialStatus.PENDING).value,
            gains=proposal.gains,
            experiment=dict(proposal.experiment or study.experiment),
            predicted=proposal.predicted.to_dict(),
            refusal=proposal.refusal,
            attempts=0,
            created_at=now,
            updated_at=now,
            finished_at=now if refused else None,
        )
        study.trials.append(trial)
        if refused:
            log_after_commit(
                session,
                log,
                "bench study %d: the gate refused trial %d: %s",
                study.id,
                trial.position + 1,
                proposal.refusal,
            )
    session.flush()
    if decision.recommendation is not None:
        best = study.trials[decision.recommendation["position"]]
        study.recommendation = {
            "trial_id": best.id,
            "gains": decision.recommendation["gains"],
            "J": decision.recommendation["J"],
        }
    study.reason = decision.reason
    study.updated_at = now
    if decision.done:
        study.status = BenchStudyStatus.DONE.value
        study.finished_at = now
        log_after_commit(session, log, "bench study %d is done: %s", study.id, decision.reason)


def _log_calibration(session: Session, study: BenchStudy, calibration: Mapping[str, Any]) -> None:
    if "error" in calibration:
        log_after_commit(session, log, "bench study %d: %s", study.id, calibration["error"])
        return
    estimates = calibration["identification"]["estimates"]
    log_after_commit(
        session,
        log,
        "bench study %d: twin identified from trial 1 (%s), its optimum predicted J %.6g",
        study.id,
        ", ".join(
            f"{name} {e['value']:.4g} ± {e['std_error']:.2g}"
            for name, e in estimates.items()
            if name in ("T1", "T2", "Tc", "Ti")
        ),
        calibration["twin_J"],
    )


def _sweep(session: Session, study: BenchStudy, now: datetime, max_attempts: int) -> None:
    """Offer again the trials whose lease expired (abandon those out of attempts)."""
    for trial in study.trials:
        expires = trial.lease_expires_at
        if trial.status != TrialStatus.LEASED or expires is None or expires >= now:
            continue
        owner, when = trial.lease_owner, expires.isoformat(timespec="seconds")
        if trial.attempts >= max_attempts:
            trial.status = TrialStatus.ABANDONED.value
            trial.finished_at = now
            trial.error = (
                f"lease of {owner} expired at {when} on attempt {trial.attempts}; given up"
            )
        else:
            trial.status = TrialStatus.PENDING.value
            trial.error = f"lease of {owner} expired at {when} on attempt {trial.attempts}"
        trial.lease_owner = trial.lease_token = trial.lease_expires_at = None
        trial.updated_at = now
        log_after_commit(
            session,
            log,
            "bench study %d: lease of %s on trial %d expired at %s -> %s",
            study.id,
            owner,
            trial.position + 1,
            when,
            trial.status,
        )


@dataclass(frozen=True)
class Suggestion:
    """What ``suggest`` answers: a leased trial, or none with the study's state."""

    trial: BenchTrial | None
    done: bool
    reason: str


def suggest(
    session: Session,
    study_id: int,
    client_id: str,
    *,
    now: datetime,
    lease: timedelta,
    max_attempts: int,
) -> Suggestion:
    """Lease a trial to ``client_id`` (module docstring); the same one while it holds it."""
    study = get_bench_study(session, study_id, lock=True)
    _sweep(session, study, now, max_attempts)
    held = [
        t for t in study.trials if t.status == TrialStatus.LEASED and t.lease_owner == client_id
    ]
    if held:
        return Suggestion(held[0], False, study.reason or "")
    if study.compute is not None:
        return Suggestion(None, False, compute_reason(study, now))
    _advance(session, study, now)
    pending = [t for t in study.trials if t.status == TrialStatus.PENDING]
    if not pending:
        done = study.status == BenchStudyStatus.DONE
        return Suggestion(None, done, study.reason or "")
    trial = pending[0]
    trial.status = TrialStatus.LEASED.value
    trial.lease_owner = client_id
    trial.lease_token = str(uuid.uuid4())
    trial.lease_expires_at = now + lease
    trial.attempts += 1
    trial.updated_at = now
    log_after_commit(
        session,
        log,
        "bench study %d: leased trial %d (%s, attempt %d) to %s until %s",
        study.id,
        trial.position + 1,
        trial.kind,
        trial.attempts,
        client_id,
        trial.lease_expires_at.isoformat(timespec="seconds"),
    )
    return Suggestion(trial, False, study.reason or "")


def _trial(study: BenchStudy, trial_id: int) -> BenchTrial:
    for trial in study.trials:
        if trial.id == trial_id:
            return trial
    raise BenchStudyNotFound(f"bench study {study.id} has no trial {trial_id}")


def _held(trial: BenchTrial, client_id: str, now: datetime) -> bool:
    expires = trial.lease_expires_at
    return (
        trial.status == TrialStatus.LEASED
        and trial.lease_owner is not None
        and hmac.compare_digest(trial.lease_owner.encode(), client_id.encode())
        and expires is not None
        and expires >= now
    )


def _refuse(trial: BenchTrial, client_id: str, now: datetime, action: str) -> LeaseConflict:
    if trial.status == TrialStatus.LEASED and trial.lease_owner != client_id:
        why = "is leased to another client"
    elif trial.status == TrialStatus.LEASED:
        why = "has a lease that expired"
    elif trial.status == TrialStatus.PENDING:
        why = "is not leased to you (its lease expired and it is offered again)"
    else:
        why = f"is {trial.status}"
    return LeaseConflict(f"cannot {action} trial {trial.id}: it {why}")


def extend(
    session: Session,
    study_id: int,
    trial_id: int,
    client_id: str,
    *,
    now: datetime,
    lease: timedelta,
) -> BenchTrial:
    """Renew ``client_id``'s lease of the trial (:class:`LeaseConflict` if it holds none)."""
    study = get_bench_study(session, study_id, lock=True)
    trial = _trial(study, trial_id)
    if not _held(trial, client_id, now):
        raise _refuse(trial, client_id, now, "extend")
    trial.lease_expires_at = now + lease
    trial.updated_at = now
    return trial


def report(
    session: Session,
    study_id: int,
    trial_id: int,
    client_id: str,
    body: Mapping[str, Any],
    *,
    now: datetime,
) -> BenchTrial:
    """Store the traces of the client's leased trial and score them; the same result again is
    answered as the first time."""
    study = get_bench_study(session, study_id, lock=True)
    trial = _trial(study, trial_id)
    if trial.status in (TrialStatus.MEASURED, TrialStatus.UNSAFE):
        traces = parse_traces(body, trial.experiment)
        if trial.lease_owner == client_id and trial.traces_sha256 == traces_digest(traces):
            return trial  # a duplicate: idempotent
        raise LeaseConflict(f"trial {trial.id} already has a different result")
    if not _held(trial, client_id, now):
        raise _refuse(trial, client_id, now, "report a result for")
    traces = parse_traces(body, trial.experiment)
    twin = study_twin(study)
    measured = measure(
        traces,
        trial.experiment,
        Tc=twin.Tc,
        limits=Limits(**study.limits),
        weights=Problem.from_dict(study.problem).weights,
    )
    trial.status = (TrialStatus.UNSAFE if measured["unsafe"] else TrialStatus.MEASURED).value
    trial.measured = measured
    trial.traces = traces_dict(traces)
    trial.traces_sha256 = traces_digest(traces)
    trial.lease_expires_at = None
    trial.lease_token = None
    trial.finished_at = trial.updated_at = now
    log_after_commit(
        session,
        log,
        "bench study %d: trial %d measured by %s: J %.6g%s",
        study.id,
        trial.position + 1,
        client_id,
        measured["J"],
        f", UNSAFE ({'; '.join(measured['violations'])})" if measured["unsafe"] else "",
    )
    _advance(session, study, now)
    return trial


def fail(
    session: Session,
    study_id: int,
    trial_id: int,
    client_id: str,
    error: str,
    *,
    now: datetime,
    max_attempts: int,
) -> BenchTrial:
    """The client could not run the trial: offer its candidate again (abandoned when out of
    attempts)."""
    study = get_bench_study(session, study_id, lock=True)
    trial = _trial(study, trial_id)
    if not _held(trial, client_id, now):
        raise _refuse(trial, client_id, now, "fail")
    out = trial.attempts >= max_attempts
    trial.status = (TrialStatus.ABANDONED if out else TrialStatus.PENDING).value
    trial.error = f"{client_id} failed it on attempt {trial.attempts}: {error}"[:10_000]
    trial.lease_owner = trial.lease_token = trial.lease_expires_at = None
    trial.updated_at = now
    if out:
        trial.finished_at = now
    log_after_commit(
        session,
        log,
        "bench study %d: trial %d failed by %s (%s) -> %s",
        study.id,
        trial.position + 1,
        client_id,
        error,
        trial.status,
    )
    _advance(session, study, now)
    return trial


def abandon(
    session: Session, study_id: int, trial_id: int, client_id: str, *, now: datetime
) -> BenchTrial:
    """Never offer the trial again: the client's leased trial, or one pending."""
    study = get_bench_study(session, study_id, lock=True)
    trial = _trial(study, trial_id)
    if trial.status == TrialStatus.ABANDONED:
        return trial
    if trial.status != TrialStatus.PENDING and not _held(trial, client_id, now):
        raise _refuse(trial, client_id, now, "abandon")
    trial.status = TrialStatus.ABANDONED.value
    trial.error = f"abandoned by {client_id}"
    trial.lease_owner = trial.lease_token = trial.lease_expires_at = None
    trial.finished_at = trial.updated_at = now
    log_after_commit(
        session,
        log,
        "bench study %d: trial %d abandoned by %s",
        study.id,
        trial.position + 1,
        client_id,
    )
    _advance(session, study, now)
    return trial


def trial_controller_source(
    session: Session, study_id: int, trial_id: int
) -> tuple[Problem, BenchTrial]:
    """The problem and the trial whose controller a bench runs."""
    study = get_bench_study(session, study_id)
    return Problem.from_dict(study.problem), _trial(study, trial_id)


def offered_trial(trial: BenchTrial) -> dict[str, Any]:
    """A trial as ``suggest`` offers it."""
    expires = trial.lease_expires_at
    return {
        "id": trial.id,
        "kind": trial.kind,
        "gains": trial.gains,
        "experiment": trial.experiment,
        "lease_expires_at": expires.isoformat() if expires else None,
        "predicted": trial.predicted,
    }


def trial_view(trial: BenchTrial) -> dict[str, Any]:
    """A trial as the study's view lists it."""
    expires = trial.lease_expires_at
    return {
        **offered_trial(trial),
        "number": trial.position + 1,
        "status": trial.status,
        "measured": trial.measured,
        "refusal": trial.refusal,
        "attempts": trial.attempts,
        "lease_owner": trial.lease_owner,
        "lease_expires_at": expires.isoformat() if expires else None,
        "error": trial.error,
        "finished_at": trial.finished_at.isoformat() if trial.finished_at else None,
    }


def study_view(study: BenchStudy, *, now: datetime) -> dict[str, Any]:
    """Everything ``GET /bench-studies/{id}`` shows (never the token); while a computation is
    pending, ``reason`` says what it is and whom it waits for, and ``compute`` its lease."""
    trials = list(study.trials)
    problem = Problem.from_dict(study.problem)
    state = study.policy_state
    pending = study.compute is not None
    return {
        "id": study.id,
        "status": study.status,
        "reason": compute_reason(study, now) if pending else study.reason,
        "compute": None if not pending else compute_view(study),
        "problem": study.problem,
        "experiment": study.experiment,
        "limits": study.limits,
        "max_experiments": study.max_experiments,
        "seed": study.seed,
        "experiments_used": sum(1 for t in trials if t.status != TrialStatus.REFUSED),
        "refused": sum(1 for t in trials if t.status == TrialStatus.REFUSED),
        "unsafe": sum(1 for t in trials if t.status == TrialStatus.UNSAFE),
        "open": sum(1 for t in trials if t.status not in TERMINAL_TRIAL_STATUSES),
        "model": {"gains": state.get("model_optimum"), "J": state.get("model_J")},
        "twin": twin_view(problem, state.get("calibration")),
        "recommendation": study.recommendation,
        "trials": [trial_view(t) for t in trials],
        "created_at": study.created_at.isoformat(),
        "updated_at": study.updated_at.isoformat(),
        "finished_at": study.finished_at.isoformat() if study.finished_at else None,
    }


def compute_view(study: BenchStudy) -> dict[str, Any]:
    """A pending computation as the study's view shows it."""
    expires = study.compute_expires_at
    return {
        "task": study.compute,
        "owner": study.compute_owner,
        "attempts": study.compute_attempts,
        "lease_expires_at": expires.isoformat() if expires else None,
    }


def twin_view(problem: Problem, calibration: Mapping[str, Any] | None) -> dict[str, Any]:
    """The study's twin as its view shows it: the model until the calibration, then every
    identified parameter with its standard error, and the twin's optimum."""
    if calibration is None or "error" in calibration:
        return {
            "kind": "model",
            "identified": False,
            "error": None if calibration is None else calibration["error"],
            "parameters": {
                "T1": problem.plant.T1,
                "T2": problem.plant.T2(problem.inertia[0]),
                "Tc": problem.plant.Tc,
            },
            "uncertainty": {"T2": [problem.plant.T2(s) for s in problem.inertia]},
        }
    identification = calibration["identification"]
    return {
        "kind": "identified",
        "identified": True,
        "parameters": identification["twin"],
        "uncertainty": {
            name: {"std_error": e["std_error"]} for name, e in identification["estimates"].items()
        },
        "residual_rms": identification["residual_rms"],
        "cost_by_delay": identification["cost_by_delay"],
        "optimum": {"gains": calibration["twin_optimum"], "J": calibration["twin_J"]},
    }


#: At most this many samples of each trace in :func:`trial_traces` (every k-th sample beyond).
MAX_TRACE_POINTS = 2_000


def trial_traces(session: Session, study_id: int, trial_id: int) -> dict[str, Any]:
    """A trial's recorded traces beside the study's twin's prediction of them (the twin at its
    nominal parameters: after the calibration the identified one, so on the identification
    trial this shows the fit), every ``k``-th sample to at most :data:`MAX_TRACE_POINTS`."""
    study = get_bench_study(session, study_id)
    trial = _trial(study, trial_id)
    twin = study_twin(study)
    response = twin.response(trial.gains, trial.experiment)
    steps = response.t.size
    stride = max(1, -(-steps // MAX_TRACE_POINTS))

    def thin(values: Any) -> list[float]:
        return [float(v) for v in list(values)[::stride]]

    recorded = trial.traces
    return {
        "trial_id": trial.id,
        "number": trial.position + 1,
        "kind": trial.kind,
        "status": trial.status,
        "twin": "model" if isinstance(twin, ModelTwin) else "identified",
        "stride": stride,
        "measured": None
        if recorded is None
        else {name: thin(recorded[name]) for name in ("t", "w1", "w2", "me")},
        "predicted": {
            "t": thin(response.t),
            "wref": thin(response.wref),
            "w1": thin(response.omega_motor[0]),
            "w2": thin(response.omega_load[0]),
            "me": thin(response.torque_motor[0]),
            "ms": thin(response.torque_shaft[0]),
        },
    }
