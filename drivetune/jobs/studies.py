"""Study lifecycle inside a caller's transaction: enqueue, cancel, and the derived status.

These functions take an open :class:`~sqlalchemy.orm.Session` and never commit: the API calls
them inside its session-per-request, :class:`drivetune.jobs.queue.JobQueue` inside its own short
transactions. A study's status is derived from its runs (:func:`refresh_study`) in the same
transaction as every run change; when its last run ends, its summary and preferred run are
written. Lock order, to stay free of deadlocks on PostgreSQL: run rows first, then the study row.
"""

from __future__ import annotations

import json
import logging
from dataclasses import asdict, dataclass
from datetime import datetime
from typing import Any, cast

from sqlalchemy import func, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from drivetune.jobs.committed_log import log_after_commit
from drivetune.jobs.errors import IdempotencyConflict, InvalidJobArgument, StudyNotFound
from drivetune.jobs.models import (
    TERMINAL_RUN_STATUSES,
    TERMINAL_STUDY_STATUSES,
    Run,
    RunStatus,
    Study,
    StudyStatus,
)
from drivetune.jobs.outcome import RunMetrics
from drivetune.jobs.problems import ProblemInfo, describe_problem
from drivetune.jobs.seeds import run_seed
from drivetune.jobs.selection import Candidate
from drivetune.jobs.spec import StudySpec
from drivetune.jobs.summary import feasible_summary
from drivetune.optimizers import OptimizerError, get_optimizer

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EnqueueResult:
    """The study an enqueue produced (or found again by its idempotency key)."""

    study_id: int
    created: bool
    status: str


def _new_study(
    spec: StudySpec,
    info: ProblemInfo,
    fingerprint: str,
    idempotency_key: str | None,
    now: datetime,
) -> Study:
    """The study's row and one queued run per independent run, not yet added to a session."""
    study = Study(
        name=spec.name,
        spec=spec.to_json_dict(),
        problem=info.problem,
        problem_hash=info.problem_hash,
        structure=info.structure,
        gain_bounds=info.gain_bounds,
        optimizer=spec.optimizer.name,
        max_evals=spec.budget.max_evals,
        n_runs=spec.runs,
        seed=spec.seed,
        status=StudyStatus.QUEUED.value,
        idempotency_key=idempotency_key,
        request_fingerprint=fingerprint,
        selection_tolerance=spec.selection.tolerance,
        selection_rule=spec.selection.rule,
        created_at=now,
        updated_at=now,
    )
    study.runs = [
        Run(
            index=index,
            seed=run_seed(spec.seed, spec.runs, index),
            status=RunStatus.QUEUED.value,
            attempts=0,
            created_at=now,
            updated_at=now,
        )
        for index in range(spec.runs)
    ]
    return study


def enqueue_study(
    session: Session,
    spec: StudySpec,
    *,
    now: datetime,
    idempotency_key: str | None = None,
    info: ProblemInfo | None = None,
) -> EnqueueResult:
    """Insert a study and one queued run per independent run, inside the caller's transaction.

    Parameters
    ----------
    session
        An open session; on SQLite it should be a write session (``BEGIN IMMEDIATE``).
    spec
        The validated study spec.
    now
        Creation time (aware UTC).
    idempotency_key
        Optional client key: a second enqueue with the same key and the same spec returns the
        first study; with a different spec it raises :class:`IdempotencyConflict`.
    info
        The spec's problem as the engine described it (canonical form, hash, bounds), from
        :func:`drivetune.jobs.submission.validate_submission`; described here when omitted.

    Returns
    -------
    EnqueueResult
        The study id, whether it was created now, and its status.
    """
    if idempotency_key is not None and not 1 <= len(idempotency_key) <= 200:
        raise InvalidJobArgument("idempotency_key", "must be 1 to 200 characters long")
    if info is None:
        info = describe_problem(spec.problem)
    fingerprints = request_fingerprints(spec, info.problem)
    fingerprint = fingerprints[0]
    if idempotency_key is not None:
        existing = _study_by_key(session, idempotency_key)
        if existing is not None:
            return _same_request(existing, fingerprints)
    study = _new_study(spec, info, fingerprint, idempotency_key, now)
    try:
        with session.begin_nested():
            session.add(study)
            session.flush()
    except IntegrityError:
        if idempotency_key is None:
            raise
        existing = _study_by_key(session, idempotency_key)
        if existing is None:
            raise
        return _same_request(existing, fingerprints)
    log_after_commit(
        session,
        log,
        "enqueued study %d: structure %d, %s, %d runs x %d evals, seed %d",
        study.id,
        study.structure,
        study.optimizer,
        study.n_runs,
        study.max_evals,
        study.seed,
    )
    return EnqueueResult(study_id=study.id, created=True, status=study.status)


def _study_by_key(session: Session, key: str) -> Study | None:
    return session.execute(select(Study).where(Study.idempotency_key == key)).scalar_one_or_none()


def canonical_optimizer_config(spec: StudySpec) -> dict[str, Any] | None:
    """The study's optimiser configuration with every default filled in (JSON types), or
    ``None`` when the optimiser refuses it (its runs will fail and say why)."""
    try:
        optimizer = get_optimizer(spec.optimizer.name)
        config = optimizer.config_class.parse(dict(spec.optimizer.config))
    except (OptimizerError, TypeError):
        return None
    return cast(dict[str, Any], json.loads(json.dumps(asdict(config))))


