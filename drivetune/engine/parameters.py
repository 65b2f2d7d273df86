"""Physical and design parameters of the two-mass drive, its observer and its controllers.

Everything here is a small frozen dataclass that validates itself: a bad value raises
:class:`~drivetune.engine.errors.EngineError` (a ``ValueError``) naming the field.
References are to Kahsay et al., *Energies* 2026, 19(1), 32 and to ``shared/MODEL.md``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Literal, Self, get_args

from drivetune.engine.errors import EngineError

DelayKind = Literal["lag", "transport"]
ObserverDiscretisation = Literal["zoh", "euler"]

#: The control structures (eqs. 2-3), the one statement of which exist: the HTTP schemas take
#: the type; the CLI's choices, the query limits and :func:`check_structure` its
#: :data:`STRUCTURES`.
Structure = Literal[1, 2, 3]
STRUCTURES: tuple[int, ...] = get_args(Structure)
#: ``"1, 2 or 3"``, for messages.
STRUCTURES_TEXT = f"{', '.join(map(str, STRUCTURES[:-1]))} or {STRUCTURES[-1]}"

#: The gains each control structure has, in the order of a candidate vector.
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
    """Return ``structure`` as an int, or raise naming the field if it is not one of
    :data:`STRUCTURES`."""
    if isinstance(structure, bool) or not isinstance(structure, int) or structure not in STRUCTURES:
        raise EngineError("structure", f"must be {STRUCTURES_TEXT}, got {structure!r}")
    return structure


#: Admissible ``[low, high]`` of every plant, observer and scenario field (seconds, p.u., 1/s):
#: wide around Table 2 and MODEL.md section 5, narrow enough that the loop can be discretised and
#: simulated in double precision. A zero ``low`` of a field that must be positive is exclusive.
FIELD_RANGES: dict[str, tuple[float, float]] = {
    "plant.T1": (1e-4, 100.0),
    "plant.T2n": (1e-4, 100.0),
    "plant.Tc": (1e-5, 10.0),
    "plant.torque_limit": (1e-3, 100.0),
    # The bench's imperfections (MODEL.md section 13); zero is "off".
    "plant.Dc": (0.0, 100.0),
    "plant.b1": (0.0, 100.0),
    "plant.b2": (0.0, 100.0),
    "plant.c1": (0.0, 10.0),
    "plant.c2": (0.0, 10.0),
    "plant.friction_width": (1e-6, 1.0),
    "plant.Ti": (0.0, 1.0),
    "observer.xi": (1e-3, 10.0),
    "observer.omega": (1e-2, 1e4),
    "observer.model_T1": (0.0, 100.0),
    "scenario.horizon": (1e-3, 1e3),
    "scenario.Ts": (1e-6, 0.1),
    "scenario.wref": (-10.0, 10.0),
    "scenario.load": (-10.0, 10.0),
    "scenario.load_time": (0.0, 1e3),
    "scenario.noise_sigma": (0.0, 1.0),
    "scenario.encoder_pulses": (0, 10**9),
    "scenario.rated_speed": (0.0, 1e5),
    "scenario.delay_samples": (0, 1000),
}

#: The integer-valued fields among :data:`FIELD_RANGES`.
INTEGER_FIELDS = frozenset({"scenario.encoder_pulses", "scenario.delay_samples"})

MAX_NOISE_SEED = 2**64 - 1


def check_finite(name: str, value: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    """Return ``value`` as a float; raise naming ``name`` if not finite (or not > 0 / >= 0).

    Only real numbers are accepted: ``True`` or ``"0.2"`` are refused, not converted.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise EngineError(name, f"must be a number, got {value!r}")
    try:
        number = float(value)
    except OverflowError:  # an int beyond the float range (e.g. 401 digits): not finite either
        number = math.inf
    if not math.isfinite(number):
        raise EngineError(name, f"must be finite, got {value!r}")
    if positive and number <= 0.0:
        raise EngineError(name, f"must be > 0, got {value!r}")
    if nonneg and number < 0.0:
        raise EngineError(name, f"must be >= 0, got {value!r}")
    return number


def check_range(name: str, value: Any) -> float:
    """Return ``value`` as a float inside ``FIELD_RANGES[name]``; raise naming field and range."""
    number = check_finite(name, value)
    low, high = FIELD_RANGES[name]
    if not low <= number <= high:
        raise EngineError(name, f"must lie in [{low:g}, {high:g}], got {value!r}")
    return number


def check_integer_range(name: str, value: Any) -> int:
    """Return ``value`` as an int inside ``FIELD_RANGES[name]``; raise naming field and range."""
    low, high = FIELD_RANGES[name]
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise EngineError(name, f"must be an integer, got {value!r}")
    if not low <= int(value) <= high:
        raise EngineError(name, f"must be an integer in [{low:g}, {high:g}], got {value!r}")
    return int(value)


