"""The exported controller in closed loop with the user's plant FMU, next to the engine's loop.

The plant is any FMI 2.0 co-simulation FMU (exported from OpenModelica, Dymola, Simulink, …, or
source-only: it is then built by fmpy) with two Real inputs, the electromagnetic torque and the
load torque, and three Real outputs, the motor speed, the load speed and the shaft torque, all in
p.u. (the names are :class:`PlantVariables`; map them to the FMU's with ``me=...,w1=...``). Per
sample ``t_k = k·Ts``, as the engine's kernel: read the plant's outputs, add the scenario's
measurement noise to ω1, call the exported controller (the Python export, the compiled C, or the
controller FMU), set the torque and the scenario's load on the plant, ``fmi2DoStep(t_k, Ts)``.

:func:`verify_plant_fmu` returns both responses, the paper's metrics of each
(:func:`drivetune.engine.metrics.response_metrics`: eqs. 24-25, overshoot, settling, load dip,
peak torques, time at the torque limit) and the largest differences: what the plant's extra
mechanics (backlash, friction, a stiffer or softer shaft) do to the tuned loop.
"""

from __future__ import annotations

import csv
import io
import tempfile
from collections.abc import Mapping
from contextlib import ExitStack
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from drivetune.engine.metrics import Metrics, response_metrics
from drivetune.engine.simulation import scenario_signals
from drivetune.export.description import ControllerDescription
from drivetune.export.errors import ExportError
from drivetune.export.fmi import CoSimulation, FmuError, build_binary
from drivetune.export.verify import SIGNALS, Step, VerificationError, controller_implementation

#: The controller implementations a plant FMU can be run with.
CONTROLLERS = ("python", "c", "fmu")


@dataclass(frozen=True)
class PlantVariables:
    """The plant FMU's variable names: inputs ``me``, ``mL``; outputs ``w1``, ``w2``, ``ms``."""

    me: str = "me"
    mL: str = "mL"
    w1: str = "w1"
    w2: str = "w2"
    ms: str = "ms"

    @classmethod
    def parse(cls, text: str) -> PlantVariables:
        """``"me=tau_m,w1=speed_motor"`` (the rest keep their default names).

        Raises
        ------
        ExportError
            Naming ``plant_vars`` for a malformed pair or an unknown role.
        """
        roles = {f.name for f in fields(cls)}
        mapping: dict[str, str] = {}
        for item in (part.strip() for part in text.split(",")):
            if not item:
                continue
            role, sep, name = (s.strip() for s in item.partition("="))
            if not sep or not name:
                raise ExportError("plant_vars", f"expected role=name, got {item!r}")
            if role not in roles:
                raise ExportError(
                    "plant_vars", f"unknown role {role!r}; roles: {', '.join(sorted(roles))}"
                )
            mapping[role] = name
        return cls(**mapping)


@dataclass(frozen=True)
class PlantFmuVerification:
    """Both loops' responses over the scenario, their metrics and their largest differences."""

    plant: str
    controller: str
    t2_scale: float
    noise_sigma: float
    t: np.ndarray
    wref: np.ndarray
    load: np.ndarray
    fmu: dict[str, np.ndarray]
    engine: dict[str, np.ndarray]
    metrics_fmu: Metrics
    metrics_engine: Metrics
    torque_limit: float

    @property
    def max_abs(self) -> dict[str, float]:
        """Largest |plant FMU − engine| of ω1, ω2, me, ms over the scenario (p.u.)."""
        return {k: float(np.max(np.abs(self.fmu[k] - self.engine[k]))) for k in SIGNALS}

    def lines(self) -> list[str]:
        """The report: the metrics side by side, the limit, the differences."""
        out = [
            f"plant FMU {self.plant} with the {self.controller} controller export, engine at "
            f"T2 = {self.t2_scale:g}*T2n, measurement noise sigma = {self.noise_sigma:g} p.u.",
            f"  {'metric':<22} {'plant FMU':>14} {'engine':>14}",
        ]
        for name in self.metrics_engine:
            out.append(
                f"  {name:<22} {_value(self.metrics_fmu[name]):>14} "
                f"{_value(self.metrics_engine[name]):>14}"
            )
        out.append(f"  torque limit +-{self.torque_limit:g} p.u.")
        out.append(
            "  max |plant FMU - engine|: "
            + ", ".join(f"{k} {v:.3g}" for k, v in self.max_abs.items())
            + " p.u."
        )
        return out

    def to_csv(self) -> str:
        """The two responses sample by sample (``t, wref, mL``, then ``*_fmu``, ``*_engine``)."""
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(
            ["t", "wref", "mL", *(f"{k}_fmu" for k in SIGNALS), *(f"{k}_engine" for k in SIGNALS)]
        )
        columns = [self.t, self.wref, self.load, *(self.fmu[k] for k in SIGNALS)]
        columns += [self.engine[k] for k in SIGNALS]
        for row in zip(*(c.tolist() for c in columns), strict=True):
            writer.writerow([repr(v) for v in row])
        return buffer.getvalue()


def _value(v: float | None) -> str:
    return "-" if v is None else f"{v:.6g}"


