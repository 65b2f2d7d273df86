"""One experiment's recording, as a bench reports it: ``t``, ``w1``, ``w2``, ``me`` per sample.

``w1`` and ``w2`` are the measured motor and load speeds, ``me`` the torque reference the
controller sent (p.u.), sampled every ``Ts`` from ``t = 0``; the load step (``load`` from
``load_time``) is the experiment's, known to the service.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drivetune.identify.errors import IdentificationError

#: How far the recorded instants may stray from ``k·Ts`` (relative to Ts).
TIME_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Traces:
    """A checked recording: equal lengths, finite values, ``t[k] = k·Ts``."""

    Ts: float
    t: np.ndarray
    w1: np.ndarray
    w2: np.ndarray
    me: np.ndarray
    load: float = 0.0
    load_time: float = 0.0

    @classmethod
    def from_lists(
        cls,
        *,
        Ts: float,
        t: Sequence[float],
        w1: Sequence[float],
        w2: Sequence[float],
        me: Sequence[float],
        load: float = 0.0,
        load_time: float = 0.0,
    ) -> Traces:
        """Check and wrap a recording; the first problem found raises, naming its trace."""
        if not (isinstance(Ts, int | float) and math.isfinite(Ts) and Ts > 0):
            raise IdentificationError("Ts", f"must be a positive number, got {Ts!r}")
        arrays = {}
        for name, values in (("t", t), ("w1", w1), ("w2", w2), ("me", me)):
            try:
                array = np.asarray(values, dtype=np.float64)
            except (TypeError, ValueError, OverflowError):
                raise IdentificationError(name, "must be a list of numbers") from None
            if array.ndim != 1 or array.size < 2:
                raise IdentificationError(name, "must be a list of at least two numbers")
            if not np.isfinite(array).all():
                k = int(np.flatnonzero(~np.isfinite(array))[0])
                raise IdentificationError(name, f"sample {k} is not finite")
            arrays[name] = array
        lengths = {name: a.size for name, a in arrays.items()}
        if len(set(lengths.values())) != 1:
            raise IdentificationError("t", f"the traces' lengths differ ({lengths})")
        expected = np.arange(arrays["t"].size) * float(Ts)
        stray = np.flatnonzero(np.abs(arrays["t"] - expected) > TIME_TOLERANCE * Ts + 1e-12)
        if stray.size:
            k = int(stray[0])
            raise IdentificationError(
                "t",
                f"sample {k} is at {float(arrays['t'][k])!r} s, not k·Ts = "
                f"{float(expected[k])!r} s (Ts = {Ts!r})",
            )
        return cls(Ts=float(Ts), load=float(load), load_time=float(load_time), **arrays)

    @property
    def steps(self) -> int:
        return int(self.t.size)

    def load_torque(self) -> np.ndarray:
        """The load torque held over each sample: ``load`` from the first sample at or after
        ``load_time`` (the engine's convention)."""
        first = int(math.ceil(self.load_time / self.Ts - 1e-9))
        torque = np.zeros(self.steps)
        torque[first:] = self.load
        return torque
