"""Building and stepping FMI 2.0 co-simulation FMUs through fmpy, as an importing tool would.

:func:`build_binary` extracts an FMU and compiles its ``sources/`` with fmpy's own CMake project
(``fmpy/c-code``: its FMI headers, ``fmpy.build.create_cmake_settings``), the compiler's output
captured; :class:`CoSimulation` instantiates it with ``fmpy.fmi2.FMU2Slave``. fmpy (the ``fmu``
extra) and a C compiler are needed only here, and imported when first used.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from drivetune.export.render_fmu import VR_TORQUE, VR_W1_MEASURED, VR_W_REF


class FmuError(RuntimeError):
    """An FMU could not be read, built or stepped (a message naming what and why)."""


def _fmpy() -> Any:
    try:
        import fmpy
    except ImportError:  # pragma: no cover - fmpy is a test dependency
        raise FmuError(
            "fmpy: not installed (pip install 'drivetune[fmu]'); needed to build and step FMUs"
        ) from None
    return fmpy


def fmi_headers() -> Path:
    """The directory holding fmpy's ``fmi2Functions.h`` (BSD-2-Clause, the Modelica
    Association's standard headers)."""
    return Path(_fmpy().__file__).parent / "c-code"


def validate(path: Path) -> list[str]:
    """fmpy's validation of an FMU (its ``modelDescription.xml`` against the FMI schema and
    rules): the problems found, empty when it validates."""
    from fmpy.validation import validate_fmu

    return [str(problem) for problem in validate_fmu(str(path))]


def _cmake() -> str:
    # fmpy depends on the `cmake` package, whose executable sits beside this interpreter
    found = shutil.which("cmake", path=os.pathsep.join([str(Path(sys.executable).parent),
                                                        os.environ.get("PATH", "")]))  # fmt: skip
    if found is None:
        raise FmuError("cmake: not found (fmpy's build needs it; pip install 'drivetune[fmu]')")
    return found


def build_binary(fmu: Path, workdir: Path) -> Path:
    """Extract ``fmu`` into ``workdir`` and compile its sources for this platform (if it ships
    no binary for it); the extracted directory.

    Raises
    ------
    FmuError
        When the FMU cannot be read or its sources do not build (with the compiler's output).
    """
    fmpy = _fmpy()
    from fmpy.build import create_cmake_settings

    unzipdir = workdir / "fmu"
    try:
        fmpy.extract(str(fmu), str(unzipdir))
        description = fmpy.read_model_description(str(unzipdir))
    except Exception as exc:  # fmpy raises bare Exceptions for malformed archives
        raise FmuError(f"{fmu.name}: not a readable FMU: {exc}") from None
    if description.coSimulation is None:
        raise FmuError(f"{fmu.name}: not a co-simulation FMU")
    identifier = description.coSimulation.modelIdentifier
    binary = unzipdir / "binaries" / fmpy.platform / f"{identifier}{fmpy.sharedLibraryExtension}"
    if binary.exists():
        return unzipdir
    if not (unzipdir / "sources").is_dir():
        raise FmuError(f"{fmu.name}: has neither a {fmpy.platform} binary nor sources")
    build = workdir / "build"
    build.mkdir()
    create_cmake_settings(unzipdir, build)
    cmake = _cmake()
    for command in (
        [cmake, "-S", str(fmi_headers()), "-B", str(build)],
        [cmake, "--build", str(build), "--target", "install", "--config", "Release"],
    ):
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise FmuError(f"{fmu.name}: its sources do not build:\n{done.stdout}{done.stderr}")
    return unzipdir


class CoSimulation:
    """One instance of a built co-simulation FMU (``fmpy.fmi2.FMU2Slave``), by variable name."""

    def __init__(
        self,
        unzipdir: Path,
        instance_name: str,
        *,
        parameters: Mapping[str, float] | None = None,
        start_time: float = 0.0,
    ) -> None:
        fmpy = _fmpy()
        from fmpy.fmi2 import FMU2Slave

        description = fmpy.read_model_description(str(unzipdir))
        self.variables = {v.name: v for v in description.modelVariables}
        experiment = description.defaultExperiment
        #: The FMU's default communication step (s), when it states one.
        self.step_size = float(experiment.stepSize) if experiment and experiment.stepSize else None
        self._slave = FMU2Slave(
            guid=description.guid,
            unzipDirectory=str(unzipdir),
            modelIdentifier=description.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        self._slave.instantiate()
        self._live = True
        try:
            self._slave.setupExperiment(startTime=start_time)
            self._slave.enterInitializationMode()
            for name, value in (parameters or {}).items():
                self._slave.setReal([self.reference(name, "parameter")], [float(value)])
            self._slave.exitInitializationMode()
        except Exception:
            self.close()
            raise

    def reference(self, name: str, role: str) -> int:
        """The value reference of Real variable ``name``; ``role`` names it in the error."""
        variable = self.variables.get(name)
        if variable is None or variable.type != "Real":
            known = ", ".join(n for n, v in self.variables.items() if v.type == "Real")
            raise FmuError(f"{role}: the FMU has no Real variable {name!r} (it has: {known})")
        return int(variable.valueReference)

    def references(self, names: Sequence[str], role: str) -> list[int]:
        """:meth:`reference` of each name."""
        return [self.reference(name, role) for name in names]

    def set(self, refs: Sequence[int], values: Sequence[float]) -> None:
        """``fmi2SetReal``."""
        self._slave.setReal(refs, values)

    def get(self, refs: Sequence[int]) -> list[float]:
        """``fmi2GetReal``."""
        return [float(v) for v in self._slave.getReal(refs)]

    def do_step(self, time: float, step: float) -> None:
        """``fmi2DoStep`` from ``time`` over ``step`` seconds."""
        self._slave.doStep(currentCommunicationPoint=time, communicationStepSize=step)

    def close(self) -> None:
        """Terminate and free the instance (idempotent)."""
        if self._live:
            self._live = False
            try:
                self._slave.terminate()
            finally:
                self._slave.freeInstance()


class FmuController:
    """The controller FMU as a step function: ``step(instance, w1_measured, w_ref) -> torque``.

    At each sample, as an FMI master would: set the inputs at ``t_k``, read the torque (the
    FMU's direct feedthrough), then ``fmi2DoStep(t_k, Ts)``. ``t_k = k·Ts``.
    """

    def __init__(self, unzipdir: Path, Ts: float) -> None:
        self.unzipdir = unzipdir
        self.Ts = Ts
        self._instances: list[CoSimulation] = []
        self._samples: dict[int, int] = {}

    def new_state(self) -> CoSimulation:
        """A fresh, initialised instance (the controller at rest)."""
        instance = CoSimulation(self.unzipdir, f"drivetune_ctrl_{len(self._instances)}")
        self._instances.append(instance)
        self._samples[id(instance)] = 0
        return instance

    def step(self, instance: CoSimulation, w1_measured: float, w_ref: float) -> float:
        """One sample of the FMU."""
        k = self._samples[id(instance)]
        instance.set([VR_W1_MEASURED, VR_W_REF], [w1_measured, w_ref])
        (torque,) = instance.get([VR_TORQUE])
        instance.do_step(k * self.Ts, self.Ts)
        self._samples[id(instance)] = k + 1
        return torque

    def close(self) -> None:
        """Free every instance made."""
        for instance in self._instances:
            instance.close()
