"""A bench trial's recorded traces: checked, scored and judged against the study's limits.

A result body carries ``t``, ``w1``, ``w2`` and ``me`` (p.u.; ``t`` in s), one value per sample
of the trial's experiment. :func:`parse_traces` refuses traces of different lengths, of another
length than the experiment's samples, with a value that is not a finite number, or sampled at
another Ts, naming the field. :func:`measure` computes what the service stores: the bench
objective (:func:`drivetune.engine.metrics.bench_objective`, the engine's own code), the peak
|me|, and the peak |ms| *estimated* from the traces, since a bench has no shaft-torque sensor:
the shaft equation of eq. (1), ``Tc·dms/dt = ω1 − ω2``, integrated from rest with the
rectangle rule,

    ms_est[k] = (Ts / Tc) · Σ_{j<k} (w1[j] − w2[j]),

with the twin's Tc. Integration averages the speed noise out (a random walk of
``σ·Ts/Tc·√N``), and with encoders the speed differences telescope to the position difference,
exact to one count. It omits a shaft damping torque, and it is as wrong as the twin's Tc (a Tc
25 % too large gives peaks 20 % too small): the identified twin will bring its own Tc.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from drivetune.engine.metrics import bench_objective
from drivetune.engine.parameters import ObjectiveWeights, sample_count
from drivetune.jobs.bench_twin import Limits
from drivetune.jobs.errors import InvalidTraces

TRACE_NAMES = ("t", "w1", "w2", "me")

TIME_TOLERANCE = 1e-3
"""How far a sample instant may lie from ``k·Ts``, as a fraction of Ts."""


@dataclass(frozen=True)
class Traces:
    """Checked traces of one experiment, ``(N,)`` each."""

    t: np.ndarray
    w1: np.ndarray
    w2: np.ndarray
    me: np.ndarray

    def digest(self) -> str:
        """SHA-256 of the traces' values: equal results, equal digests."""
        payload = json.dumps([getattr(self, n).tolist() for n in TRACE_NAMES])
        return hashlib.sha256(payload.encode()).hexdigest()

    def to_dict(self) -> dict[str, list[float]]:
        return {name: getattr(self, name).tolist() for name in TRACE_NAMES}


def parse_traces(body: Mapping[str, Any], experiment: Mapping[str, Any]) -> Traces:
    """The traces of ``body`` for ``experiment``, or :class:`InvalidTraces` naming the field."""
    arrays: dict[str, np.ndarray] = {}
    for name in TRACE_NAMES:
        values = body.get(name)
        if not isinstance(values, list | tuple):
            raise InvalidTraces(f"{name}: must be a list of numbers", field=name)
        for k, value in enumerate(values):
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InvalidTraces(f"{name}[{k}]: must be a number, got {value!r}", field=name)
            if not math.isfinite(value):
                raise InvalidTraces(f"{name}[{k}]: not a finite number ({value!r})", field=name)
        arrays[name] = np.asarray(values, dtype=np.float64)
    lengths = {name: a.size for name, a in arrays.items()}
    if len(set(lengths.values())) != 1:
        raise InvalidTraces(f"traces: lengths differ ({lengths})", field="t")
    Ts = float(experiment["Ts"])
    steps = sample_count(float(experiment["horizon"]), Ts)
    if lengths["t"] != steps:
        raise InvalidTraces(
            f"t: the experiment has {steps} samples, the traces {lengths['t']}", field="t"
        )
    off = np.flatnonzero(np.abs(arrays["t"] - np.arange(steps) * Ts) > TIME_TOLERANCE * Ts)
    if off.size:
        k = int(off[0])
        raise InvalidTraces(
            f"t[{k}]: {float(arrays['t'][k])!r} is not k·Ts = {k * Ts!r}: the traces must be "
            f"sampled at the experiment's Ts = {Ts:g} s from t = 0",
            field="t",
        )
    return Traces(**arrays)


def experiment_signals(experiment: Mapping[str, Any], t: np.ndarray) -> tuple[np.ndarray, ...]:
    """The reference and the load torque at the sample instants ``t``."""
    wref = experiment["wref"]
    reference = (
        np.asarray(wref, dtype=np.float64)
        if isinstance(wref, list | tuple)
        else np.full(t.size, float(wref))
    )
    load = np.where(t >= float(experiment["load_time"]), float(experiment["load"]), 0.0)
    return reference, load


def estimated_shaft_torque(traces: Traces, Ts: float, Tc: float) -> np.ndarray:
    """The shaft torque from the speeds (module docstring), ``(N,)``."""
    torsion = traces.w1 - traces.w2
    return (Ts / Tc) * np.concatenate(([0.0], np.cumsum(torsion)[:-1]))


def measure(
    traces: Traces,
    experiment: Mapping[str, Any],
    *,
    Tc: float,
    limits: Limits,
    weights: ObjectiveWeights | None = None,
) -> dict[str, Any]:
    """What a result tells: J, the peaks, and the limits it violated (``unsafe`` if any)."""
    reference, load = experiment_signals(experiment, traces.t)
    J = bench_objective(reference, traces.w1, traces.w2, traces.me, load, weights)
    torque_peak = float(np.max(np.abs(traces.me)))
    shaft = estimated_shaft_torque(traces, float(experiment["Ts"]), Tc)
    shaft_peak = float(np.max(np.abs(shaft)))
    violations = []
    if torque_peak > limits.torque_peak:
        violations.append(f"measured peak |me| {torque_peak:.4g} > {limits.torque_peak:g}")
    if shaft_peak > limits.shaft_torque_peak:
        violations.append(f"estimated peak |ms| {shaft_peak:.4g} > {limits.shaft_torque_peak:g}")
    return {
        "J": J,
        "torque_peak": torque_peak,
        "shaft_torque_peak": shaft_peak,
        "unsafe": bool(violations),
        "violations": violations,
    }
