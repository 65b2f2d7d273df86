"""Numbers as source literals that parse back to exactly the value meant."""

from __future__ import annotations

from typing import Literal

import numpy as np

from drivetune.export.errors import ExportError

Real = Literal["float", "double"]
REALS: tuple[Real, ...] = ("double", "float")


def check_real(real: str) -> Real:
    """Return ``real`` if it is ``"float"`` or ``"double"``; raise naming the field otherwise."""
    if real not in REALS:
        raise ExportError("float", f"must be 'float' or 'double', got {real!r}")
    return real


def c_literal(value: float, real: Real) -> str:
    """A C literal of ``value`` in ``real`` arithmetic.

    ``double``: Python's shortest round-trip repr (C's correctly rounded parse gives the same
    double). ``float``: the shortest decimal that round-trips the float32 nearest ``value``,
    with the ``f`` suffix, so the compiler parses it straight to that float (no double rounding).
    """
    if real == "double":
        return repr(float(value))
    text = str(np.float32(value))
    if not any(c in text for c in ".en"):  # pragma: no cover - numpy always prints a point
        text += ".0"
    return text + "f"
