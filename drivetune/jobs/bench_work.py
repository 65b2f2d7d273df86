"""A bench study's computations as work a worker leases: claim, renew, store (fenced).

The slow part of a bench study — tuning the model at creation, and the calibration (the twin
fitted to the identification trial's traces, then tuned with ``auto``: 10–60 s) — runs in a
worker, never in an HTTP request and never with a transaction open (DESIGN.md's queue
semantics), as the run queue (:mod:`drivetune.jobs.queue`) runs optimiser runs:

- the service marks the study's ``compute`` (:class:`~drivetune.jobs.models.BenchCompute`) and
  answers at once; meanwhile ``suggest`` answers no trial, not done, and what the study waits
  for (:func:`drivetune.jobs.bench_studies.compute_reason`);
- **claim**: one short transaction leases the oldest study whose computation is unleased or
  whose lease expired (a random token, an owner, an expiry; ``FOR UPDATE SKIP LOCKED`` on
  PostgreSQL, SQLite's write lock elsewhere) and reads its inputs;
- the worker computes (:func:`drivetune.jobs.bench_studies.run_compute`) with no transaction
  open, renewing the lease (:meth:`BenchWork.renew`) from a timer thread;
- **store**: one short transaction writes the result only while the lease's token is still the
  study's (a worker whose lease expired and was claimed by another writes nothing) and lets the
  study go on (:func:`drivetune.jobs.bench_studies.store_compute`).

A worker that dies mid-computation loses nothing: its lease expires and the next claim redoes
the computation, which is deterministic in the study's inputs (the same seed gives the same
recommendation). After ``max_attempts`` expired leases the computation is given up as an error
(the model's: the study ends; the calibration's: the study goes on with the model as its twin).
"""

from __future__ import annotations

import logging
import traceback
import uuid
from contextlib import AbstractContextManager
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import Engine, or_, select
from sqlalchemy.orm import Session

from drivetune.jobs.bench_studies import (
    COMPUTE_DOING,
    compute_inputs,
    run_compute,
    store_compute,
)
from drivetune.jobs.committed_log import log_after_commit
from drivetune.jobs.db import run_transaction, session_factory, utcnow
from drivetune.jobs.models import BenchCompute, BenchStudy
from drivetune.jobs.queue import Clock
from drivetune.jobs.repeating import repeating
from drivetune.jobs.settings import JobSettings, get_settings

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ComputeLease:
    """A claimed bench computation: what the worker computes and fences its writes with."""

    study_id: int
    task: str
    token: str
    owner: str
    attempts: int
    expires_at: datetime
    inputs: dict[str, Any]


