"""Physical and design parameters of the two-mass drive, its observer and its controllers.

Everything here is a small frozen dataclass that validates itself: a bad value raises
:class:`~drivetune.engine.errors.EngineError` (a ``ValueError``) naming the field.
References are to Kahsay et al., *Energies* 2026, 19(1), 32 and to ``shared/MODEL.md``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields
from typing import Any, Literal, Self

from drivetune.engine.errors import EngineError

DelayKind = Literal["lag", "transport"]
ObserverDiscretisation = Literal["zoh", "euler"]

#: The gains each control structure (eqs. 2-3) has, in the order of a candidate vector.
GAIN_NAMES: dict[int, tuple[str, ...]] = {
    1: ("kp", "ki", "k1", "k4"),
    2: ("kp", "ki", "k1", "k7"),
    3: ("kp", "ki", "k1", "k7", "td"),
}

#: Default search boxes, inferred from Table 1 (MODEL.md section 7).
DEFAULT_BOUNDS: dict[int, dict[str, tuple[float, float]]] = {
    1: {"kp": (0.0, 30.0), "ki": (0.0, 300.0), "k1": (-0.5, 0.5), "k4": (-0.05, 0.05)},
    2: {"kp": (0.0, 30.0), "ki": (0.0, 300.0), "k1": (-0.5, 0.5), "k7": (-0.01, 0.01)},
    3: {
        "kp": (0.0, 30.0),
        "ki": (0.0, 300.0),
        "k1": (-0.5, 0.5),
        "k7": (-0.01, 0.01),
        "td": (0.001, 0.203),
    },
}

#: What any gain may be at all (the engine refuses boxes outside these).
GAIN_LIMITS: dict[str, tuple[float, float]] = {
    "kp": (0.0, 1.0e3),
    "ki": (0.0, 1.0e5),
    "k1": (-10.0, 10.0),
    "k4": (-1.0, 1.0),
    "k7": (-1.0, 1.0),
    "td": (0.0, 10.0),
}


def check_structure(structure: Any) -> int:
    """Return ``structure`` as an int, or raise naming the field if it is not 1, 2 or 3."""
    if isinstance(structure, bool) or not isinstance(structure, int) or structure not in GAIN_NAMES:
        raise EngineError(f"structure: must be 1, 2 or 3, got {structure!r}")
    return structure


#: Admissible ``[low, high]`` of every plant, observer and scenario field (seconds, p.u., 1/s):
#: wide around Table 2 and MODEL.md section 5, narrow enough that the loop can be discretised and
#: simulated in double precision. A zero ``low`` of a field that must be positive is exclusive.
FIELD_RANGES: dict[str, tuple[float, float]] = {
    "plant.T1": (1e-4, 100.0),
    "plant.T2n": (1e-4, 100.0),
    "plant.Tc": (1e-5, 10.0),
    "plant.torque_limit": (1e-3, 100.0),
    "observer.xi": (1e-3, 10.0),
    "observer.omega": (1e-2, 1e4),
    "scenario.horizon": (1e-3, 1e3),
    "scenario.Ts": (1e-6, 0.1),
    "scenario.wref": (-10.0, 10.0),
    "scenario.load": (-10.0, 10.0),
    "scenario.load_time": (0.0, 1e3),
    "scenario.noise_sigma": (0.0, 1.0),
}

MAX_NOISE_SEED = 2**64 - 1


def check_finite(name: str, value: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    """Return ``value`` as a float; raise naming ``name`` if not finite (or not > 0 / >= 0).

    Only real numbers are accepted: ``True`` or ``"0.2"`` are refused, not converted.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise EngineError(f"{name}: must be a number, got {value!r}")
    try:
        number = float(value)
    except OverflowError:  # an int beyond the float range (e.g. 401 digits): not finite either
        number = math.inf
    if not math.isfinite(number):
        raise EngineError(f"{name}: must be finite, got {value!r}")
    if positive and number <= 0.0:
        raise EngineError(f"{name}: must be > 0, got {value!r}")
    if nonneg and number < 0.0:
        raise EngineError(f"{name}: must be >= 0, got {value!r}")
    return number


def check_range(name: str, value: Any) -> float:
    """Return ``value`` as a float inside ``FIELD_RANGES[name]``; raise naming field and range."""
    number = check_finite(name, value)
    low, high = FIELD_RANGES[name]
    if not low <= number <= high:
        raise EngineError(f"{name}: must lie in [{low:g}, {high:g}], got {value!r}")
    return number


def _check_ranges(obj: Any, prefix: str, names: tuple[str, ...]) -> None:
    for name in names:
        object.__setattr__(obj, name, check_range(f"{prefix}.{name}", getattr(obj, name)))


