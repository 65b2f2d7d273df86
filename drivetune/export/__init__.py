"""From tuned gains to firmware: the discrete controller and observer as JSON, C99 or Python.

A pure library on top of :mod:`drivetune.engine` (no database, HTTP or environment):
:func:`describe_controller` takes every coefficient from the engine's own discretisation,
:func:`render` prints it in one format, and :mod:`.verify` runs an export in closed loop with
the engine's exact plant and compares it with :func:`drivetune.engine.simulate`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Literal

from drivetune.export.archive import zip_files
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
from drivetune.export.render_fmu import FMU_SUFFIX, MODEL_IDENTIFIER, render_fmu
from drivetune.export.render_json import controller_document, render_json
from drivetune.export.render_python import render_python

Format = Literal["json", "c", "python", "fmu"]
FORMATS: tuple[Format, ...] = ("json", "c", "python", "fmu")
#: The file name of an FMU export (the FMU's model identifier).
FMU_FILE = MODEL_IDENTIFIER + FMU_SUFFIX


def render(description: ControllerDescription, fmt: str, real: str = "double") -> dict[str, str]:
    """The files of one export format by name (``c``: a header and a source; ``fmu``: the
    FMU's files by archive path, packed by :func:`fmu_archive`).

    ``real`` (``"float"`` or ``"double"``) is the C arithmetic; the JSON, Python and FMU
    renderings always carry the exact doubles.
    """
    check_real(real)
    known = check_format(fmt)
    if known == "json":
        return render_json(description)
    if known == "c":
        return render_c(description, real)
    if known == "python":
        return render_python(description)
    if real != "double":  # the FMU
        raise ExportError("float", "the FMU computes in double (fmi2Real) only")
    return render_fmu(description)


def check_format(fmt: str) -> Format:
    """Return ``fmt`` if it is one of :data:`FORMATS`; raise naming ``format`` otherwise."""
    for known in FORMATS:
        if fmt == known:
            return known
    raise ExportError("format", f"must be one of {', '.join(FORMATS)}, got {fmt!r}")


def write_files(out: Path, files: Mapping[str, str], fmt: str) -> list[Path]:
    """Write the files :func:`render` gave for ``fmt`` into ``out`` (created if missing): an
    FMU as its one archive, :data:`FMU_FILE`; the other formats file by file. Return the paths.

    Raises
    ------
    OSError
        When ``out`` cannot be written.
    """
    out.mkdir(parents=True, exist_ok=True)
    if fmt == "fmu":  # one archive: modelDescription.xml and sources/
        archive = out / FMU_FILE
        archive.write_bytes(zip_files(files))
        return [archive]
    paths = [out / name for name in files]
    for path, text in zip(paths, files.values(), strict=True):
        path.write_text(text, encoding="utf-8")
    return paths


def checked_by(fmt: str, real: Real) -> tuple[tuple[str, Real], ...]:
    """The implementations that verify an export of ``fmt`` (:func:`drivetune.export.verify.
    verify`): C compiled in its arithmetic, the FMU's sources built by fmpy and stepped as an FMI
    master would, JSON and Python through the Python reference (its literals are the JSON's
    numbers)."""
    if fmt == "c":
        return (("c", real),)
    if fmt == "fmu":
        return (("fmu", "double"),)
    return (("python", "double"),)


def fmu_archive(description: ControllerDescription) -> bytes:
    """The FMI 2.0 co-simulation FMU (a zip: ``modelDescription.xml``, ``sources/``) as bytes;
    the same controller gives the same bytes."""
    return zip_files(render_fmu(description))


__all__ = [
    "CITATION",
    "FMU_FILE",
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
    "check_format",
    "checked_by",
    "fmu_archive",
    "render",
    "write_files",
]

# ``drivetune.export(result)`` is the Python API's export (drivetune.public.exporting.export):
# this package's module object is callable as that function (drivetune/callable_module.py).
from drivetune.callable_module import make_callable  # noqa: E402

make_callable(__name__, "drivetune.public.exporting:export")
