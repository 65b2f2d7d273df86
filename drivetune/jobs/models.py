"""SQLAlchemy models of durable studies: ``studies``, ``runs`` and ``run_history``; and of the
paper's reproduction reports: ``reproductions`` and ``reproduction_figures``.

A study is what a user submitted; a run is the unit of work (one independent optimiser run with
its own derived seed); the history holds the best-so-far fitness per iteration of a run. A
reproduction is one report of ``drivetune reproduce --db`` with its PNG figures; the service
serves the latest. A bench study (``bench_studies``) tunes on a bench over HTTP, one
``bench_trials`` row per experiment it offered or refused (:mod:`drivetune.jobs.bench_studies`).
"""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Any

from sqlalchemy import (
    BigInteger,
    Boolean,
    CheckConstraint,
    Float,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    MetaData,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, deferred, mapped_column, relationship

from drivetune.jobs.db import PortableJSON, UTCDateTime

NAMING_CONVENTION = {
    "ix": "ix_%(table_name)s_%(column_0_N_name)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


class StudyStatus(StrEnum):
    """States of a study, derived from its runs."""

    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"


class RunStatus(StrEnum):
    """States of a run: queued → running → succeeded | failed | cancelled | dead."""

    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"
    DEAD = "dead"


# The one definition of "terminal". StrEnum members hash and compare as their strings, so a
# status read from the database (a str) is tested with ``status in TERMINAL_RUN_STATUSES``.
TERMINAL_STUDY_STATUSES = frozenset(
    {StudyStatus.SUCCEEDED, StudyStatus.FAILED, StudyStatus.CANCELLED}
)
TERMINAL_RUN_STATUSES = frozenset(
    {RunStatus.SUCCEEDED, RunStatus.FAILED, RunStatus.CANCELLED, RunStatus.DEAD}
)


class BenchStudyStatus(StrEnum):
    """States of a bench study: running until its policy says it is done."""

    RUNNING = "running"
    DONE = "done"


class BenchCompute(StrEnum):
    """A bench study's computation a worker does: tune the model (at creation), or identify
    and tune the twin (after the identification trial's result)."""

    MODEL = "model"
    CALIBRATION = "calibration"


class TrialStatus(StrEnum):
    """States of a bench trial.

    pending → leased → measured | unsafe; leased → pending on ``fail`` or an expired lease (up
    to the attempt limit, then abandoned); pending | leased → abandoned; refused (by the safety
    gate, never offered) is final from the start.
    """

    PENDING = "pending"
    LEASED = "leased"
    MEASURED = "measured"
    UNSAFE = "unsafe"
    REFUSED = "refused"
    ABANDONED = "abandoned"


class TrialKind(StrEnum):
    """What a trial is for (issue 20's names)."""

    IDENTIFICATION = "identification"
    TUNING = "tuning"
    VERIFICATION = "verification"


TERMINAL_TRIAL_STATUSES = frozenset(
    {TrialStatus.MEASURED, TrialStatus.UNSAFE, TrialStatus.REFUSED, TrialStatus.ABANDONED}
)


def _in(values: type[StrEnum]) -> str:
    return ", ".join(f"'{member.value}'" for member in values)


class Base(DeclarativeBase):
    """Declarative base with a constraint naming convention (stable names for migrations)."""

    metadata = MetaData(naming_convention=NAMING_CONVENTION)


class Study(Base):
    """A submitted study: the spec as submitted plus its derived status and summary."""

    __tablename__ = "studies"
    __table_args__ = (
        CheckConstraint(f"status IN ({_in(StudyStatus)})", name="status"),
        CheckConstraint("n_runs >= 1", name="n_runs_positive"),
        Index("ix_studies_structure_problem_hash", "structure", "problem_hash"),
        Index("ix_studies_status_created_at", "status", "created_at"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str | None] = mapped_column(String(200))
    spec: Mapped[dict[str, Any]] = mapped_column(PortableJSON)
    problem: Mapped[dict[str, Any]] = mapped_column(PortableJSON)
    problem_hash: Mapped[str] = mapped_column(String(64), index=True)
    structure: Mapped[int] = mapped_column(Integer)
    gain_bounds: Mapped[dict[str, Any]] = mapped_column(PortableJSON)
    optimizer: Mapped[str] = mapped_column(String(32), index=True)
    max_evals: Mapped[int] = mapped_column(BigInteger)
    n_runs: Mapped[int] = mapped_column(Integer)
    seed: Mapped[int] = mapped_column(BigInteger)
    status: Mapped[str] = mapped_column(String(16), default=StudyStatus.QUEUED.value)
    idempotency_key: Mapped[str | None] = mapped_column(String(200), unique=True)
    request_fingerprint: Mapped[str] = mapped_column(String(64))
    selection_tolerance: Mapped[float] = mapped_column(Float)
    selection_rule: Mapped[str] = mapped_column(String(32))
    preferred_run_index: Mapped[int | None] = mapped_column(Integer)
    summary: Mapped[dict[str, Any] | None] = mapped_column(PortableJSON)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime())
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime())
    cancel_requested_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime())

    runs: Mapped[list[Run]] = relationship(
        back_populates="study", order_by="Run.index", cascade="all, delete-orphan"
    )


