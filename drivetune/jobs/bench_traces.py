"""A bench trial's recorded traces: checked, scored and judged against the study's limits.

A result body carries ``t``, ``w1``, ``w2`` and ``me`` (p.u.; ``t`` in s), one value per sample
of the trial's experiment. :func:`parse_traces` refuses traces of different lengths, of another
length than the experiment's samples, with a value that is not a finite number, or sampled at
another Ts, naming the field; what it accepts is identification's
:class:`~drivetune.identify.Traces`, ready for the twin's fit. :func:`measure` computes what
the service stores: the bench objective (:func:`drivetune.engine.metrics.bench_objective`, the
engine's own code), the peak |me|, and the peak |ms| *estimated* from the traces, since a bench
has no shaft-torque sensor: the shaft equation of eq. (1), ``Tc·dms/dt = ω1 − ω2``, integrated
from rest with the rectangle rule,

    ms_est[k] = (Ts / Tc) · Σ_{j<k} (w1[j] − w2[j]),

with the twin's Tc. Integration averages the speed noise out (a random walk of
``σ·Ts/Tc·√N``), and with encoders the speed differences telescope to the position difference,
exact to one count. It omits a shaft damping torque, and it is as wrong as the twin's Tc (a Tc
25 % too large gives peaks 20 % too small): after the identification it is the fitted Tc.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from drivetune.engine.metrics import bench_objective
from drivetune.engine.parameters import ObjectiveWeights, sample_count
from drivetune.identify import IdentificationError, Traces
from drivetune.jobs.bench_twin import Limits
from drivetune.jobs.errors import InvalidTraces

TRACE_NAMES = ("t", "w1", "w2", "me")


def parse_traces(body: Mapping[str, Any], experiment: Mapping[str, Any]) -> Traces:
    """The traces of ``body`` for ``experiment``, or :class:`InvalidTraces` naming the field.

    The checks of a recording are identification's (:meth:`drivetune.identify.Traces.
    from_lists`: equal lengths, finite values, ``t[k] = k·Ts``); this adds that the traces
    cover the experiment, one value per sample.
    """
    for name in TRACE_NAMES:
        values = body.get(name)
        if not isinstance(values, list | tuple) or any(isinstance(v, bool) for v in values):
            raise InvalidTraces(name, "must be a list of numbers")
    Ts = float(experiment["Ts"])
    try:
        traces = Traces.from_lists(
            Ts=Ts,
            **{name: body[name] for name in TRACE_NAMES},
            load=float(experiment["load"]),
            load_time=float(experiment["load_time"]),
        )
    except IdentificationError as exc:
        raise InvalidTraces(exc.field, exc.detail) from None
    steps = sample_count(float(experiment["horizon"]), Ts)
    if traces.steps != steps:
        raise InvalidTraces("t", f"the experiment has {steps} samples, the traces {traces.steps}")
    return traces


def traces_digest(traces: Traces) -> str:
    """SHA-256 of the traces' values: equal results, equal digests."""
    payload = json.dumps([getattr(traces, n).tolist() for n in TRACE_NAMES])
    return hashlib.sha256(payload.encode()).hexdigest()


def traces_dict(traces: Traces) -> dict[str, list[float]]:
    """The traces as the result body gave them."""
    return {name: getattr(traces, name).tolist() for name in TRACE_NAMES}


def reference_signal(experiment: Mapping[str, Any], steps: int) -> np.ndarray:
    """The experiment's reference at every sample: a step, or one value per sample."""
    wref = experiment["wref"]
    if isinstance(wref, list | tuple):
        return np.asarray(wref, dtype=np.float64)
    return np.full(steps, float(wref))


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
    reference = reference_signal(experiment, traces.steps)
    J = bench_objective(reference, traces.w1, traces.w2, traces.me, traces.load_torque(), weights)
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