def verify_plant_fmu(
    d: ControllerDescription,
    plant_fmu: Path,
    *,
    t2_scale: float = 1.0,
    variables: PlantVariables | None = None,
    parameters: Mapping[str, float] | None = None,
    controller: str = "python",
    noise_sigma: float = 0.0,
    noise_seed: int = 0,
) -> PlantFmuVerification:
    """Run the exported controller with ``plant_fmu`` and the engine's loop for the same gains.

    Parameters
    ----------
    d : ControllerDescription
        The controller (its problem gives the scenario, the plant the engine predicts with).
    plant_fmu : Path
        An FMI 2.0 co-simulation FMU (binary for this platform, or sources fmpy can build).
    t2_scale : float
        The inertia the engine's prediction runs at (T2 = t2_scale·T2n); the FMU's own
        parameters say what the plant FMU is.
    variables : PlantVariables, optional
        The FMU's names of the inputs and outputs (default ``me, mL, w1, w2, ms``).
    parameters : mapping, optional
        Real parameters set on the FMU before initialisation (``{"backlash": 0.002}``).
    controller : "python", "c" or "fmu"
        Which export is in the loop (all perform the same arithmetic; ``c`` and ``fmu`` need a
        C compiler).
    noise_sigma, noise_seed : float, int
        Measurement noise on ω1 (the engine's seeded noise of the scenario, fed to both loops).

    Raises
    ------
    ExportError
        For a bad argument (an unknown controller, a non-positive ``t2_scale``, no such file).
    VerificationError
        When the FMU cannot be read, built or stepped, or lacks a named variable.
    """
    # one function: a third is its docstring; checks, the two loops, one result
    if controller not in CONTROLLERS:
        raise ExportError("controller", f"must be one of {', '.join(CONTROLLERS)}")
    if not (np.isfinite(t2_scale) and t2_scale > 0):
        raise ExportError("t2_scale", f"must be a positive number, got {t2_scale!r}")
    if not plant_fmu.is_file():
        raise ExportError("plant_fmu", f"no such file {str(plant_fmu)!r}")
    names = variables or PlantVariables()
    problem = d.problem
    scenario = replace(problem.scenario, Ts=d.Ts, noise_sigma=noise_sigma, noise_seed=noise_seed)
    engine = problem.simulate(
        d.gain_dict,
        t2_scales=(t2_scale,),
        observer=replace(problem.observer, discretisation=d.observer.discretisation),
        scenario=scenario,
    )  # the problem's own loop options: an exported problem has no ideal feedback
    wref, load, noise = scenario_signals(scenario, 1)
    with tempfile.TemporaryDirectory(prefix="drivetune-plant-fmu-") as tmp, ExitStack() as stack:
        work = Path(tmp)
        try:
            (work / "plant").mkdir()
            plant = CoSimulation(
                build_binary(plant_fmu, work / "plant"), "plant", parameters=parameters
            )
            stack.callback(plant.close)
            inputs = plant.references([names.me, names.mL], "plant_vars")
            outputs = plant.references([names.w1, names.w2, names.ms], "plant_vars")
            new_state, step = controller_implementation(d, controller, "double", work, stack)
            got = _closed_loop(
                plant, inputs, outputs, step, new_state(), d.Ts, wref, load, noise[0]
            )
        except FmuError as exc:
            raise VerificationError(str(exc)) from None
        except Exception as exc:  # fmpy reports a failing fmi2 call as a bare Exception
            if isinstance(exc, ExportError | VerificationError):
                raise
            raise VerificationError(f"{plant_fmu.name}: {exc}") from None
    reference = {
        "w1": engine.omega_motor[0],
        "w2": engine.omega_load[0],
        "me": engine.torque_motor[0],
        "ms": engine.torque_shaft[0],
    }

    def metrics(r: dict[str, np.ndarray]) -> Metrics:
        return response_metrics(
            engine.t, engine.wref, r["w1"], r["w2"], r["me"], r["ms"],
            load_step_index=engine.load_step_index, torque_limit=engine.torque_limit, Ts=d.Ts,
        )  # fmt: skip

    return PlantFmuVerification(
        plant=plant_fmu.name,
        controller=controller,
        t2_scale=t2_scale,
        noise_sigma=noise_sigma,
        t=engine.t,
        wref=np.asarray(wref),
        load=np.asarray(load),
        fmu=got,
        engine=reference,
        metrics_fmu=metrics(got),
        metrics_engine=metrics(reference),
        torque_limit=problem.plant.torque_limit,
    )


def _closed_loop(
    plant: CoSimulation,
    inputs: list[int],
    outputs: list[int],
    step: Step,
    state: Any,
    Ts: float,
    wref: np.ndarray,
    load: np.ndarray,
    noise: np.ndarray,
) -> dict[str, np.ndarray]:
    n = wref.shape[0]
    out = {name: np.empty(n) for name in SIGNALS}
    refs, loads, noises = wref.tolist(), load.tolist(), noise.tolist()
    for k in range(n):
        w1, w2, ms = plant.get(outputs)
        me = float(step(state, w1 + noises[k], refs[k]))
        out["w1"][k], out["w2"][k], out["me"][k], out["ms"][k] = w1, w2, me, ms
        plant.set(inputs, [me, loads[k]])
        plant.do_step(k * Ts, Ts)
    return out
