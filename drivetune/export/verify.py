"""Closed-loop verification of an export against the engine's own loop.

The harness steps the plant exactly — the engine's ZOH matrices of eq. (1),
:func:`drivetune.engine.discretize.zoh` of :func:`~drivetune.engine.discretize.plant_matrices`,
in the kernel's term order — with the *exported* controller in the loop, sample by sample: the
C export compiled with the strict flags below into a shared library called through ``ctypes``,
or the Python export imported from its generated source. The recorded ω1, ω2, me, ms are then
compared with :func:`drivetune.engine.simulate` of the same gains, plant, observer, scenario and
delay kind, at every inertia of the problem (T2n and 3.6·T2n by default). Measurement noise, when
asked for, is the engine's own noise array of the scenario (``default_rng(noise_seed)``), fed to
both loops.

Agreement: a ``double`` export within :data:`DOUBLE_TOLERANCE` p.u. of the engine; a ``float``
C export within :data:`FLOAT_TOLERANCE` p.u. (measured in ``docs/export.md``). The compiler runs
with ``-ffp-contract=off`` so that no multiply-add is fused (gcc's default for ``-std=c99``;
stated so that a changed default cannot silently change the arithmetic).
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import tempfile
import types
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from drivetune.engine import Scenario
from drivetune.engine.discretize import plant_matrices, zoh
from drivetune.engine.simulation import scenario_signals
from drivetune.export.description import ControllerDescription
from drivetune.export.errors import ExportError
from drivetune.export.numbers import Real
from drivetune.export.render_c import HEADER, SOURCE, render_c
from drivetune.export.render_python import MODULE, render_python

#: What the task asks of the C export: C99, every warning an error, pedantic.
REQUIRED_FLAGS: tuple[str, ...] = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
#: Stricter still, as firmware builds often are: no implicit conversions or double promotion.
EXTRA_WARNINGS: tuple[str, ...] = (
    "-Wconversion",
    "-Wdouble-promotion",
    "-Wshadow",
    "-Wstrict-prototypes",
    "-Wmissing-prototypes",
)
#: No fused multiply-add: the engine's double loop is matched term by term.
FP_FLAGS: tuple[str, ...] = ("-ffp-contract=off",)
COMPILE_FLAGS: tuple[str, ...] = (*REQUIRED_FLAGS, *EXTRA_WARNINGS, *FP_FLAGS, "-O2")

#: Largest |Δ| (p.u.) of a double export from the engine over the verification scenario.
DOUBLE_TOLERANCE = 1e-12
#: Largest |Δ| (p.u.) of a float C export from the engine (measured: see docs/export.md).
FLOAT_TOLERANCE = 2e-4

SIGNALS: tuple[str, ...] = ("w1", "w2", "me", "ms")
HARNESS = "drivetune_harness.c"
_HARNESS_SOURCE = f"""#include <stddef.h>
#include "{HEADER}"

size_t drivetune_harness_state_size(void);

size_t drivetune_harness_state_size(void)
{{
    return sizeof(drivetune_ctrl_state);
}}
"""


class VerificationError(RuntimeError):
    """The export could not be built or run (no compiler, a compile error)."""


@dataclass(frozen=True)
class Agreement:
    """Largest |export − engine| of each signal at one inertia (p.u.)."""

    implementation: str  # "c" or "python"
    real: Real
    t2_scale: float
    max_abs: dict[str, float]
    tolerance: float

    @property
    def worst(self) -> float:
        """The largest difference over the four signals."""
        return max(self.max_abs.values())

    @property
    def passed(self) -> bool:
        """Within :attr:`tolerance` (and finite)."""
        return bool(np.isfinite(self.worst)) and self.worst <= self.tolerance


@dataclass(frozen=True)
class Verification:
    """Every implementation checked, at every inertia, over one scenario."""

    structure: int
    feedback: str
    noise_sigma: float
    agreements: tuple[Agreement, ...]

    @property
    def passed(self) -> bool:
        """Every agreement within its tolerance."""
        return all(a.passed for a in self.agreements)

    def lines(self) -> list[str]:
        """One readable line per implementation and inertia."""
        return [
            f"{a.implementation} {a.real} at T2 = {a.t2_scale:g}*T2n: max |d| "
            + ", ".join(f"{k} {v:.3g}" for k, v in a.max_abs.items())
            + f" p.u. (bound {a.tolerance:g}) {'ok' if a.passed else 'FAILED'}"
            for a in self.agreements
        ]


Step = Callable[[Any, float, float], float]


def plant_step_matrices(d: ControllerDescription, t2_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The engine's exact ZOH plant (Φ, Γ) of eq. (1) at inertia ``t2_scale``, export's Ts."""
    plant = d.problem.plant
    return zoh(*plant_matrices(plant.T1, plant.T2(t2_scale), plant.Tc), d.Ts)


