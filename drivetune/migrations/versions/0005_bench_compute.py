"""A bench study's computation (model tuning, calibration) as a unit of work a worker leases.

Revision ID: 0005_bench_compute
Revises: 0004_run_fronts
Create Date: 2026-12-20
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0005_bench_compute"
down_revision: str | None = "0004_run_fronts"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

STAMP = sa.DateTime(timezone=True)


def upgrade() -> None:
    """Add ``bench_studies.compute`` (the pending computation, NULL for none) and its lease."""
    # plain ADD COLUMN (no batch copy: ``bench_trials`` hangs on the table by a foreign key)
    op.add_column("bench_studies", sa.Column("compute", sa.String(length=16), nullable=True))
    op.add_column("bench_studies", sa.Column("compute_owner", sa.String(length=200), nullable=True))
    op.add_column("bench_studies", sa.Column("compute_token", sa.String(length=36), nullable=True))
    op.add_column("bench_studies", sa.Column("compute_expires_at", STAMP, nullable=True))
    op.add_column(
        "bench_studies",
        sa.Column("compute_attempts", sa.Integer(), nullable=False, server_default="0"),
    )


def downgrade() -> None:
    """Drop the columns (a pending computation is lost)."""
    for name in (
        "compute_attempts",
        "compute_expires_at",
        "compute_token",
        "compute_owner",
        "compute",
    ):
        op.drop_column("bench_studies", name)
