"""Settings of the jobs layer, read from ``DRIVETUNE_*`` environment variables.

Nothing is read at import time: :func:`get_settings` builds the settings on first use and caches
them, so a test or an operator can set ``DRIVETUNE_LEASE_SECONDS=2`` (and the like) before the
first call, or call ``get_settings.cache_clear()`` after changing the environment.
"""

from __future__ import annotations

from functools import lru_cache

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

DEFAULT_DATABASE_URL = "sqlite:///./data/drivetune.sqlite"

# The hard limits of a study, written once: the operator's DRIVETUNE_MAX_* cannot exceed them,
# the spec's fields enforce them, and a stored study is re-checked against them alone.
HARD_MAX_RUNS = 10_000
"""Most runs a study can have."""
HARD_MAX_EVALS = 1_000_000_000
"""Most objective evaluations one run can have."""
HARD_MAX_TOTAL_EVALS = 100_000_000_000
"""Most evaluations a whole study (runs × max_evals) can have."""
HARD_MAX_TOTAL_SAMPLES = 10**15
"""Most simulated samples a whole study (runs × max_evals × samples per evaluation) can have."""
MAX_BENCH_EXPERIMENTS = 1_000
"""Most experiments a bench study may ask for."""


class JobSettings(BaseSettings):
    """Database location, lease timing and the size limits of a study.

    Attributes
    ----------
    database_url
        SQLAlchemy URL of the study database (``DRIVETUNE_DATABASE_URL``). SQLite file by
        default; ``postgresql+psycopg://…`` for many hosts.
    lease_seconds
        How long a claimed run belongs to its worker without a heartbeat.
    heartbeat_seconds
        How often a running worker renews its lease (from the optimiser callback); must be
        shorter than the lease.
    lease_check_seconds
        Least time between two lease checks (cheap reads) between heartbeats. A cancelled study
        or a lost lease stops a run at the first optimiser iteration after at most this long;
        0 checks at every iteration.
    bench_lease_seconds
        How long a bench client holds a bench trial without an ``extend`` (a bench experiment,
        its set-up included, must fit, or be extended).
    bench_model_budget
        Evaluations of the model's ``auto`` tuning when a bench study is created.
    bench_max_model_samples
        Limit of a bench study's model tuning: evaluations × samples per evaluation (the
        problem's horizon at both inertias); the tuning runs in the request, so this bounds a
        creation's time (the default study problem at the default budget is 2.4·10⁷).
    max_attempts
        Claims a run may use up (lease expiries) before it is marked ``dead``.
    poll_seconds
        How long an idle worker sleeps between claim attempts.
    sqlite_busy_timeout_seconds
        How long a SQLite connection waits for the write lock before giving up.
    db_retry_seconds
        Longest wait between two attempts to reach a database that is unavailable (the wait
        starts at 0.1 s and doubles per failed attempt); a worker waits out an outage of any
        length.
    max_runs, max_evals, max_total_evals
        Limits of a submitted study: runs, evaluations per run, runs × evaluations.
    max_total_samples
        Limit of a submitted study's simulated samples: runs × evaluations × samples per
        evaluation (the horizon's samples at both inertias; 8,000 for the default scenario, so
        the default equals ``max_total_evals`` studies of the default scenario). A long horizon
        or a short Ts makes each evaluation dearer, and this is what bounds the work.
    """

    model_config = SettingsConfigDict(env_prefix="DRIVETUNE_", extra="ignore")

    database_url: str = DEFAULT_DATABASE_URL
    lease_seconds: float = Field(default=60.0, gt=0.0, le=86_400.0)
    heartbeat_seconds: float = Field(default=5.0, gt=0.0, le=3_600.0)
    lease_check_seconds: float = Field(default=0.1, ge=0.0, le=60.0)
    bench_lease_seconds: float = Field(default=300.0, gt=0.0, le=86_400.0)
    bench_model_budget: int = Field(default=3_000, ge=1, le=1_000_000)
    bench_max_model_samples: int = Field(default=100_000_000, ge=1, le=10**12)
    max_attempts: int = Field(default=3, ge=1, le=100)
    poll_seconds: float = Field(default=1.0, gt=0.0, le=600.0)
    sqlite_busy_timeout_seconds: float = Field(default=30.0, gt=0.0, le=3_600.0)
    db_retry_seconds: float = Field(default=5.0, gt=0.0, le=600.0)
    max_runs: int = Field(default=100, ge=1, le=HARD_MAX_RUNS)
    max_evals: int = Field(default=1_000_000, ge=1, le=HARD_MAX_EVALS)
    max_total_evals: int = Field(default=10_000_000, ge=1, le=HARD_MAX_TOTAL_EVALS)
    max_total_samples: int = Field(default=80_000_000_000, ge=1, le=HARD_MAX_TOTAL_SAMPLES)

    # A pydantic validator raises ValueError (pydantic's protocol; the ValidationError carries
    # the field's location as data), so the spec's and the settings' validators do too.
    @model_validator(mode="after")
    def _heartbeat_inside_lease(self) -> JobSettings:
        if self.heartbeat_seconds >= self.lease_seconds:
            raise ValueError(
                "heartbeat_seconds must be shorter than lease_seconds "
                f"(got {self.heartbeat_seconds} >= {self.lease_seconds})"
            )
        return self


@lru_cache(maxsize=1)
def get_settings() -> JobSettings:
    """Return the process-wide settings, reading the environment on the first call only.

    Returns
    -------
    JobSettings
        The cached settings.
    """
    return JobSettings()
