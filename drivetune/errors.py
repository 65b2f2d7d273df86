"""The base of every error that names a bad input field (no dependencies: any layer imports it).

:class:`FieldError` is a ``ValueError`` built from its data, the field's path and what is wrong
with it; its message is ``"<field>: <detail>"`` (the detail alone when no field applies), each
cut to :data:`MAX_FIELD_TEXT` and :data:`MAX_DETAIL_TEXT` characters (a huge bad value echoed in
a message is shortened, and says how long it was). A caller that nests the input (the service
puts a problem under ``problem.``) relocates the field with :meth:`~FieldError.located`, which
returns a new error of the same class.
"""

from __future__ import annotations

from typing import Self

__all__ = ["MAX_DETAIL_TEXT", "MAX_FIELD_TEXT", "FieldError"]

MAX_FIELD_TEXT = 200
"""Longest field path an error carries (a key of 5,000 characters is cut, and says so)."""
MAX_DETAIL_TEXT = 1000
"""Longest detail an error carries (a bad value echoed in it is cut, and says so)."""


def _shortened(text: str, limit: int) -> str:
    """``text``, or its start and how long it was when longer than ``limit`` (the result is at
    most ``limit`` long, so shortening it again changes nothing)."""
    if len(text) <= limit:
        return text
    suffix = f"… (cut from {len(text)} characters)"
    return text[: limit - len(suffix)] + suffix


class FieldError(ValueError):
    """Bad input, naming the offending field.

    Parameters
    ----------
    field
        The field's dotted path (``"plant.T1"``, ``"optimizer.config.population"``); ``""`` when
        the error is about the input as a whole.
    detail
        What is wrong with it, a sentence without the field.
    """

    def __init__(self, field: str, detail: str) -> None:
        field, detail = _shortened(field, MAX_FIELD_TEXT), _shortened(detail, MAX_DETAIL_TEXT)
        super().__init__(f"{field}: {detail}" if field else detail)
        self.field: str = field
        self.detail: str = detail

    def __reduce__(self) -> tuple[type[Self], tuple[str, str]]:
        # Rebuilt from the data (the default would pass the message as the only argument),
        # so the error survives pickling across a process pool.
        return type(self), (self.field, self.detail)

    def located(self, prefix: str) -> Self:
        """The same error, as a new one of its class, with its field under ``prefix``
        (``"problem."``: ``plant.T1`` becomes ``problem.plant.T1``, no field ``problem``)."""
        return type(self)(
            f"{prefix}{self.field}" if self.field else prefix.rstrip("."), self.detail
        )