def closed_loop(
    step: Step,
    state: Any,
    phi: np.ndarray,
    gam: np.ndarray,
    wref: np.ndarray,
    load: np.ndarray,
    noise: np.ndarray,
) -> dict[str, np.ndarray]:
    """Run the plant with ``step`` in the loop; ω1, ω2, me, ms at every sample.

    Per sample, as the engine's kernel: measure ``w1 + noise``, call the controller, record, then
    step the plant with the torque held (terms summed in the kernel's order).
    """
    (p00, p01, p02), (p10, p11, p12), (p20, p21, p22) = (map(float, row) for row in phi)
    (g00, g01), (g10, g11), (g20, g21) = (map(float, row) for row in gam)
    n = wref.shape[0]
    out = {name: np.empty(n) for name in SIGNALS}
    w1 = w2 = ms = 0.0
    refs, loads, noises = wref.tolist(), load.tolist(), noise.tolist()
    for k in range(n):
        w1m = w1 + noises[k]
        me = float(step(state, w1m, refs[k]))
        out["w1"][k], out["w2"][k], out["me"][k], out["ms"][k] = w1, w2, me, ms
        ml = loads[k]
        w1, w2, ms = (
            p00 * w1 + p01 * w2 + p02 * ms + g00 * me + g01 * ml,
            p10 * w1 + p11 * w2 + p12 * ms + g10 * me + g11 * ml,
            p20 * w1 + p21 * w2 + p22 * ms + g20 * me + g21 * ml,
        )
    return out


# -- building the implementations ----------------------------------------------------------------
def compiler(cc: str = "cc") -> str:
    """The path of the C compiler ``cc``, or raise :class:`VerificationError`."""
    path = shutil.which(cc)
    if path is None:
        raise VerificationError(f"cc: no C compiler {cc!r} on PATH (needed to verify the C export)")
    return path


def compile_object(
    source: Path, out: Path, cc: str = "cc", flags: Sequence[str] = COMPILE_FLAGS
) -> Path:
    """Compile one C file to an object file with ``flags`` (position-independent)."""
    command = [compiler(cc), *flags, "-fPIC", "-c", str(source), "-o", str(out)]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise VerificationError(
            f"{source.name}: does not compile with {' '.join(flags)}:\n{done.stderr.strip()}"
        )
    return out


def build_shared_library(
    files: dict[str, str], workdir: Path, cc: str = "cc", flags: Sequence[str] = COMPILE_FLAGS
) -> Path:
    """Write the C export and the harness shim to ``workdir``, compile, link; the library."""
    for name, text in {**files, HARNESS: _HARNESS_SOURCE}.items():
        (workdir / name).write_text(text)
    objects = [
        compile_object(workdir / name, workdir / (Path(name).stem + ".o"), cc, flags)
        for name in (SOURCE, HARNESS)
    ]
    library = workdir / "libdrivetune_ctrl.so"
    command = [compiler(cc), "-shared", "-o", str(library), *map(str, objects)]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise VerificationError(f"link failed:\n{done.stderr.strip()}")
    return library


@dataclass
class CController:
    """The compiled C export, called through ``ctypes``."""

    library: ctypes.CDLL
    real: Real

    def __post_init__(self) -> None:
        ctype = ctypes.c_float if self.real == "float" else ctypes.c_double
        self.library.drivetune_harness_state_size.restype = ctypes.c_size_t
        self.library.drivetune_ctrl_init.argtypes = [ctypes.c_void_p]
        self.library.drivetune_ctrl_init.restype = None
        self.library.drivetune_ctrl_step.argtypes = [ctypes.c_void_p, ctype, ctype]
        self.library.drivetune_ctrl_step.restype = ctype
        self._size = int(self.library.drivetune_harness_state_size())

    def new_state(self) -> Any:
        """A fresh state buffer, initialised by ``drivetune_ctrl_init``."""
        buffer = ctypes.create_string_buffer(self._size)
        self.library.drivetune_ctrl_init(buffer)
        return buffer

    def step(self, state: Any, w1_measured: float, w_ref: float) -> float:
        """One call of ``drivetune_ctrl_step``."""
        return float(self.library.drivetune_ctrl_step(state, w1_measured, w_ref))


def _fmu_implementation(
    d: ControllerDescription, real: Real, workdir: Path, cleanup: ExitStack
) -> tuple[Callable[[], Any], Step]:
    """The FMU export built by fmpy from its sources and stepped as a co-simulation master."""
    from drivetune.export.archive import zip_files
    from drivetune.export.fmi import FmuController, FmuError, build_binary
    from drivetune.export.render_fmu import render_fmu

    if real != "double":
        raise ExportError("real", "the FMU export computes in double only")
    build = workdir / "fmu"
    build.mkdir(exist_ok=True)
    archive = build / "drivetune_ctrl.fmu"
    archive.write_bytes(zip_files(render_fmu(d)))
    try:
        controller = FmuController(build_binary(archive, build), d.Ts)
    except FmuError as exc:
        raise VerificationError(str(exc)) from None
    cleanup.callback(controller.close)
    return controller.new_state, controller.step


