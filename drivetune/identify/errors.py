"""The identification's error root (a ``FieldError``: it names the bad input)."""

from __future__ import annotations

from drivetune.errors import FieldError


class IdentificationError(FieldError):
    """Traces or settings the fit cannot use; the message starts with the field."""