class _Validated:
    """Mixin: ``from_dict`` that rejects unknown keys, and ``to_dict``."""

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None, *, where: str = "") -> Self:
        if data is not None and not isinstance(data, dict):
            raise EngineError(f"{where or cls.__name__}: must be an object, got {data!r}")
        data = dict(data or {})
        known = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(data) - known)
        if unknown:
            prefix = f"{where}." if where else ""
            raise EngineError(f"{prefix}{unknown[0]}: unknown field (known: {sorted(known)})")
        return cls(**data)

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}  # type: ignore[arg-type]


@dataclass(frozen=True)
class Plant(_Validated):
    """Two-mass plant of eq. (1): mechanical time constants in seconds (Table 2).

    Load-inertia variation is a scaling of ``T2``: ``T2 = scale * T2n``.
    """

    T1: float = 0.203
    T2n: float = 0.285
    Tc: float = 0.0026
    torque_limit: float = 3.0

    def __post_init__(self) -> None:
        _check_ranges(self, "plant", ("T1", "T2n", "Tc", "torque_limit"))

    def T2(self, scale: float) -> float:
        """Load time constant at inertia ``scale`` (multiples of ``T2n``)."""
        return check_finite("t2_scale", scale, positive=True) * self.T2n


@dataclass(frozen=True)
class Observer(_Validated):
    """Fourth-order integral disturbance observer (eqs. 17-22, MODEL.md section 3).

    ``discretisation`` is ``"zoh"`` (exact, with the inputs held over a sample; the default) or
    ``"euler"`` (forward Euler).
    """

    xi: float = 1.0
    omega: float = 90.0
    discretisation: ObserverDiscretisation = "zoh"

    def __post_init__(self) -> None:
        _check_ranges(self, "observer", ("xi", "omega"))
        if self.discretisation not in ("zoh", "euler"):
            raise EngineError(
                f"observer.discretisation: must be 'zoh' or 'euler', got {self.discretisation!r}"
            )

    def gains(self, T1: float) -> tuple[float, float, float, float]:
        """Correction gains q1..q4 of eq. (18) for motor time constant ``T1``."""
        xi, w = self.xi, self.omega
        return (
            4.0 * T1 * xi * w,
            T1 * (4.0 * xi**2 + 2.0) * w**2,
            4.0 * T1 * xi * w**3,
            T1 * w**4,
        )


@dataclass(frozen=True)
class Scenario(_Validated):
    """A closed-loop experiment: reference step at t = 0, load step at ``load_time``.

    The default is the scoring scenario of MODEL.md section 5. The load step is applied from the
    first sample at or after ``load_time`` (it is a sampled, held input). ``noise_sigma`` is the
    standard deviation of Gaussian noise on the measured motor speed, drawn from a generator
    seeded with ``noise_seed``.
    """

    horizon: float = 2.0
    Ts: float = 0.5e-3
    wref: float = 1.0
    load: float = 1.0
    load_time: float = 1.0
    noise_sigma: float = 0.0
    noise_seed: int = 0

    def __post_init__(self) -> None:
        _check_ranges(
            self, "scenario", ("horizon", "Ts", "wref", "load", "load_time", "noise_sigma")
        )
        if (
            isinstance(self.noise_seed, bool)
            or not isinstance(self.noise_seed, int)
            or not 0 <= self.noise_seed <= MAX_NOISE_SEED
        ):
            raise EngineError(
                f"scenario.noise_seed: must be an integer in [0, 2**64 - 1], "
                f"got {self.noise_seed!r}"
            )
        if self.Ts > self.horizon / 10:
            raise EngineError(f"scenario.Ts: must be at most horizon/10, got {self.Ts!r}")
        if self.steps > 2_000_000:
            raise EngineError(
                f"scenario.horizon: too many samples ({self.steps}); at most 2,000,000"
            )

    @property
    def steps(self) -> int:
        """Number of samples N in the horizon (:func:`sample_count`)."""
        return sample_count(self.horizon, self.Ts)

    @property
    def load_step_index(self) -> int:
        """Index of the first sample that carries the load torque."""
        return int(math.ceil(self.load_time / self.Ts - 1e-9))


def sample_count(horizon: float, Ts: float) -> int:
    """Number of samples N of a horizon sampled every ``Ts``: ``round(horizon / Ts)``."""
    return int(round(horizon / Ts))


@dataclass(frozen=True)
class ObjectiveWeights(_Validated):
    """Weights of eq. (23): 0.8 on the four speed terms, 0.2 on the two torque terms."""

    tracking: float = 0.8
    torsion: float = 0.8
    robust_motor: float = 0.8
    robust_load: float = 0.8
    effort_nominal: float = 0.2
    effort_robust: float = 0.2

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(
                self, f.name, check_finite(f"weights.{f.name}", getattr(self, f.name), nonneg=True)
            )

    def as_tuple(self) -> tuple[float, ...]:
        """The weights in the order of the kernel's six accumulated terms."""
        return tuple(getattr(self, f.name) for f in fields(self))
