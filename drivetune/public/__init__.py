"""drivetune's Python API: tune, simulate, compare and export from a notebook or a script.

A thin layer over the packages the CLI and the service use (the jobs runner, the study summary,
:mod:`drivetune.reports.stats`, :mod:`drivetune.export`, :mod:`drivetune.client`), re-exported
lazily from :mod:`drivetune` itself: ``drivetune.tune``, ``drivetune.Problem``,
``drivetune.simulate``, ``drivetune.compare``, ``drivetune.export``, ``drivetune.Client``. It sits
on top of the layering (it may import service, reports, jobs, export and engine; nothing imports
it).
"""

from __future__ import annotations

from drivetune.public.comparison import Comparison, compare
from drivetune.public.exporting import ControllerExport, export
from drivetune.public.problem import InvalidProblem, Problem, ProblemLike, as_problem
from drivetune.public.service_client import ApiError, Client
from drivetune.public.simulation import simulate
from drivetune.public.tuning import TunedRun, TuneResult, tune

__all__ = [
    "ApiError",
    "Client",
    "Comparison",
    "ControllerExport",
    "InvalidProblem",
    "Problem",
    "ProblemLike",
    "TuneResult",
    "TunedRun",
    "as_problem",
    "compare",
    "export",
    "simulate",
    "tune",
]
