"""The durable run queue as workers see it: claim, heartbeat, finish, fail, release, sweep.

A study becomes one ``runs`` row per independent run. A worker *claims* a queued run in one short
transaction and gets a lease (a random token and an expiry); it commits, computes outside any
transaction, renews the lease from the optimiser callback (:meth:`JobQueue.heartbeat`) and finally
writes its result (:meth:`JobQueue.finish`). Every worker write is fenced by the lease token: a
worker whose lease was swept (expired and re-queued) or cancelled gets ``False`` back and writes
nothing. A lease that expired but was not swept yet is still the run's only lease (its worker may
renew or finish it); the sweep removes the token, so at most one lease per run is ever valid.
Lease expiry uses the queue's clock (the workers' clocks on many hosts: keep them in sync; the
lease should be long against any skew). The sweeper re-queues expired leases until a run has used
``max_attempts`` claims, then marks it ``dead``. Each run change refreshes the study's derived
status in the same transaction (:mod:`drivetune.jobs.studies`); enqueue and cancel are here
too, as short transactions.
"""

from __future__ import annotations

import logging
import uuid
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timedelta
from typing import Any, cast

from sqlalchemy import Engine, delete, func, select, update
from sqlalchemy.dialects import postgresql, sqlite
from sqlalchemy.orm import Session

from drivetune.jobs.committed_log import log_after_commit
from drivetune.jobs.db import run_transaction, session_factory, utcnow
from drivetune.jobs.errors import InvalidJobArgument, RunNotFound, StudyNotFound
from drivetune.jobs.models import Run, RunHistory, RunStatus, Study
from drivetune.jobs.outcome import HistoryRow, RunOutcome
from drivetune.jobs.problems import DescribeProblem, ProblemInfo, describe_problem
from drivetune.jobs.settings import JobSettings, get_settings
from drivetune.jobs.spec import StudySpec, parse_spec
from drivetune.jobs.studies import EnqueueResult, cancel_study, enqueue_study, refresh_study

log = logging.getLogger(__name__)

Clock = Callable[[], datetime]
"""A callable returning the current time as an aware UTC datetime."""


@dataclass(frozen=True)
class Lease:
    """A claimed run: what the worker needs to compute it and to fence its writes."""

    run_id: int
    study_id: int
    index: int
    seed: int
    token: str
    owner: str
    attempts: int
    expires_at: datetime
    spec: dict[str, Any]


@dataclass(frozen=True)
class SweepReport:
    """Runs the sweeper re-queued and marked dead, by id."""

    requeued: tuple[int, ...] = ()
    dead: tuple[int, ...] = ()


@dataclass(frozen=True)
class ProgressUpdate:
    """Progress a heartbeat writes: the latest iteration and new history rows."""

    iteration: int
    nfev: int
    best_f: float
    history: tuple[HistoryRow, ...] = field(default=())


def _upsert_history(session: Session, run_id: int, rows: Iterable[HistoryRow]) -> None:
    values = [
        {"run_id": run_id, "iteration": int(i), "nfev": int(n), "best_f": float(f)}
        for i, n, f in rows
    ]
    if not values:
        return
    dialect = session.get_bind().dialect.name
    insert = postgresql.insert if dialect == "postgresql" else sqlite.insert
    statement = insert(RunHistory).values(values)
    statement = statement.on_conflict_do_update(
        index_elements=[RunHistory.run_id, RunHistory.iteration],
        set_={"nfev": statement.excluded.nfev, "best_f": statement.excluded.best_f},
    )
    session.execute(statement)


def _fenced_update(session: Session, lease: Lease, **values: Any) -> bool:
    """Update the leased run only while ``lease`` is its valid lease; True when it matched."""
    matched = session.execute(
        update(Run)
        .where(
            Run.id == lease.run_id,
            Run.lease_token == lease.token,
            Run.status == RunStatus.RUNNING.value,
        )
        .values(**values)
        .returning(Run.id)
        .execution_options(synchronize_session=False)
    ).one_or_none()
    return matched is not None


# --------------------------------------------------------------------------------------------
# The queue as a worker sees it: every method is one short committed transaction
# --------------------------------------------------------------------------------------------