def load_python(source: str) -> types.ModuleType:
    """Execute the generated Python export as a fresh module."""
    module = types.ModuleType("drivetune_ctrl")
    exec(compile(source, MODULE, "exec"), module.__dict__)  # our own generated code
    return module


# -- the comparison ------------------------------------------------------------------------------
def verification_scenario(
    d: ControllerDescription, noise_sigma: float, noise_seed: int
) -> Scenario:
    """The problem's scenario at the export's Ts, with the requested measurement noise."""
    return replace(d.problem.scenario, Ts=d.Ts, noise_sigma=noise_sigma, noise_seed=noise_seed)


def verify(
    d: ControllerDescription,
    *,
    implementations: Sequence[tuple[str, Real]] = (
        ("c", "double"),
        ("c", "float"),
        ("python", "double"),
    ),
    noise_sigma: float = 0.0,
    noise_seed: int = 0,
    cc: str = "cc",
    flags: Sequence[str] = COMPILE_FLAGS,
) -> Verification:
    """Run each implementation in closed loop and compare it with the engine's loop.

    Parameters
    ----------
    d : ControllerDescription
        The controller to verify.
    implementations : sequence of (kind, real)
        ``("c", "double")``, ``("c", "float")``, ``("python", "double")``, ``("fmu",
        "double")`` (the FMU's sources compiled by fmpy, stepped as an FMI master would).
    noise_sigma, noise_seed : float, int
        Gaussian measurement noise on ω1 (p.u.), drawn by the engine from ``noise_seed``.
    cc : str
        The C compiler.
    flags : sequence of str
        Its flags (default :data:`COMPILE_FLAGS`).

    Raises
    ------
    VerificationError
        When the C export does not compile or no compiler is available.
    """
    # one function: a third is its docstring; the loop over exports × inertias
    problem = d.problem
    scenario = verification_scenario(d, noise_sigma, noise_seed)
    scales = problem.inertia
    engine = problem.simulate(
        d.gain_dict,
        t2_scales=scales,
        observer=replace(problem.observer, discretisation=d.observer.discretisation),
        scenario=scenario,
    )  # the problem's own loop options: an exported problem has no ideal feedback
    reference = {
        "w1": engine.omega_motor,
        "w2": engine.omega_load,
        "me": engine.torque_motor,
        "ms": engine.torque_shaft,
    }
    wref, load, noise = scenario_signals(scenario, len(scales))
    agreements: list[Agreement] = []
    with (
        tempfile.TemporaryDirectory(prefix="drivetune-verify-") as tmp,
        ExitStack() as cleanup,
    ):
        for kind, real in implementations:
            new_state, step = controller_implementation(
                d, kind, real, Path(tmp), cleanup, cc=cc, flags=flags
            )
            for lane, scale in enumerate(scales):
                phi, gam = plant_step_matrices(d, scale)
                got = closed_loop(step, new_state(), phi, gam, wref, load, noise[lane])
                with np.errstate(invalid="ignore", over="ignore"):
                    max_abs = {
                        name: float(np.max(np.abs(got[name] - reference[name][lane])))
                        for name in SIGNALS
                    }
                agreements.append(
                    Agreement(
                        implementation=kind,
                        real=real,
                        t2_scale=scale,
                        max_abs={
                            k: (v if np.isfinite(v) else float("inf")) for k, v in max_abs.items()
                        },
                        tolerance=FLOAT_TOLERANCE if real == "float" else DOUBLE_TOLERANCE,
                    )
                )
    return Verification(
        structure=d.structure,
        feedback=d.feedback,
        noise_sigma=noise_sigma,
        agreements=tuple(agreements),
    )


def controller_implementation(
    d: ControllerDescription,
    kind: str,
    real: Real,
    workdir: Path,
    cleanup: ExitStack,
    *,
    cc: str = "cc",
    flags: Sequence[str] = COMPILE_FLAGS,
) -> tuple[Callable[[], Any], Step]:
    """An export as ``(new_state, step)``: ``kind`` ``"c"`` (compiled with ``flags``, called
    through ctypes), ``"python"`` (the generated module) or ``"fmu"`` (its sources built by fmpy,
    co-simulated); built in ``workdir``, freed by ``cleanup``.

    Raises
    ------
    VerificationError
        When it does not build.
    ExportError
        For an unknown ``kind`` or a ``real`` the kind does not compute in.
    """
    if kind == "python":
        if real != "double":
            raise ExportError("real", "the Python export computes in double only")
        module = load_python(render_python(d)[MODULE])
        return module.init, module.step
    if kind == "fmu":
        return _fmu_implementation(d, real, workdir, cleanup)
    if kind != "c":
        raise ExportError("implementation", f"must be 'c', 'python' or 'fmu', got {kind!r}")
    build = workdir / real
    build.mkdir(exist_ok=True)
    controller = CController(
        ctypes.CDLL(str(build_shared_library(render_c(d, real), build, cc, flags))), real
    )
    return controller.new_state, controller.step