def _check_ranges(obj: Any, prefix: str, names: tuple[str, ...]) -> None:
    for name in names:
        object.__setattr__(obj, name, check_range(f"{prefix}.{name}", getattr(obj, name)))


class _Validated:
    """Mixin: ``from_dict`` that rejects unknown keys, and ``to_dict``.

    ``OFF_BY_DEFAULT`` names fields that ``to_dict`` leaves out while they hold their default
    (the bench effects of MODEL.md section 13): a field added at its default must not change the
    canonical dict, and so the hash, of any existing problem.
    """

    OFF_BY_DEFAULT: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None, *, where: str = "") -> Self:
        if data is not None and not isinstance(data, dict):
            raise EngineError(where or cls.__name__, f"must be an object, got {data!r}")
        data = dict(data or {})
        known = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(data) - known)
        if unknown:
            prefix = f"{where}." if where else ""
            raise EngineError(f"{prefix}{unknown[0]}", f"unknown field (known: {sorted(known)})")
        return cls(**data)

    def to_dict(self) -> dict[str, Any]:
        return {
            f.name: getattr(self, f.name)
            for f in fields(self)  # type: ignore[arg-type]
            if f.name not in self.OFF_BY_DEFAULT or getattr(self, f.name) != f.default
        }


@dataclass(frozen=True)
class Plant(_Validated):
    """Two-mass plant of eq. (1): mechanical time constants in seconds (Table 2).

    Load-inertia variation is a scaling of ``T2``: ``T2 = scale * T2n``.

    The bench's imperfections (MODEL.md section 13), each off (zero) by default, so that eq. (1)
    stays the default plant:

    - ``Dc``: shaft damping, a torque ``Dc·(ω1 − ω2)`` (p.u. torque per p.u. speed) from the
      motor to the load;
    - ``b1``, ``b2``: viscous friction ``b·ω`` on the motor and on the load;
    - ``c1``, ``c2``: Coulomb friction ``c·tanh(ω/ε)`` (p.u. torque) with the smooth sign's
      width ``friction_width`` = ε (p.u. speed, default 0.001);
    - ``Ti``: first-order current loop, ``Ti·dme,applied/dt = me,cmd − me,applied`` (s).
    """

    OFF_BY_DEFAULT: ClassVar[tuple[str, ...]] = (
        "Dc",
        "b1",
        "b2",
        "c1",
        "c2",
        "friction_width",
        "Ti",
    )

    T1: float = 0.203
    T2n: float = 0.285
    Tc: float = 0.0026
    torque_limit: float = 3.0
    Dc: float = 0.0
    b1: float = 0.0
    b2: float = 0.0
    c1: float = 0.0
    c2: float = 0.0
    friction_width: float = 1e-3
    Ti: float = 0.0

    def __post_init__(self) -> None:
        _check_ranges(self, "plant", ("T1", "T2n", "Tc", "torque_limit", *self.OFF_BY_DEFAULT))

    @property
    def coulomb(self) -> bool:
        """Whether Coulomb friction acts on either mass (the plant is then nonlinear)."""
        return self.c1 != 0.0 or self.c2 != 0.0

    @property
    def bench_effects(self) -> bool:
        """Whether any of the bench's imperfections (MODEL.md section 13) is on."""
        return any(getattr(self, name) != 0.0 for name in ("Dc", "b1", "b2", "c1", "c2", "Ti"))

    def T2(self, scale: float) -> float:
        """Load time constant at inertia ``scale`` (multiples of ``T2n``)."""
        return check_finite("t2_scale", scale, positive=True) * self.T2n


