"""The ``DRIVETUNE_ENGINE_THREADS`` setting as a pydantic model (read by
:func:`drivetune.jobs.threads.engine_threads`)."""

from __future__ import annotations

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from drivetune.jobs.thread_limit import MAX_ENGINE_THREADS


class EngineThreadSettings(BaseSettings):
    """Threads of the engine.

    Attributes
    ----------
    engine_threads
        Threads per engine call (``DRIVETUNE_ENGINE_THREADS``); unset: the caller's default
        (every core for the CLI and the API, 1 in queue workers).
    """

    model_config = SettingsConfigDict(env_prefix="DRIVETUNE_", extra="ignore")

    engine_threads: int | None = Field(default=None, ge=1, le=MAX_ENGINE_THREADS)