class Run(Base):
    """One independent optimiser run of a study, with its lease, progress and result."""

    __tablename__ = "runs"
    __table_args__ = (
        UniqueConstraint("study_id", "run_index"),
        CheckConstraint(f"status IN ({_in(RunStatus)})", name="status"),
        CheckConstraint("attempts >= 0", name="attempts_non_negative"),
        Index("ix_runs_status_id", "status", "id"),
        Index("ix_runs_status_lease_expires_at", "status", "lease_expires_at"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"))
    index: Mapped[int] = mapped_column("run_index", Integer)
    seed: Mapped[int] = mapped_column(BigInteger)
    status: Mapped[str] = mapped_column(String(16), default=RunStatus.QUEUED.value)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    lease_owner: Mapped[str | None] = mapped_column(String(200))
    lease_token: Mapped[str | None] = mapped_column(String(36))
    lease_expires_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    heartbeat_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    progress_iteration: Mapped[int | None] = mapped_column(Integer)
    progress_nfev: Mapped[int | None] = mapped_column(BigInteger)
    progress_best_f: Mapped[float | None] = mapped_column(Float)
    gains: Mapped[dict[str, float] | None] = mapped_column(PortableJSON)
    J: Mapped[float | None] = mapped_column("j", Float)
    nfev: Mapped[int | None] = mapped_column(BigInteger)
    nit: Mapped[int | None] = mapped_column(Integer)
    stable: Mapped[bool | None] = mapped_column(Boolean)
    message: Mapped[str | None] = mapped_column(Text)
    optimizer_config: Mapped[dict[str, Any] | None] = mapped_column(PortableJSON)
    metrics: Mapped[dict[str, Any] | None] = mapped_column(PortableJSON)
    stability: Mapped[dict[str, Any] | None] = mapped_column(PortableJSON)
    # several objectives (issue 22): the non-dominated set, [{"gains", "objectives"}, ...],
    # and its hypervolume against the problem's reference point; NULL for one objective
    front: Mapped[list[dict[str, Any]] | None] = deferred(mapped_column(PortableJSON))
    hypervolume: Mapped[float | None] = mapped_column(Float)
    error: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime())
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime())
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime())

    study: Mapped[Study] = relationship(back_populates="runs")
    history: Mapped[list[RunHistory]] = relationship(
        back_populates="run", order_by="RunHistory.iteration", cascade="all, delete-orphan"
    )


