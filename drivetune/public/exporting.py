"""``drivetune.export``: a tuned controller as the files a drive's firmware needs.

What ``drivetune export`` writes (docs/export.md): the discrete controller and observer of one
gain set as JSON, C99 (header and source, ``double`` or ``float``) or dependency-free Python, and
its closed-loop verification against the engine.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from drivetune.public.problem import ProblemLike, as_problem
from drivetune.public.tuning import TunedRun, TuneResult

if TYPE_CHECKING:
    from drivetune.export import ControllerDescription
    from drivetune.export.verify import Verification

__all__ = ["ControllerExport", "export"]


@dataclass(frozen=True)
class ControllerExport:
    """The files of one exported controller, and its description.

    Attributes
    ----------
    description : drivetune.export.ControllerDescription
        Every coefficient, the state and the order of operations.
    format : str
        ``json``, ``c``, ``python`` or ``fmu``.
    real : str
        The C arithmetic, ``double`` or ``float``.
    files : dict
        File name → text (``c``: ``drivetune_ctrl.h`` and ``drivetune_ctrl.c``).
    """

    description: ControllerDescription
    format: str
    real: str
    files: dict[str, str]

    def write(self, directory: str | os.PathLike[str]) -> list[Path]:
        """Write the files into ``directory`` (created if missing), as ``drivetune export``
        does (an FMU as its one archive, ``drivetune_ctrl.fmu``); return their paths."""
        from drivetune.export import write_files

        return write_files(Path(directory), self.files, self.format)

    def verify(self, noise_sigma: float = 0.0) -> Verification:
        """Run the export in closed loop with the engine's exact plant and compare the signals.

        C is compiled with the system's ``cc``, an FMU's sources are built by fmpy and stepped as
        an FMI master would; the JSON and Python formats are checked through the Python reference
        (its literals are the JSON's numbers). ``passed`` and ``lines()`` of the result tell the
        agreement at T2n and 3.6·T2n.
        """
        from drivetune.export import checked_by
        from drivetune.export.numbers import check_real
        from drivetune.export.verify import verify

        implementations = checked_by(self.format, check_real(self.real))
        return verify(self.description, implementations=implementations, noise_sigma=noise_sigma)


def export(
    source: TuneResult | TunedRun | Mapping[str, float],
    *,
    format: str = "c",
    real: str | None = None,
    problem: ProblemLike | None = None,
    run: int | None = None,
    Ts: float | None = None,
) -> ControllerExport:
    """Export a tuned controller for a drive.

    Parameters
    ----------
    source : TuneResult, TunedRun or mapping
        A tuning result (its preferred run, or ``run``), one of its runs, or gains by name.
    format : str
        ``c`` (C99 header and source), ``json``, ``python`` or ``fmu`` (an FMI 2.0
        co-simulation FMU; :meth:`ControllerExport.write` packs it as ``drivetune_ctrl.fmu``).
    real : str, optional
        The C arithmetic, ``double`` (the default) or ``float``; only with ``format="c"`` (the
        other exports are in double).
    problem : Problem, dict or path, optional
        The problem the gains were tuned on; needed with a run or gains (a result knows its own).
    run : int, optional
        With a result: the index of the run to export (from 0) instead of the preferred run.
    Ts : float, optional
        The drive's sample time in seconds; default the problem's.

    Returns
    -------
    ControllerExport

    Raises
    ------
    ValueError
        For gains outside the engine's limits, a bad format, ``real`` or ``Ts``.
    """
    from drivetune.export import ExportError, check_format, describe_controller, render
    from drivetune.export.numbers import check_real

    if real is not None and check_format(format) != "c":  # as drivetune export's --float
        raise ExportError("real", "only with format 'c' (the other exports are in double)")
    try:
        arithmetic = check_real("double" if real is None else real)
    except ExportError as exc:
        raise ExportError("real", exc.detail) from None
    if not isinstance(source, TuneResult | TunedRun | Mapping):
        kind = type(source).__name__
        raise ExportError("source", f"a TuneResult, a TunedRun or gains by name, got {kind}")
    if isinstance(source, TuneResult):
        chosen = source.run(run) if run is not None else source.preferred or source.best
        tuned_on = as_problem(problem) if problem is not None else source.problem
        gains = chosen.gains
        provenance = {"optimizer": source.optimizer, "run": chosen.index + 1}
        if source.study_id is not None:
            provenance["study"] = source.study_id
    else:
        if problem is None:
            raise ValueError("problem: needed to export a run or gains (the problem tuned on)")
        if run is not None:
            raise ValueError("run: only with a TuneResult")
        tuned_on = as_problem(problem)
        gains = source.gains if isinstance(source, TunedRun) else dict(source)
        provenance = {}
    description = describe_controller(
        tuned_on.structure,
        gains,
        problem=tuned_on.engine_problem(),
        Ts=Ts,
        source=provenance,
    )
    return ControllerExport(
        description=description,
        format=format,
        real=arithmetic,
        files=render(description, format, arithmetic),
    )
