"""Where a worker computes its runs: in its own process (``local``) or on a Dask cluster.

Either way the worker claims runs from the database, keeps their leases and writes their results
through the fenced queue calls (:mod:`drivetune.jobs.worker`); only the computation of
:func:`drivetune.jobs.runner.execute_run` moves. The Dask executor
(:mod:`drivetune.jobs.executors.dask`) needs the optional extra ``drivetune[dask]`` and is
imported only when asked for, through :func:`load_dask`.
"""

from __future__ import annotations

from types import ModuleType

from drivetune.jobs.executors.unavailable import ExecutorUnavailable

__all__ = ["EXECUTORS", "ExecutorUnavailable", "load_dask"]

EXECUTORS: tuple[str, ...] = ("local", "dask")
"""Names accepted by ``drivetune worker --executor``."""


def load_dask() -> ModuleType:
    """Import the Dask executor module (and with it ``distributed``).

    Returns
    -------
    ModuleType
        :mod:`drivetune.jobs.executors.dask`.

    Raises
    ------
    ExecutorUnavailable
        When ``dask.distributed`` is not installed.
    """
    try:
        import distributed  # noqa: F401
    except ImportError as exc:
        raise ExecutorUnavailable(
            f"--executor dask needs the dask extra (pip install 'drivetune[dask]'): {exc}"
        ) from None
    from drivetune.jobs.executors import dask

    return dask
