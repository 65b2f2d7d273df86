"""How many threads one engine call may use: the ``DRIVETUNE_ENGINE_THREADS`` setting.

The engine is pure and takes the count as a parameter (``Problem.evaluate(X, threads=...)``);
the layers that call it resolve it here. When the variable is unset, each caller passes its own
default: all cores for the CLI and the API's synchronous analysis routes, 1 inside queue
workers (they scale by processes, one core each). Read at each call, so a test or an operator
can change it at any time.

The setting's pydantic model lives in :mod:`drivetune.jobs.thread_settings` and loads on the
first call of :func:`engine_threads`: ``drivetune objective --threads N`` starts without pydantic.
Both take the bound from :mod:`drivetune.jobs.thread_limit`, so neither imports the other back.
"""

from __future__ import annotations

import os


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity where the OS reports one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def engine_threads(default: int | None = None) -> int:
    """The thread count for an engine call.

    Parameters
    ----------
    default
        Used when ``DRIVETUNE_ENGINE_THREADS`` is unset; ``None`` means all available cores.

    Raises
    ------
    pydantic.ValidationError
        (a ``ValueError``) when the variable is not a whole number in ``[1, 1024]``.
    """
    configured = None
    if any(name.upper() == "DRIVETUNE_ENGINE_THREADS" for name in os.environ):  # as pydantic
        from drivetune.jobs.thread_settings import EngineThreadSettings

        configured = EngineThreadSettings().engine_threads
    if configured is not None:
        return configured
    return available_cores() if default is None else default