class BenchWork:
    """Bench studies' computations on one database, each operation one short transaction.

    Leases last the run queue's ``lease_seconds`` and are renewed every ``heartbeat_seconds``;
    ``max_attempts`` expired leases give a computation up.
    """

    def __init__(
        self, engine: Engine, *, settings: JobSettings | None = None, clock: Clock = utcnow
    ) -> None:
        self.settings = settings or get_settings()
        self.clock = clock
        self._write = session_factory(engine, write=True)

    @property
    def lease_duration(self) -> timedelta:
        return timedelta(seconds=self.settings.lease_seconds)

    def claim(self, owner: str) -> ComputeLease | None:
        """Lease the oldest pending bench computation to ``owner``; None when there is none."""
        return run_transaction(self._write, lambda s: self._claim(s, owner))

    def _claim(self, session: Session, owner: str) -> ComputeLease | None:
        now = self.clock()
        while True:
            study = session.execute(
                select(BenchStudy)
                .where(
                    BenchStudy.compute.is_not(None),
                    or_(BenchStudy.compute_token.is_(None), BenchStudy.compute_expires_at < now),
                )
                .order_by(BenchStudy.id)
                .limit(1)
                .with_for_update(skip_locked=True)
            ).scalar_one_or_none()
            if study is None:
                return None
            if study.compute_token is None or study.compute_attempts < self.settings.max_attempts:
                break
            self._give_up(session, study, now)
        if study.compute_token is not None:
            log_after_commit(
                session,
                log,
                "bench study %d: the lease of %s on its %s computation expired; redoing it",
                study.id,
                study.compute_owner,
                study.compute,
            )
        study.compute_token = str(uuid.uuid4())
        study.compute_owner = owner
        study.compute_expires_at = now + self.lease_duration
        study.compute_attempts += 1
        study.updated_at = now
        assert study.compute is not None
        lease = ComputeLease(
            study_id=study.id,
            task=study.compute,
            token=study.compute_token,
            owner=owner,
            attempts=study.compute_attempts,
            expires_at=study.compute_expires_at,
            inputs=compute_inputs(study),
        )
        log_after_commit(
            session,
            log,
            "bench study %d: %s (attempt %d) claimed by %s, lease until %s",
            study.id,
            COMPUTE_DOING[BenchCompute(lease.task)],
            lease.attempts,
            owner,
            lease.expires_at.isoformat(timespec="seconds"),
        )
        return lease

    def _give_up(self, session: Session, study: BenchStudy, now: datetime) -> None:
        error = (
            f"{COMPUTE_DOING[BenchCompute(str(study.compute))]} was not finished: the lease of "
            f"{study.compute_owner} expired on attempt {study.compute_attempts} of "
            f"{self.settings.max_attempts}"
        )
        store_compute(session, study, {"error": error}, now=now)

    def _leased(self, session: Session, lease: ComputeLease) -> BenchStudy | None:
        """The study locked, if ``lease`` is still its computation's lease (not expired)."""
        study = session.execute(
            select(BenchStudy).where(BenchStudy.id == lease.study_id).with_for_update()
        ).scalar_one_or_none()
        if study is None or study.compute_token != lease.token:
            return None
        expires = study.compute_expires_at
        return study if expires is not None and expires >= self.clock() else None

    def renew(self, lease: ComputeLease) -> bool:
        """Extend ``lease``; False when it is no longer the computation's lease."""

        def renew(session: Session) -> bool:
            study = self._leased(session, lease)
            if study is None:
                return False
            study.compute_expires_at = self.clock() + self.lease_duration
            return True

        return run_transaction(self._write, renew)

    def store(self, lease: ComputeLease, result: dict[str, Any]) -> bool:
        """Write the computation's ``result`` while ``lease`` holds (fenced); False: it was
        lost (expired, redone by another worker) and nothing was written."""

        def store(session: Session) -> bool:
            study = self._leased(session, lease)
            if study is None:
                return False
            store_compute(session, study, result, now=self.clock())
            return True

        return run_transaction(self._write, store)

    def process(self, lease: ComputeLease) -> bool:
        """Compute ``lease``'s work outside any transaction, renewing the lease meanwhile, and
        store it; an error of the computation is stored as its result (``{"error"}``).
        True when the result was stored."""
        with self._renewing(lease):
            try:
                result = run_compute(lease.task, lease.inputs)
            except Exception as exc:  # any error of the computation is the study's to show
                log.error("bench study %d: %s raised %s", lease.study_id, lease.task, exc)
                log.debug("%s", traceback.format_exc())
                result = {"error": f"{type(exc).__name__}: {exc}"}
        stored = self.store(lease, result)
        if not stored:
            log.warning(
                "bench study %d: the lease on its %s computation was lost; result discarded",
                lease.study_id,
                lease.task,
            )
        return stored

    def _renewing(self, lease: ComputeLease) -> AbstractContextManager[None]:
        def renew() -> bool:
            try:
                return self.renew(lease)  # False: the lease is lost, stop renewing
            except Exception as exc:  # a database outage: the next beat tries again
                log.warning("bench study %d: renewing failed: %s", lease.study_id, exc)
                return True

        return repeating(self.settings.heartbeat_seconds, renew, f"bench-lease-{lease.study_id}")