@dataclass(frozen=True)
class Observer(_Validated):
    """Fourth-order integral disturbance observer (eqs. 17-22, MODEL.md section 3).

    ``discretisation`` is ``"zoh"`` (exact, with the inputs held over a sample; the default) or
    ``"euler"`` (forward Euler).

    ``model_T1`` is the motor time constant the observer models and is designed with (eqs. 17
    and 18); 0, the default, is the plant's ``T1``. A bench study's twin sets it: the bench runs
    the controller designed on the study's model while the twin's plant has the identified T1.
    """

    OFF_BY_DEFAULT: ClassVar[tuple[str, ...]] = ("model_T1",)

    xi: float = 1.0
    omega: float = 90.0
    discretisation: ObserverDiscretisation = "zoh"
    model_T1: float = 0.0

    def __post_init__(self) -> None:
        _check_ranges(self, "observer", ("xi", "omega", "model_T1"))
        if self.discretisation not in ("zoh", "euler"):
            raise EngineError(
                "observer.discretisation", f"must be 'zoh' or 'euler', got {self.discretisation!r}"
            )

    def motor_time_constant(self, plant_T1: float) -> float:
        """The T1 the observer models: ``model_T1``, or the plant's when it is 0."""
        return self.model_T1 if self.model_T1 > 0.0 else plant_T1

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

    The bench's measurement and computation (MODEL.md section 13), off (zero) by default:

    - ``encoder_pulses`` N and ``rated_speed`` ωN (rad/s, required with an encoder): the motor
      speed the controller sees is the difference of two quantised positions,
      ``(⌊θ1[k]/q⌋ − ⌊θ1[k−1]/q⌋)·q/Ts`` with ``q = 2π/(N·ωN)`` p.u.·s and ``θ1 = ∫ω1 dt``; the
      noise is added after quantisation (the paper's bench: N = 36,000);
    - ``delay_samples`` d: the torque computed at sample k is applied from sample k + d.
    """

    OFF_BY_DEFAULT: ClassVar[tuple[str, ...]] = ("encoder_pulses", "rated_speed", "delay_samples")

    horizon: float = 2.0
    Ts: float = 0.5e-3
    wref: float = 1.0
    load: float = 1.0
    load_time: float = 1.0
    noise_sigma: float = 0.0
    noise_seed: int = 0
    encoder_pulses: int = 0
    rated_speed: float = 0.0
    delay_samples: int = 0

    def __post_init__(self) -> None:
        _check_ranges(
            self,
            "scenario",
            ("horizon", "Ts", "wref", "load", "load_time", "noise_sigma", "rated_speed"),
        )
        for name in ("encoder_pulses", "delay_samples"):
            object.__setattr__(
                self, name, check_integer_range(f"scenario.{name}", getattr(self, name))
            )
        if self.encoder_pulses and self.rated_speed == 0.0:
            raise EngineError(
                "scenario.rated_speed", "required (> 0 rad/s) with scenario.encoder_pulses"
            )
        if (
            isinstance(self.noise_seed, bool)
            or not isinstance(self.noise_seed, int)
            or not 0 <= self.noise_seed <= MAX_NOISE_SEED
        ):
            raise EngineError(
                "scenario.noise_seed",
                f"must be an integer in [0, 2**64 - 1], got {self.noise_seed!r}",
            )
        if self.Ts > self.horizon / 10:
            raise EngineError("scenario.Ts", f"must be at most horizon/10, got {self.Ts!r}")
        if self.steps > 2_000_000:
            raise EngineError(
                "scenario.horizon", f"too many samples ({self.steps}); at most 2,000,000"
            )

    @property
    def steps(self) -> int:
        """Number of samples N in the horizon (:func:`sample_count`)."""
        return sample_count(self.horizon, self.Ts)

    @property
    def encoder_quantum(self) -> float:
        """The encoder's position step q = 2π/(N·ωN) in p.u.·s, or 0.0 without an encoder."""
        if not self.encoder_pulses:
            return 0.0
        return 2.0 * math.pi / (self.encoder_pulses * self.rated_speed)

    @property
    def bench_effects(self) -> bool:
        """Whether the encoder or the computation delay (MODEL.md section 13) is on."""
        return self.encoder_pulses != 0 or self.delay_samples != 0

    @property
    def load_step_index(self) -> int:
        """Index of the first sample that carries the load torque."""
        return int(math.ceil(self.load_time / self.Ts - 1e-9))

    @property
    def load_step_in_horizon(self) -> bool:
        """Whether the load step falls on a sample of the horizon (before its last sample); if
        not, no sample carries the load torque."""
        return self.load_step_index < self.steps

    def refuse_idle_load_step(self, field: str = "scenario.load_time") -> None:
        """Raise naming ``field`` when a nonzero load steps after the horizon's last sample:
        where a load time was *given*, a response without its load step is a mistake (the
        default load time past a horizon cut short is a response without one)."""
        if self.load != 0.0 and not self.load_step_in_horizon:
            raise EngineError(
                field,
                f"the load step at {self.load_time:g} s falls after the last sample of the "
                f"horizon {self.horizon:g} s (it would never act; a load of 0 asks for none)",
            )


def idle_loop_option(
    structure: int, *, delay: str | None, ideal_feedback: bool, observer_given: bool
) -> tuple[str, str] | None:
    """The loop option that would do nothing, as ``(option, why)``, or None: a delay (F(s))
    given on Structures 1 and 2, which have none; an observer given with ideal feedback, where
    none runs. The CLI passes any ``--delay`` given; the API passes ``"transport"`` only (the
    lag is what Structures 1 and 2 run without F(s), and the dashboard always sends one)."""
    if delay is not None and structure != 3:
        return "delay", f"only Structure 3 has F(s) (this is Structure {structure})"
    if ideal_feedback and observer_given:
        return "observer", "no observer runs with ideal feedback"
    return None


def measure_of(problem: Mapping[str, Any]) -> str:
    """What a study of the problem (its dict) is measured by: ``"hypervolume"`` when it names
    several objectives (:mod:`.objectives`; its runs' histories then hold the negated
    hypervolume), else ``"J"``. Here, with the parameters, so that the service reads it
    without loading the kernels."""
    return "hypervolume" if problem.get("objectives") else "J"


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
