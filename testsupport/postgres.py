"""Where the tests' and benchmarks' PostgreSQL is (``DRIVETUNE_TEST_POSTGRES_URL``)."""

from __future__ import annotations

import os

DEFAULT_POSTGRES_URL = "postgresql+psycopg://postgres@127.0.0.1:5432/test"


def postgres_base_url() -> str:
    """The PostgreSQL URL the tests use (without a schema)."""
    return os.environ.get("DRIVETUNE_TEST_POSTGRES_URL", DEFAULT_POSTGRES_URL)
