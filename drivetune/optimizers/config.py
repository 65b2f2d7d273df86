"""Frozen, validated optimiser configurations and their JSON schemas.

Every optimiser declares its tunable parameters as a frozen dataclass deriving from
:class:`OptimizerConfig`, each field made with :func:`option`, which records its description and
its range. The one base class then gives every configuration the same behaviour:

- construction type-checks and range-checks every field (``OptimizerError`` naming the field);
- :meth:`OptimizerConfig.parse` accepts ``None``, an instance or a plain dict, rejecting unknown
  keys by name;
- :meth:`OptimizerConfig.json_schema` describes the fields (type, default, bounds, description);
- :meth:`OptimizerConfig.convert_text` turns ``"30"`` into the field's type for the CLI.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import types
import typing
from collections.abc import Callable, Mapping
from typing import Any, ClassVar, Literal, Self

from drivetune.optimizers.errors import OptimizerError

__all__ = ["MAX_POPULATION", "OptimizerConfig", "option"]

MAX_POPULATION = 10_000
"""Largest population (candidates per iteration) of every optimiser's ``Config``.

More than 300 times the largest default (30, PSO, GWO and DE). One iteration is the unit of
progress reports and history rows, and a population of 10,000 on the longest horizon
(2·10^6 samples) is already many minutes of one core per iteration; the worker still stops inside
an iteration (:mod:`drivetune.jobs.chunks`). The API answers a larger one 422 and the CLI exits 2,
naming ``optimizer.config.population`` (``batch_size`` for random search)."""

_JSON_TYPES: dict[type, str] = {bool: "boolean", int: "integer", float: "number", str: "string"}


def option(
    default: Any,
    description: str,
    *,
    minimum: float | None = None,
    maximum: float | None = None,
    exclusive_minimum: float | None = None,
    exclusive_maximum: float | None = None,
) -> Any:
    """Declare one configuration field.

    Parameters
    ----------
    default
        The documented default.
    description
        What the field means, with the literature's symbol where there is one.
    minimum, maximum
        Inclusive numeric limits (``None``: unbounded).
    exclusive_minimum, exclusive_maximum
        Exclusive numeric limits (``None``: unbounded).

    Returns
    -------
    dataclasses.Field
        A dataclass field carrying the limits and the description as metadata.
    """
    limits = {
        "minimum": minimum,
        "maximum": maximum,
        "exclusiveMinimum": exclusive_minimum,
        "exclusiveMaximum": exclusive_maximum,
    }
    metadata = {
        "description": description,
        "limits": {k: v for k, v in limits.items() if v is not None},
    }
    return dataclasses.field(default=default, metadata=metadata)


@dataclasses.dataclass(frozen=True)
class _FieldType:
    """The declared type of a field, reduced to what validation needs."""

    base: type
    choices: tuple[str, ...] | None
    nullable: bool

    @classmethod
    def of(cls, annotation: Any) -> _FieldType:
        args = typing.get_args(annotation)
        if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
            inner = [a for a in args if a is not type(None)]
            if len(inner) != 1:
                raise TypeError(f"unsupported config annotation {annotation!r}")
            return dataclasses.replace(cls.of(inner[0]), nullable=True)
        if typing.get_origin(annotation) is Literal:
            if not all(isinstance(a, str) for a in args):
                raise TypeError(f"only string Literals are supported, not {annotation!r}")
            return cls(str, tuple(args), False)
        if annotation in _JSON_TYPES:
            return cls(annotation, None, False)
        raise TypeError(f"unsupported config annotation {annotation!r}")

    def coerce(self, name: str, value: Any) -> Any:
        """Return ``value`` as this type, or raise an error naming ``name``."""
        if value is None:
            if self.nullable:
                return None
            raise OptimizerError(name, "must not be null")
        if self.base is bool:
            ok = isinstance(value, bool)
        elif self.base is int:
            ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
        elif self.base is float:
            ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
        else:
            ok = isinstance(value, str)
        if not ok:
            expected = (
                "one of " + ", ".join(self.choices) if self.choices else _JSON_TYPES[self.base]
            )
            raise OptimizerError(
                f"{name}", f"expected {expected}, got {type(value).__name__} {value!r}"
            )
        value = self.base(value)
        if self.base is float and not math.isfinite(value):
            raise OptimizerError(name, f"must be finite, got {value!r}")
        if self.choices is not None and value not in self.choices:
            raise OptimizerError(
                f"{name}", f"expected one of {', '.join(self.choices)}, got {value!r}"
            )
        return value

    def from_text(self, name: str, text: str) -> Any:
        """Convert a command-line string to this type (then :meth:`coerce` checks it)."""
        text = text.strip()
        if self.nullable and text.lower() in ("none", "null"):
            return None
        try:
            if self.base is bool:
                lowered = text.lower()
                if lowered not in ("true", "false", "1", "0", "yes", "no"):
                    raise ValueError(text)
                return lowered in ("true", "1", "yes")
            return self.base(text)
        except ValueError:
            raise OptimizerError(
                f"{name}", f"cannot read {text!r} as {_JSON_TYPES[self.base]}"
            ) from None

    def schema(self) -> dict[str, Any]:
        base_type = _JSON_TYPES[self.base]
        json_type: str | list[str] = [base_type, "null"] if self.nullable else base_type
        out: dict[str, Any] = {"type": json_type}
        if self.choices is not None:
            out["enum"] = list(self.choices) + ([None] if self.nullable else [])
        return out


_LIMIT_CHECKS: dict[str, tuple[Callable[[Any, Any], bool], str]] = {
    "minimum": (lambda v, b: v >= b, ">="),
    "maximum": (lambda v, b: v <= b, "<="),
    "exclusiveMinimum": (lambda v, b: v > b, ">"),
    "exclusiveMaximum": (lambda v, b: v < b, "<"),
}


@dataclasses.dataclass(frozen=True)
class OptimizerConfig:
    """Base of every optimiser's frozen ``Config``: validation, parsing and schema.

    Subclasses are frozen dataclasses whose fields are made with :func:`option`, and may
    override :meth:`check` for rules that involve several fields.
    """

    population_field: ClassVar[str] = "population"
    """The field holding the number of candidates of the first batch (the smallest budget)."""

    def __post_init__(self) -> None:
        hints = typing.get_type_hints(type(self))
        for f in dataclasses.fields(self):
            value = _FieldType.of(hints[f.name]).coerce(f.name, getattr(self, f.name))
            for key, bound in f.metadata.get("limits", {}).items():
                holds, symbol = _LIMIT_CHECKS[key]
                if value is not None and not holds(value, bound):
                    raise OptimizerError(f.name, f"must be {symbol} {bound}, got {value!r}")
            object.__setattr__(self, f.name, value)
        self.check()

    def check(self) -> None:
        """Cross-field rules; raise :class:`OptimizerError` naming the field. Default: none."""

    def require_ordered(self, low: str, high: str) -> None:
        """Raise an error naming ``high`` unless field ``low`` <= field ``high``."""
        if getattr(self, high) < getattr(self, low):
            raise OptimizerError(
                high, f"must be >= {low}={getattr(self, low)!r}, got {getattr(self, high)!r}"
            )

    @property
    def initial_evaluations(self) -> int:
        """Size of the first batch: a budget below it cannot start a run."""
        return int(getattr(self, self.population_field))

    def check_budget(self, max_evals: int) -> None:
        """Raise an error naming ``max_evals`` if it is smaller than the first batch."""
        if max_evals < self.initial_evaluations:
            raise OptimizerError(
                "max_evals",
                f"budget of {max_evals} evaluations is smaller than one "
                f"population ({self.population_field}={self.initial_evaluations})",
            )

    @classmethod
    def parse(cls, config: Mapping[str, Any] | OptimizerConfig | None) -> Self:
        """Return a validated instance from ``None`` (defaults), an instance or a mapping.

        Raises
        ------
        OptimizerError
            For an unknown key (named), a value of the wrong type or out of range (named), or
            an instance of another optimiser's ``Config``.
        """
        if config is None:
            return cls()
        if isinstance(config, cls):
            return config
        if isinstance(config, OptimizerConfig):
            raise OptimizerError(
                "config",
                f"expected {cls.__module__}.{cls.__qualname__} or a dict, "
                f"got {type(config).__module__}.{type(config).__qualname__}",
            )
        if not isinstance(config, Mapping):
            raise OptimizerError("config", f"expected a dict, got {type(config).__name__}")
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(str(k) for k in config if k not in known)
        if unknown:
            raise OptimizerError(
                "config", f"unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}"
            )
        return cls(**config)

    @classmethod
    def convert_text(cls, key: str, text: str) -> Any:
        """Convert ``text`` to the type of field ``key`` (unknown keys raise, named)."""
        fields = {f.name: f for f in dataclasses.fields(cls)}
        if key not in fields:
            raise OptimizerError("config", f"unknown key {key}; known: {', '.join(sorted(fields))}")
        return _FieldType.of(typing.get_type_hints(cls)[key]).from_text(key, text)

    @classmethod
    def json_schema(cls) -> dict[str, Any]:
        """JSON schema (draft 2020-12) of the configuration: types, defaults, limits, meaning."""
        hints = typing.get_type_hints(cls)
        properties: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            prop = _FieldType.of(hints[f.name]).schema()
            prop["default"] = f.default
            prop.update(f.metadata.get("limits", {}))
            prop["description"] = f.metadata.get("description", "")
            properties[f.name] = prop
        return {
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": f"{cls.__module__.rsplit('.', 1)[-1]}.{cls.__qualname__}",
            "description": (cls.__doc__ or "").strip().split("\n\n")[0],
            "type": "object",
            "properties": properties,
            "additionalProperties": False,
        }
