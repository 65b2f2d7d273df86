"""From tuned gains to firmware: the discrete controller and observer as JSON, C99 or Python.

A pure library on top of :mod:`drivetune.engine` (no database, HTTP or environment):
:func:`describe_controller` takes every coefficient from the engine's own discretisation,
:func:`render` prints it in one format, and :mod:`.verify` runs an export in closed loop with
the engine's exact plant and compares it with :func:`drivetune.engine.simulate`.
"""

from __future__ import annotations

from typing import Literal

from drivetune.export.description import (
    CITATION,
    ControllerDescription,
    ObserverCoefficients,
    StateVariable,
    describe_controller,
)
from drivetune.export.errors import ExportError
from drivetune.export.numbers import REALS, Real, check_real
from drivetune.export.render_c import render_c
from drivetune.export.render_json import controller_document, render_json
from drivetune.export.render_python import render_python

Format = Literal["json", "c", "python"]
FORMATS: tuple[Format, ...] = ("json", "c", "python")


def render(description: ControllerDescription, fmt: str, real: str = "double") -> dict[str, str]:
    """The files of one export format by name (``c``: a header and a source).

    ``real`` (``"float"`` or ``"double"``) is the C arithmetic; the JSON and Python renderings
    always carry the exact doubles.
    """
    check_real(real)
    if fmt == "json":
        return render_json(description)
    if fmt == "c":
        return render_c(description, real)
    if fmt == "python":
        return render_python(description)
    raise ExportError(f"format: must be one of {', '.join(FORMATS)}, got {fmt!r}")


__all__ = [
    "CITATION",
    "FORMATS",
    "REALS",
    "ControllerDescription",
    "ExportError",
    "Format",
    "ObserverCoefficients",
    "Real",
    "StateVariable",
    "controller_document",
    "describe_controller",
    "render",
]

# ``drivetune.export(result)`` is the Python API's export (drivetune.public.exporting.export):
# this package's module object is callable as that function (drivetune/callable_module.py).
from drivetune.callable_module import make_callable  # noqa: E402

make_callable(__name__, "drivetune.public.exporting:export")
