"""drivetune: tune PI + torsional-feedback speed controllers of two-mass drives.

The Python API (:mod:`drivetune.public`), resolved lazily so ``import drivetune`` loads neither
numba nor the web stack::

    import drivetune

    result = drivetune.tune({"structure": 1}, optimizer="auto", runs=12, budget=1000, seed=0)
    result.preferred_gains
    result.plot_responses()
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

if TYPE_CHECKING:
    from drivetune.public import (
        ApiError,
        Client,
        Comparison,
        ControllerExport,
        InvalidProblem,
        Problem,
        TunedRun,
        TuneResult,
        compare,
        simulate,
        tune,
    )

__all__ = [
    "ApiError",
    "Client",
    "Comparison",
    "ControllerExport",
    "InvalidProblem",
    "Problem",
    "TuneResult",
    "TunedRun",
    "compare",
    "export",
    "simulate",
    "tune",
]


def __getattr__(name: str) -> Any:
    if name not in __all__:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    if name == "export":  # the export package, callable as drivetune.public.export
        return importlib.import_module("drivetune.export")
    value = getattr(importlib.import_module("drivetune.public"), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