class RunHistory(Base):
    """Best-so-far fitness of a run after one optimiser iteration."""

    __tablename__ = "run_history"
    __table_args__ = (UniqueConstraint("run_id", "iteration"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"))
    iteration: Mapped[int] = mapped_column(Integer)
    nfev: Mapped[int] = mapped_column(BigInteger)
    best_f: Mapped[float] = mapped_column(Float)

    run: Mapped[Run] = relationship(back_populates="history")


class Reproduction(Base):
    """One computed reproduction report of the paper (``drivetune reproduce --db``)."""

    __tablename__ = "reproductions"
    __table_args__ = (Index("ix_reproductions_created_at", "created_at"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    report_schema: Mapped[str] = mapped_column(String(64))
    config: Mapped[dict[str, Any]] = mapped_column(PortableJSON)
    verdict_counts: Mapped[dict[str, Any]] = mapped_column(PortableJSON)
    report: Mapped[dict[str, Any]] = mapped_column(PortableJSON)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime())

    figures: Mapped[list[ReproductionFigure]] = relationship(
        back_populates="reproduction", cascade="all, delete-orphan"
    )


class ReproductionFigure(Base):
    """One PNG figure of a reproduction report, by file name."""

    __tablename__ = "reproduction_figures"

    reproduction_id: Mapped[int] = mapped_column(
        ForeignKey("reproductions.id", ondelete="CASCADE"), primary_key=True
    )
    name: Mapped[str] = mapped_column(String(100), primary_key=True)
    png: Mapped[bytes] = mapped_column(LargeBinary)

    reproduction: Mapped[Reproduction] = relationship(back_populates="figures")


class BenchStudy(Base):
    """A study on a bench: the model to start from, the experiment, the limits, the budget.

    ``token_hash`` is the SHA-256 of the bench token (the token itself is shown once, at
    creation, and stored nowhere); ``policy_state`` is what the policy computed once and keeps
    (the model's optimum); ``recommendation`` the gains with the best measured J.
    """

    __tablename__ = "bench_studies"
    __table_args__ = (
        CheckConstraint(f"status IN ({_in(BenchStudyStatus)})", name="status"),
        CheckConstraint("max_experiments >= 1", name="max_experiments_positive"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    problem: Mapped[dict[str, Any]] = mapped_column(PortableJSON)
    experiment: Mapped[dict[str, Any]] = mapped_column(PortableJSON)
    limits: Mapped[dict[str, Any]] = mapped_column(PortableJSON)
    max_experiments: Mapped[int] = mapped_column(Integer)
    seed: Mapped[int] = mapped_column(BigInteger)
    token_hash: Mapped[str] = mapped_column(String(64))
    status: Mapped[str] = mapped_column(String(16), default=BenchStudyStatus.RUNNING.value)
    reason: Mapped[str | None] = mapped_column(Text)
    policy_state: Mapped[dict[str, Any]] = mapped_column(PortableJSON)
    recommendation: Mapped[dict[str, Any] | None] = mapped_column(PortableJSON)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime())
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime())
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    # the study's pending computation (:class:`BenchCompute`, None for none), which a worker
    # leases like a run (:mod:`drivetune.jobs.bench_work`): owner, fencing token, expiry
    compute: Mapped[str | None] = mapped_column(String(16))
    compute_owner: Mapped[str | None] = mapped_column(String(200))
    compute_token: Mapped[str | None] = mapped_column(String(36))
    compute_expires_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    compute_attempts: Mapped[int] = mapped_column(Integer, default=0, server_default="0")

    trials: Mapped[list[BenchTrial]] = relationship(
        back_populates="study", order_by="BenchTrial.position", cascade="all, delete-orphan"
    )


class BenchTrial(Base):
    """One experiment a bench study offered (or refused to offer), with its lease and result."""

    __tablename__ = "bench_trials"
    __table_args__ = (
        UniqueConstraint("study_id", "position"),
        CheckConstraint(f"status IN ({_in(TrialStatus)})", name="status"),
        CheckConstraint(f"kind IN ({_in(TrialKind)})", name="kind"),
        Index("ix_bench_trials_study_id_status", "study_id", "status"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("bench_studies.id", ondelete="CASCADE"))
    position: Mapped[int] = mapped_column(Integer)
    kind: Mapped[str] = mapped_column(String(16))
    status: Mapped[str] = mapped_column(String(16))
    gains: Mapped[dict[str, float]] = mapped_column(PortableJSON)
    experiment: Mapped[dict[str, Any]] = mapped_column(PortableJSON)
    predicted: Mapped[dict[str, Any]] = mapped_column(PortableJSON)
    refusal: Mapped[str | None] = mapped_column(Text)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    lease_owner: Mapped[str | None] = mapped_column(String(200))
    lease_token: Mapped[str | None] = mapped_column(String(36))
    lease_expires_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    measured: Mapped[dict[str, Any] | None] = mapped_column(PortableJSON)
    traces_sha256: Mapped[str | None] = mapped_column(String(64))
    traces: Mapped[dict[str, Any] | None] = deferred(mapped_column(PortableJSON))
    error: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime())
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime())
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime())

    study: Mapped[BenchStudy] = relationship(back_populates="trials")
