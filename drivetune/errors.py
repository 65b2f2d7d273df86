"""The base of every error that names a bad input field (no dependencies: any layer imports it).

:class:`FieldError` is a ``ValueError`` built from its data, the field's path and what is wrong
with it; its message is ``"<field>: <detail>"`` (the detail alone when no field applies). A caller
that nests the input (the service puts a problem under ``problem.``) relocates the field with
:meth:`~FieldError.located`, which returns a new error of the same class.
"""

from __future__ import annotations

from typing import Self

__all__ = ["FieldError"]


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
