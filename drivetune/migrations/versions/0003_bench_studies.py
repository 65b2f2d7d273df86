"""Bench studies and their trials (issue 20).

Revision ID: 0003_bench_studies
Revises: 0002_reproductions
Create Date: 2026-12-20
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "0003_bench_studies"
down_revision: str | None = "0002_reproductions"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

JSON = sa.JSON().with_variant(postgresql.JSONB(), "postgresql")
STAMP = sa.DateTime(timezone=True)


def upgrade() -> None:
    """Create ``bench_studies`` and ``bench_trials``."""
    op.create_table(
        "bench_studies",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("problem", JSON, nullable=False),
        sa.Column("experiment", JSON, nullable=False),
        sa.Column("limits", JSON, nullable=False),
        sa.Column("max_experiments", sa.Integer(), nullable=False),
        sa.Column("seed", sa.BigInteger(), nullable=False),
        sa.Column("token_hash", sa.String(length=64), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("reason", sa.Text(), nullable=True),
        sa.Column("policy_state", JSON, nullable=False),
        sa.Column("recommendation", JSON, nullable=True),
        sa.Column("created_at", STAMP, nullable=False),
        sa.Column("updated_at", STAMP, nullable=False),
        sa.Column("finished_at", STAMP, nullable=True),
        sa.CheckConstraint("status IN ('running', 'done')", name=op.f("ck_bench_studies_status")),
        sa.CheckConstraint(
            "max_experiments >= 1", name=op.f("ck_bench_studies_max_experiments_positive")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_bench_studies")),
    )
    op.create_table(
        "bench_trials",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("study_id", sa.Integer(), nullable=False),
        sa.Column("position", sa.Integer(), nullable=False),
        sa.Column("kind", sa.String(length=16), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("gains", JSON, nullable=False),
        sa.Column("experiment", JSON, nullable=False),
        sa.Column("predicted", JSON, nullable=False),
        sa.Column("refusal", sa.Text(), nullable=True),
        sa.Column("attempts", sa.Integer(), nullable=False),
        sa.Column("lease_owner", sa.String(length=200), nullable=True),
        sa.Column("lease_token", sa.String(length=36), nullable=True),
        sa.Column("lease_expires_at", STAMP, nullable=True),
        sa.Column("measured", JSON, nullable=True),
        sa.Column("traces_sha256", sa.String(length=64), nullable=True),
        sa.Column("traces", JSON, nullable=True),
        sa.Column("error", sa.Text(), nullable=True),
        sa.Column("created_at", STAMP, nullable=False),
        sa.Column("updated_at", STAMP, nullable=False),
        sa.Column("finished_at", STAMP, nullable=True),
        sa.CheckConstraint(
            "status IN ('pending', 'leased', 'measured', 'unsafe', 'refused', 'abandoned')",
            name=op.f("ck_bench_trials_status"),
        ),
        sa.CheckConstraint(
            "kind IN ('identification', 'tuning', 'verification')",
            name=op.f("ck_bench_trials_kind"),
        ),
        sa.ForeignKeyConstraint(
            ["study_id"],
            ["bench_studies.id"],
            name=op.f("fk_bench_trials_study_id_bench_studies"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_bench_trials")),
        sa.UniqueConstraint("study_id", "position", name=op.f("uq_bench_trials_study_id_position")),
    )
    op.create_index("ix_bench_trials_study_id_status", "bench_trials", ["study_id", "status"])


def downgrade() -> None:
    """Drop both tables (the stored bench studies are lost)."""
    op.drop_index("ix_bench_trials_study_id_status", table_name="bench_trials")
    op.drop_table("bench_trials")
    op.drop_table("bench_studies")
