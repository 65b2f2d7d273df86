"""The simulated bench's drive: its true parameters, as a JSON file gives them.

The mechanics are MODEL.md section 13's standard forms (eq. 1 plus the bench's imperfections),
in p.u. and seconds::

    T1·dω1/dt = me,applied − ms − Dc·(ω1 − ω2) − b1·ω1 − c1·tanh(ω1/ε)
    T2·dω2/dt = ms + Dc·(ω1 − ω2) − mL − b2·ω2 − c2·tanh(ω2/ε)
    Tc·dms/dt = ω1 − ω2
    Ti·dme,applied/dt = me,cmd(t − d·Ts) − me,applied      (Ti = 0: applied = command)

with the applied torque clamped to ``±torque_limit`` (the inverter's current limit). Unlike the
tuning model, ``T2`` is the bench's own load time constant (no inertia scale): a bench is one
machine.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from drivetune.errors import FieldError
from drivetune.strict_json import InvalidJson
from drivetune.strict_json import read_file as read_json_file


class TestbenchError(FieldError):
    """A bench file, an experiment or a controller that the simulated bench cannot run."""

    __test__ = False  # not a pytest test class, despite its name


#: Admissible ``[low, high]`` of every real field; a 0 ``low`` of a time constant is exclusive.
_RANGES: dict[str, tuple[float, float]] = {
    "T1": (1e-4, 100.0),
    "T2": (1e-4, 100.0),
    "Tc": (1e-5, 10.0),
    "Dc": (0.0, 100.0),
    "b1": (0.0, 100.0),
    "b2": (0.0, 100.0),
    "c1": (0.0, 10.0),
    "c2": (0.0, 10.0),
    "friction_width": (1e-6, 1.0),
    "Ti": (0.0, 1.0),
    "rated_speed": (1e-3, 1e5),
    "noise_sigma": (0.0, 1.0),
    "torque_limit": (1e-3, 100.0),
}


@dataclass(frozen=True)
class BenchDrive:
    """The true drive of a simulated bench (defaults: the paper's Table 2 plant, ideal).

    Parameters
    ----------
    T1, T2, Tc : float
        Motor, load and shaft time constants (s), eq. (1).
    Dc : float
        Shaft damping: a torque ``Dc·(ω1 − ω2)`` (p.u. per p.u. speed).
    b1, b2 : float
        Viscous friction on the motor and the load (p.u. torque per p.u. speed).
    c1, c2 : float
        Coulomb friction on the motor and the load (p.u. torque), with the smooth sign
        ``tanh(ω/friction_width)``.
    friction_width : float
        ε of the smooth sign (p.u. speed).
    Ti : float
        Current-loop time constant (s); 0 applies the torque reference at once.
    delay_samples : int
        Computation delay: the torque computed at sample ``k`` reaches the current loop at
        ``k + delay_samples``.
    encoder_pulses : int or None
        Pulses per revolution of the motor and the load encoder; None measures the true speeds.
    rated_speed : float
        The speed that is 1 p.u. (rad/s); sets the encoder's step in p.u. (MODEL.md section 13).
    noise_sigma : float
        Standard deviation of Gaussian noise added to each measured speed after quantisation.
    torque_limit : float
        The inverter's limit on the applied torque (p.u.).
    """

    T1: float = 0.203
    T2: float = 0.285
    Tc: float = 0.0026
    Dc: float = 0.0
    b1: float = 0.0
    b2: float = 0.0
    c1: float = 0.0
    c2: float = 0.0
    friction_width: float = 1e-3
    Ti: float = 0.0
    delay_samples: int = 0
    encoder_pulses: int | None = None
    rated_speed: float = 314.16
    noise_sigma: float = 0.0
    torque_limit: float = 3.0

    def __post_init__(self) -> None:
        for name, (low, high) in _RANGES.items():
            object.__setattr__(self, name, real_in_range(name, getattr(self, name), low, high))
        object.__setattr__(self, "delay_samples", _integer("delay_samples", self.delay_samples))
        if self.encoder_pulses is not None:
            pulses = _integer("encoder_pulses", self.encoder_pulses)
            if pulses < 1:
                raise TestbenchError("encoder_pulses", f"must be at least 1, got {pulses}")
            object.__setattr__(self, "encoder_pulses", pulses)

    @property
    def encoder_step(self) -> float | None:
        """The encoders' position step ``q = 2π/(N·ωN)`` in p.u.·s, or None without encoders."""
        if self.encoder_pulses is None:
            return None
        return 2.0 * math.pi / (self.encoder_pulses * self.rated_speed)

    @classmethod
    def from_dict(cls, data: Any) -> BenchDrive:
        """Build from a JSON object; unknown keys are refused, naming the first."""
        if not isinstance(data, dict):
            raise TestbenchError("bench", f"must be a JSON object, got {type(data).__name__}")
        known = [f.name for f in fields(cls)]
        unknown = sorted(set(data) - set(known))
        if unknown:
            raise TestbenchError(unknown[0], f"unknown bench field (known: {known})")
        return cls(**data)

    @classmethod
    def from_file(cls, path: str | Path) -> BenchDrive:
        """Read a bench file (a JSON object of :class:`BenchDrive`'s fields)."""
        try:
            data = read_json_file(path)
        except InvalidJson as exc:
            raise TestbenchError("bench", str(exc)) from None
        return cls.from_dict(data)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def real_in_range(name: str, value: Any, low: float, high: float) -> float:
    """``value`` as a float in ``[low, high]``, or a :class:`TestbenchError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TestbenchError(name, f"must be a number, got {value!r}")
    try:
        number = float(value)
    except OverflowError:  # an integer beyond the doubles
        number = math.inf
    if not (math.isfinite(number) and low <= number <= high):
        raise TestbenchError(name, f"must lie in [{low:g}, {high:g}], got {value!r}")
    return number


def _integer(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 10**6:
        raise TestbenchError(name, f"must be an integer in [0, 1000000], got {value!r}")
    return value