class JobQueue:
    """The run queue on one database, each operation its own short transaction.

    Parameters
    ----------
    engine
        Engine from :func:`drivetune.jobs.db.make_engine`.
    settings
        Lease and attempt settings; the process settings when omitted.
    clock
        Returns the current aware UTC time; tests pass a controllable clock.
    describe
        Problem validation used by :meth:`enqueue` (the engine's by default).
    """

    def __init__(
        self,
        engine: Engine,
        *,
        settings: JobSettings | None = None,
        clock: Clock = utcnow,
        describe: DescribeProblem = describe_problem,
    ) -> None:
        self.engine = engine
        self.settings = settings or get_settings()
        self.clock = clock
        self.describe = describe
        self._write = session_factory(engine, write=True)
        self._read = session_factory(engine)

    @property
    def lease_duration(self) -> timedelta:
        """How long a lease lasts without a heartbeat."""
        return timedelta(seconds=self.settings.lease_seconds)

    def _now(self) -> datetime:
        now = self.clock()
        if now.tzinfo is None:
            raise InvalidJobArgument("clock", "must return an aware UTC datetime")
        return now

    # -- submitting and cancelling ---------------------------------------------------------

    def enqueue(
        self,
        spec: StudySpec | dict[str, Any],
        *,
        idempotency_key: str | None = None,
        info: ProblemInfo | None = None,
    ) -> EnqueueResult:
        """Validate ``spec`` and store the study and its queued runs (:func:`enqueue_study`).

        ``info`` is the problem already described at the edge
        (:func:`drivetune.jobs.submission.validate_submission`); the queue's ``describe``
        describes it otherwise, once, outside the transaction.
        """
        parsed = parse_spec(spec, self.settings)
        if info is None:
            info = self.describe(parsed.problem)
        return run_transaction(
            self._write,
            lambda s: enqueue_study(
                s, parsed, now=self._now(), idempotency_key=idempotency_key, info=info
            ),
        )

    def cancel(self, study_id: int) -> str:
        """Cancel a study (see :func:`cancel_study`); return its status afterwards."""
        return run_transaction(self._write, lambda s: cancel_study(s, study_id, now=self._now()))

    # -- the worker's side -------------------------------------------------------------------

    def claim(self, owner: str, study_ids: Sequence[int] | None = None) -> Lease | None:
        """Claim the oldest queued run for ``owner``; None when nothing is queued.

        One transaction: ``UPDATE … WHERE id = (SELECT … FOR UPDATE SKIP LOCKED) RETURNING``
        (on SQLite the ``BEGIN IMMEDIATE`` write lock serialises claimers instead).

        Parameters
        ----------
        owner
            The worker's identity, stored with the lease.
        study_ids
            Claim only runs of these studies (all studies when None).
        """
        if not 1 <= len(owner) <= 200:
            raise InvalidJobArgument("owner", "must be 1 to 200 characters long")
        scope = None if study_ids is None else tuple(study_ids)
        return run_transaction(self._write, lambda s: self._claim(s, owner, scope))

    def _claim(
        self, session: Session, owner: str, study_ids: tuple[int, ...] | None
    ) -> Lease | None:
        now = self._now()
        token = str(uuid.uuid4())
        expires = now + self.lease_duration
        queued = select(Run.id).where(Run.status == RunStatus.QUEUED.value)
        if study_ids is not None:
            queued = queued.where(Run.study_id.in_(study_ids))
        candidate = (
            queued.order_by(Run.id).limit(1).with_for_update(skip_locked=True).scalar_subquery()
        )
        row = session.execute(
            update(Run)
            .where(Run.id == candidate, Run.status == RunStatus.QUEUED.value)
            .values(
                status=RunStatus.RUNNING.value,
                lease_owner=owner,
                lease_token=token,
                lease_expires_at=expires,
                heartbeat_at=now,
                attempts=Run.attempts + 1,
                progress_iteration=None,
                progress_nfev=None,
                progress_best_f=None,
                started_at=now,
                updated_at=now,
            )
            .returning(Run.id, Run.study_id, Run.index, Run.seed, Run.attempts)
            .execution_options(synchronize_session=False)
        ).one_or_none()
        if row is None:
            return None
        run_id, study_id, index, seed, attempts = row
        spec = session.execute(select(Study.spec).where(Study.id == study_id)).scalar_one()
        refresh_study(session, study_id, now=now)
        log_after_commit(
            session,
            log,
            "claimed run %d (study %d, index %d, attempt %d) for %s, lease until %s",
            run_id,
            study_id,
            index,
            attempts,
            owner,
            expires.isoformat(timespec="seconds"),
        )
        return Lease(
            run_id=run_id,
            study_id=study_id,
            index=index,
            seed=seed,
            token=token,
            owner=owner,
            attempts=attempts,
            expires_at=expires,
            spec=spec,
        )

    def holds(self, lease: Lease) -> bool:
        """Return True while ``lease`` is still the run's valid lease (a read, no lock)."""
        with self._read() as session:
            row = session.execute(
                select(Run.status, Run.lease_token).where(Run.id == lease.run_id)
            ).one_or_none()
        return row is not None and row[0] == RunStatus.RUNNING.value and row[1] == lease.token

    def heartbeat(self, lease: Lease, progress: ProgressUpdate | None = None) -> bool:
        """Renew ``lease`` and record progress, only if the token still matches.

        Returns
        -------
        bool
            False when the lease was lost (swept, taken over or cancelled): stop the run.
        """
        return run_transaction(self._write, lambda s: self._heartbeat(s, lease, progress))

    def _heartbeat(self, session: Session, lease: Lease, progress: ProgressUpdate | None) -> bool:
        now = self._now()
        values: dict[str, Any] = {
            "lease_expires_at": now + self.lease_duration,
            "heartbeat_at": now,
            "updated_at": now,
        }
        if progress is not None:
            values.update(
                progress_iteration=progress.iteration,
                progress_nfev=progress.nfev,
                progress_best_f=progress.best_f,
            )
        if not _fenced_update(session, lease, **values):
            return False
        if progress is not None:
            _upsert_history(session, lease.run_id, progress.history)
        return True

    def finish(self, lease: Lease, outcome: RunOutcome) -> bool:
        """Store the run's result and history, fenced by the lease token; idempotent.

        Returns
        -------
        bool
            True when the result is stored (now, or already by this same lease); False when the
            lease was lost and nothing was written.
        """
        return run_transaction(self._write, lambda s: self._finish(s, lease, outcome))

    def _finish(self, session: Session, lease: Lease, outcome: RunOutcome) -> bool:
        now = self._now()
        last = outcome.history[-1] if outcome.history else None
        stored = _fenced_update(
            session,
            lease,
            status=RunStatus.SUCCEEDED.value,
            gains=dict(outcome.gains),
            J=float(outcome.J),
            nfev=int(outcome.nfev),
            nit=int(outcome.nit),
            stable=outcome.stable,
            message=outcome.message,
            optimizer_config=outcome.config,
            metrics=outcome.metrics.to_dict(),
            stability=outcome.stored_stability,
            front=outcome.front,
            hypervolume=outcome.hypervolume,
            progress_iteration=last[0] if last else None,
            progress_nfev=last[1] if last else None,
            progress_best_f=last[2] if last else None,
            error=None,
            finished_at=now,
            updated_at=now,
            lease_expires_at=None,
        )
        if not stored:
            done = self._already_finished_by(session, lease, RunStatus.SUCCEEDED)
            if done:  # its commit landed, but its answer was lost: this attempt says so, once
                log_after_commit(
                    session,
                    log,
                    "finished run %d (study %d, index %d): stored by an earlier attempt",
                    lease.run_id,
                    lease.study_id,
                    lease.index,
                )
            return done
        _upsert_history(session, lease.run_id, outcome.history)
        refresh_study(session, lease.study_id, now=now)
        log_after_commit(
            session,
            log,
            "finished run %d (study %d, index %d): J %.6g, %d evals",
            lease.run_id,
            lease.study_id,
            lease.index,
            outcome.J,
            outcome.nfev,
        )
        return True

    def _already_finished_by(self, session: Session, lease: Lease, status: RunStatus) -> bool:
        row = session.execute(
            select(Run.status, Run.lease_token).where(Run.id == lease.run_id)
        ).one_or_none()
        return row is not None and row[0] == status.value and row[1] == lease.token

    def fail(self, lease: Lease, error: str) -> bool:
        """Mark the run ``failed`` with ``error`` (a deterministic error; not retried).

        Returns
        -------
        bool
            False when the lease was lost and nothing was written.
        """
        return run_transaction(self._write, lambda s: self._fail(s, lease, error))

    def _fail(self, session: Session, lease: Lease, error: str) -> bool:
        now = self._now()
        stored = _fenced_update(
            session,
            lease,
            status=RunStatus.FAILED.value,
            error=error[:10_000],
            finished_at=now,
            updated_at=now,
            lease_expires_at=None,
        )
        if not stored:
            return self._already_finished_by(session, lease, RunStatus.FAILED)
        refresh_study(session, lease.study_id, now=now)
        log_after_commit(
            session,
            log,
            "failed run %d (study %d, index %d): %s",
            lease.run_id,
            lease.study_id,
            lease.index,
            error,
        )
        return True

    def release(self, lease: Lease) -> bool:
        """Give the run back to the queue without counting the attempt (graceful shutdown).

        Returns
        -------
        bool
            False when the lease was already lost.
        """
        return run_transaction(self._write, lambda s: self._release(s, lease))

    def _release(self, session: Session, lease: Lease) -> bool:
        now = self._now()
        released = _fenced_update(
            session,
            lease,
            status=RunStatus.QUEUED.value,
            attempts=Run.attempts - 1,
            lease_owner=None,
            lease_token=None,
            lease_expires_at=None,
            progress_iteration=None,
            progress_nfev=None,
            progress_best_f=None,
            updated_at=now,
        )
        if not released:
            return False
        session.execute(delete(RunHistory).where(RunHistory.run_id == lease.run_id))
        log_after_commit(
            session,
            log,
            "released run %d (study %d, index %d) back to the queue",
            lease.run_id,
            lease.study_id,
            lease.index,
        )
        return True

    # -- the sweeper ---------------------------------------------------------------------------

    def sweep(self) -> SweepReport:
        """Re-queue runs whose lease expired; mark ``dead`` those out of attempts.

        Returns
        -------
        SweepReport
            The ids of the re-queued and the dead runs.
        """
        return run_transaction(self._write, self._sweep)

    def _sweep(self, session: Session) -> SweepReport:
        now = self._now()
        expired = session.execute(
            select(Run.id, Run.study_id, Run.attempts, Run.lease_owner, Run.lease_expires_at)
            .where(Run.status == RunStatus.RUNNING.value, Run.lease_expires_at < now)
            .order_by(Run.id)
            .with_for_update(skip_locked=True)
        ).all()
        requeued: list[int] = []
        dead: list[int] = []
        for run_id, study_id, attempts, owner, expired_at in expired:
            when = cast(datetime, expired_at).isoformat(timespec="seconds")  # never None here
            out_of_attempts = attempts >= self.settings.max_attempts
            values: dict[str, Any] = {
                "lease_token": None,
                "lease_expires_at": None,
                "updated_at": now,
            }
            if out_of_attempts:
                values.update(
                    status=RunStatus.DEAD.value,
                    finished_at=now,
                    error=(
                        f"lease of {owner} expired at {when} on attempt {attempts} of "
                        f"{self.settings.max_attempts}; giving up"
                    ),
                )
            else:
                values.update(
                    status=RunStatus.QUEUED.value,
                    lease_owner=None,
                    error=f"lease of {owner} expired at {when} on attempt {attempts}; re-queued",
                )
            session.execute(
                update(Run)
                .where(Run.id == run_id, Run.status == RunStatus.RUNNING.value)
                .values(**values)
                .execution_options(synchronize_session=False)
            )
            (dead if out_of_attempts else requeued).append(run_id)
            log_after_commit(
                session,
                log,
                "swept run %d (study %d): lease of %s expired at %s, attempt %d -> %s",
                run_id,
                study_id,
                owner,
                when,
                attempts,
                "dead" if out_of_attempts else "queued",
            )
        for study_id in sorted({row[1] for row in expired}):
            refresh_study(session, study_id, now=now)
        return SweepReport(requeued=tuple(requeued), dead=tuple(dead))

    # -- reading -------------------------------------------------------------------------------

    def study_status(self, study_id: int) -> str:
        """Return the status of a study."""
        with self._read() as session:
            status = session.execute(select(Study.status).where(Study.id == study_id)).scalar()
        if status is None:
            raise StudyNotFound(f"study {study_id} does not exist")
        return status

    def run_status(self, run_id: int) -> str:
        """Return the status of a run."""
        with self._read() as session:
            status = session.execute(select(Run.status).where(Run.id == run_id)).scalar()
        if status is None:
            raise RunNotFound(f"run {run_id} does not exist")
        return status

    def count_open_runs(self, study_ids: Sequence[int] | None = None) -> int:
        """Return how many runs (of the given studies, or of all) are queued or running."""
        query = select(func.count()).where(
            Run.status.in_((RunStatus.QUEUED.value, RunStatus.RUNNING.value))
        )
        if study_ids is not None:
            query = query.where(Run.study_id.in_(list(study_ids)))
        with self._read() as session:
            return int(session.execute(query).scalar_one())
