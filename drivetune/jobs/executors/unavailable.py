"""The error of an executor that cannot be used here (its own module: the package and the Dask
executor both raise it, and the package loads the executor only on demand)."""

from __future__ import annotations

from drivetune.jobs.errors import JobsError


class ExecutorUnavailable(JobsError, ValueError):
    """An executor cannot be used here: its extra is missing or its cluster is unreachable."""
