"""One experiment on the bench: a reference, a load step, a horizon and a sample time.

The shape a bench study's trial carries (``{"Ts", "horizon", "wref", "load", "load_time"}``):
``wref`` is a number (a step at t = 0) or one reference value per sample (any excitation,
spelled out sample by sample). The load torque ``load`` acts from ``t = load_time`` on, at that
instant (the bench is continuous; it need not fall on a sample).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from drivetune.testbench.drive import TestbenchError, real_in_range

#: At most this many samples per experiment (as the engine's scenarios).
MAX_SAMPLES = 2_000_000


@dataclass(frozen=True)
class Experiment:
    """What one trial runs: ``N = round(horizon/Ts)`` samples at ``t_k = k·Ts``."""

    Ts: float = 0.5e-3
    horizon: float = 2.0
    wref: float | tuple[float, ...] = 1.0
    load: float = 1.0
    load_time: float = 1.0

    def __post_init__(self) -> None:
        Ts = real_in_range("Ts", self.Ts, 1e-6, 0.1)
        horizon = real_in_range("horizon", self.horizon, 10.0 * Ts, 1e3)
        steps = int(round(horizon / Ts))
        if steps > MAX_SAMPLES:
            raise TestbenchError("horizon", f"{steps} samples; at most {MAX_SAMPLES}")
        object.__setattr__(self, "Ts", Ts)
        object.__setattr__(self, "horizon", horizon)
        object.__setattr__(self, "load", real_in_range("load", self.load, -10.0, 10.0))
        object.__setattr__(self, "load_time", real_in_range("load_time", self.load_time, 0.0, 1e3))
        if isinstance(self.wref, list | tuple):
            if len(self.wref) != steps:
                raise TestbenchError(
                    "wref", f"one value per sample needs {steps} values, got {len(self.wref)}"
                )
            values = tuple(
                real_in_range(f"wref[{k}]", v, -10.0, 10.0) for k, v in enumerate(self.wref)
            )
            object.__setattr__(self, "wref", values)
        else:
            object.__setattr__(self, "wref", real_in_range("wref", self.wref, -10.0, 10.0))
        if self.load != 0.0 and math.ceil(self.load_time / Ts - 1e-9) >= steps:
            raise TestbenchError(  # the service's rule for a study's experiment, too
                "load_time",
                f"a load of {self.load:g} must step before the last sample of the horizon "
                f"[0, {horizon:g}), got {self.load_time:g} (it would never act; load 0 runs "
                "no load step)",
            )

    @property
    def steps(self) -> int:
        """The number of samples N."""
        return int(round(self.horizon / self.Ts))

    def reference(self) -> np.ndarray:
        """The reference at every sample, ``(N,)``."""
        if isinstance(self.wref, tuple):
            return np.array(self.wref, dtype=np.float64)
        return np.full(self.steps, self.wref, dtype=np.float64)

    @classmethod
    def from_dict(cls, data: Any) -> Experiment:
        if not isinstance(data, dict):
            raise TestbenchError("experiment", f"must be a JSON object, got {type(data).__name__}")
        known = ("Ts", "horizon", "wref", "load", "load_time")
        unknown = sorted(set(data) - set(known))
        if unknown:
            raise TestbenchError(
                f"experiment.{unknown[0]}", f"unknown field (known: {list(known)})"
            )
        return cls(**data)

    def to_dict(self) -> dict[str, Any]:
        wref = list(self.wref) if isinstance(self.wref, tuple) else self.wref
        return {
            "Ts": self.Ts,
            "horizon": self.horizon,
            "wref": wref,
            "load": self.load,
            "load_time": self.load_time,
        }