def request_fingerprints(spec: StudySpec, canonical_problem: dict[str, Any]) -> tuple[str, ...]:
    """The request's idempotency fingerprint, then the ones earlier versions stored for it.

    The fingerprint is taken on the canonical problem and the canonical optimiser
    configuration. Studies stored before that took it on the problem as submitted, then on the
    canonical problem with the configuration as submitted; a replay of such a study's key with
    the same body still matches one of them instead of answering 409. Kept, not migrated:
    rewriting stored fingerprints would need today's canonicalisation inside a migration, and
    idempotency keys do not expire, so a replay of an old key must still be recognised.
    """
    return (
        spec.fingerprint(canonical_problem, canonical_optimizer_config(spec)),
        spec.fingerprint(canonical_problem),
        spec.fingerprint(),
    )


def _same_request(existing: Study, fingerprints: tuple[str, ...]) -> EnqueueResult:
    if existing.request_fingerprint not in fingerprints:
        raise IdempotencyConflict(
            f"idempotency_key was already used for study {existing.id} with a different request"
        )
    return EnqueueResult(study_id=existing.id, created=False, status=existing.status)


def cancel_study(session: Session, study_id: int, *, now: datetime) -> str:
    """Cancel a study: queued and running runs become ``cancelled`` at once.

    A running worker notices at its next optimiser callback (its lease no longer matches) and
    stops without writing. Cancelling a finished study changes nothing.

    Returns
    -------
    str
        The study's status afterwards.
    """
    study = session.get(Study, study_id)
    if study is None:
        raise StudyNotFound(f"study {study_id} does not exist")
    finished = study.status in {status.value for status in TERMINAL_STUDY_STATUSES}
    cancelled = session.execute(
        update(Run)
        .where(
            Run.study_id == study_id,
            Run.status.in_((RunStatus.QUEUED.value, RunStatus.RUNNING.value)),
        )
        .values(
            status=RunStatus.CANCELLED.value,
            lease_token=None,
            lease_expires_at=None,
            finished_at=now,
            updated_at=now,
        )
        .returning(Run.id)
        .execution_options(synchronize_session=False)
    ).all()
    session.execute(
        update(Study)
        .where(
            Study.id == study_id,
            Study.status.not_in([status.value for status in TERMINAL_STUDY_STATUSES]),
        )
        .values(cancel_requested_at=now, updated_at=now)
        .execution_options(synchronize_session=False)
    )
    status = refresh_study(session, study_id, now=now)
    if finished:  # nothing to cancel: say so rather than "cancelled"
        log_after_commit(
            session, log, "cancel of study %d changed nothing: it %s", study_id, status
        )
    else:
        message = "cancelled study %d (%d runs stopped); status %s"
        log_after_commit(session, log, message, study_id, len(cancelled), status)
    return status


def refresh_study(session: Session, study_id: int, *, now: datetime) -> str:
    """Derive the study's status from its runs; write summary and preferred run at the end.

    Locks the study row (PostgreSQL), so two workers finishing a study's last two runs at once
    serialise here and exactly one of them sees every run terminal.

    Returns
    -------
    str
        The study's status afterwards. A terminal status never changes again.
    """
    study = session.execute(
        select(Study)
        .where(Study.id == study_id)
        .with_for_update()
        .execution_options(populate_existing=True)
    ).scalar_one()
    if study.status in TERMINAL_STUDY_STATUSES:
        return study.status
    counts: dict[str, int] = {
        status: int(count)
        for status, count in session.execute(
            select(Run.status, func.count()).where(Run.study_id == study_id).group_by(Run.status)
        ).all()
    }
    finished = sum(counts.get(status, 0) for status in TERMINAL_RUN_STATUSES)
    if finished >= study.n_runs:
        _close_study(session, study, counts, now)
    elif counts.get(RunStatus.QUEUED.value, 0) < study.n_runs:
        study.status = StudyStatus.RUNNING.value
    study.updated_at = now
    session.flush()
    return study.status


def _close_study(session: Session, study: Study, counts: dict[str, int], now: datetime) -> None:
    if study.cancel_requested_at is not None or counts.get(RunStatus.CANCELLED.value, 0):
        status = StudyStatus.CANCELLED
    elif counts.get(RunStatus.FAILED.value, 0) or counts.get(RunStatus.DEAD.value, 0):
        status = StudyStatus.FAILED
    else:
        status = StudyStatus.SUCCEEDED
    succeeded = session.execute(
        select(Run.index, Run.J, Run.gains, Run.hypervolume, Run.metrics)
        .where(Run.study_id == study.id, Run.status == RunStatus.SUCCEEDED.value)
        .order_by(Run.index)  # statistics summed in run order, bitwise as run_study_in_process
    ).all()
    # a succeeded run always has its J (the queue writes both in one statement)
    candidates = [
        Candidate(index=i, J=float(cast(float, j)), gains=g or {}, hypervolume=hv)
        for i, j, g, hv, _ in succeeded
    ]
    summary = feasible_summary(
        candidates,
        [RunMetrics.from_dict(metrics).feasible for *_, metrics in succeeded],
        study.gain_bounds,
        tolerance=study.selection_tolerance,
        rule=study.selection_rule,
        run_counts={s.value: counts.get(s.value, 0) for s in RunStatus},
    )
    study.preferred_run_index = summary.preferred_run_index
    study.summary = summary.to_dict()
    study.status = status.value
    study.finished_at = now
    log_after_commit(
        session,
        log,
        "study %d %s: %d/%d runs succeeded, best %s %s, preferred run %s (numbered from 1)",
        study.id,
        status.value,
        len(candidates),
        study.n_runs,
        summary.measure,
        summary.best,
        None if study.preferred_run_index is None else study.preferred_run_index + 1,
    )
