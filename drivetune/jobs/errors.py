"""The error root of the jobs layer."""

from __future__ import annotations

from drivetune.errors import FieldError


class JobsError(Exception):
    """Root of the errors raised by :mod:`drivetune.jobs`."""


class StudyNotFound(JobsError, LookupError):
    """No study has the requested id."""


class ReproductionNotFound(JobsError, LookupError):
    """No reproduction report (or no such figure of one) is stored."""


class IdempotencyConflict(JobsError, ValueError):
    """An idempotency key was reused with a different request body."""


class RunStopped(JobsError):
    """A run stopped early because its callback asked it to (lease lost, cancel, shutdown)."""


class DatabaseConfigurationError(JobsError, ValueError):
    """The database URL names something the server refuses (database, role, password, rights)."""


class DatabaseMissing(JobsError, ValueError):
    """A SQLite database file that a command would only use is not there (nothing is created)."""

    def __init__(self, path: str) -> None:
        super().__init__(f"no database at {path} (drivetune migrate --db URL creates one)")
        self.path = path


class RunNotFound(JobsError, LookupError):
    """No run has the requested id."""


class InvalidJobArgument(JobsError, FieldError):
    """A bad argument to the jobs layer (an owner name, an idempotency key, a run index, ...),
    naming it in :attr:`field`."""


class BenchStudyNotFound(JobsError, LookupError):
    """No bench study (or no such trial of one) has the requested id."""


class BenchTokenRejected(JobsError):
    """The bench token is missing or is not this study's."""


class LeaseConflict(JobsError):
    """A bench client acted on a trial it does not hold: the lease expired, is another
    client's, or the trial is already finished otherwise."""


class InvalidTraces(InvalidJobArgument):
    """A bench result whose traces cannot be scored (lengths, non-finite values, wrong Ts)."""
