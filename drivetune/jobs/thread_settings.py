"""The ``DRIVETUNE_ENGINE_THREADS`` setting as a pydantic model (read by
:func:`drivetune.jobs.threads.engine_threads`)."""

from __future__ import annotations

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from drivetune.jobs.threads import MAX_ENGINE_THREADS


class EngineThreadSettings(BaseSettings):
    """``engine_threads`` (``DRIVETUNE_ENGINE_THREADS``): threads per engine call; unset: the
    caller's default."""

    model_config = SettingsConfigDict(env_prefix="DRIVETUNE_", extra="ignore")

    engine_threads: int | None = Field(default=None, ge=1, le=MAX_ENGINE_THREADS)
