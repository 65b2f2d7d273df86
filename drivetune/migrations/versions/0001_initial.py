"""Initial schema: studies, runs, run_history.

Revision ID: 0001_initial
Revises:
Create Date: 2026-12-14
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "0001_initial"
down_revision: str | None = None
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

JSON = sa.JSON().with_variant(postgresql.JSONB(), "postgresql")
STAMP = sa.DateTime(timezone=True)


def upgrade() -> None:
    """Create the three tables with their constraints and indexes."""
    # one function: a migration: the schema's create statements, table by table
    op.create_table(
        "studies",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=True),
        sa.Column("spec", JSON, nullable=False),
        sa.Column("problem", JSON, nullable=False),
        sa.Column("problem_hash", sa.String(length=64), nullable=False),
        sa.Column("structure", sa.Integer(), nullable=False),
        sa.Column("gain_bounds", JSON, nullable=False),
        sa.Column("optimizer", sa.String(length=32), nullable=False),
        sa.Column("max_evals", sa.BigInteger(), nullable=False),
        sa.Column("n_runs", sa.Integer(), nullable=False),
        sa.Column("seed", sa.BigInteger(), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("idempotency_key", sa.String(length=200), nullable=True),
        sa.Column("request_fingerprint", sa.String(length=64), nullable=False),
        sa.Column("selection_tolerance", sa.Float(), nullable=False),
        sa.Column("selection_rule", sa.String(length=32), nullable=False),
        sa.Column("preferred_run_index", sa.Integer(), nullable=True),
        sa.Column("summary", JSON, nullable=True),
        sa.Column("created_at", STAMP, nullable=False),
        sa.Column("updated_at", STAMP, nullable=False),
        sa.Column("cancel_requested_at", STAMP, nullable=True),
        sa.Column("finished_at", STAMP, nullable=True),
        sa.CheckConstraint(
            "status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')",
            name=op.f("ck_studies_status"),
        ),
        sa.CheckConstraint("n_runs >= 1", name=op.f("ck_studies_n_runs_positive")),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_studies")),
        sa.UniqueConstraint("idempotency_key", name=op.f("uq_studies_idempotency_key")),
    )
    op.create_index(op.f("ix_studies_problem_hash"), "studies", ["problem_hash"])
    op.create_index(op.f("ix_studies_optimizer"), "studies", ["optimizer"])
    op.create_index("ix_studies_structure_problem_hash", "studies", ["structure", "problem_hash"])
    op.create_index("ix_studies_status_created_at", "studies", ["status", "created_at"])

    op.create_table(
        "runs",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("study_id", sa.Integer(), nullable=False),
        sa.Column("run_index", sa.Integer(), nullable=False),
        sa.Column("seed", sa.BigInteger(), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("attempts", sa.Integer(), nullable=False),
        sa.Column("lease_owner", sa.String(length=200), nullable=True),
        sa.Column("lease_token", sa.String(length=36), nullable=True),
        sa.Column("lease_expires_at", STAMP, nullable=True),
        sa.Column("heartbeat_at", STAMP, nullable=True),
        sa.Column("progress_iteration", sa.Integer(), nullable=True),
        sa.Column("progress_nfev", sa.BigInteger(), nullable=True),
        sa.Column("progress_best_f", sa.Float(), nullable=True),
        sa.Column("gains", JSON, nullable=True),
        sa.Column("j", sa.Float(), nullable=True),
        sa.Column("nfev", sa.BigInteger(), nullable=True),
        sa.Column("nit", sa.Integer(), nullable=True),
        sa.Column("stable", sa.Boolean(), nullable=True),
        sa.Column("message", sa.Text(), nullable=True),
        sa.Column("optimizer_config", JSON, nullable=True),
        sa.Column("metrics", JSON, nullable=True),
        sa.Column("stability", JSON, nullable=True),
        sa.Column("error", sa.Text(), nullable=True),
        sa.Column("created_at", STAMP, nullable=False),
        sa.Column("updated_at", STAMP, nullable=False),
        sa.Column("started_at", STAMP, nullable=True),
        sa.Column("finished_at", STAMP, nullable=True),
        sa.CheckConstraint(
            "status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled', 'dead')",
            name=op.f("ck_runs_status"),
        ),
        sa.CheckConstraint("attempts >= 0", name=op.f("ck_runs_attempts_non_negative")),
        sa.ForeignKeyConstraint(
            ["study_id"],
            ["studies.id"],
            name=op.f("fk_runs_study_id_studies"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_runs")),
        sa.UniqueConstraint("study_id", "run_index", name=op.f("uq_runs_study_id_run_index")),
    )
    op.create_index("ix_runs_status_id", "runs", ["status", "id"])
    op.create_index("ix_runs_status_lease_expires_at", "runs", ["status", "lease_expires_at"])

    op.create_table(
        "run_history",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("run_id", sa.Integer(), nullable=False),
        sa.Column("iteration", sa.Integer(), nullable=False),
        sa.Column("nfev", sa.BigInteger(), nullable=False),
        sa.Column("best_f", sa.Float(), nullable=False),
        sa.ForeignKeyConstraint(
            ["run_id"],
            ["runs.id"],
            name=op.f("fk_run_history_run_id_runs"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_run_history")),
        sa.UniqueConstraint("run_id", "iteration", name=op.f("uq_run_history_run_id_iteration")),
    )


def downgrade() -> None:
    """Drop the three tables (all data is lost)."""
    op.drop_table("run_history")
    op.drop_index("ix_runs_status_lease_expires_at", table_name="runs")
    op.drop_index("ix_runs_status_id", table_name="runs")
    op.drop_table("runs")
    op.drop_index("ix_studies_status_created_at", table_name="studies")
    op.drop_index("ix_studies_structure_problem_hash", table_name="studies")
    op.drop_index(op.f("ix_studies_optimizer"), table_name="studies")
    op.drop_index(op.f("ix_studies_problem_hash"), table_name="studies")
    op.drop_table("studies")
