"""Frozen, validated optimiser configurations and their JSON schemas.

Every optimiser declares its tunable parameters as a frozen dataclass deriving from
:class:`OptimizerConfig`, each field made with :func:`option`, which records its description and
its range. The one base class then gives every configuration the same behaviour, all of it from
one pydantic model of the fields (:meth:`OptimizerConfig.fields_model`, strict, finite numbers,
the declared limits), the project's one validation mechanism:

- construction validates every field with that model (``OptimizerError`` naming the field as
  :attr:`~drivetune.errors.FieldError.field`, the loc of the pydantic error);
- :meth:`OptimizerConfig.parse` accepts ``None``, an instance or a plain dict, rejecting unknown
  keys by name;
- :meth:`OptimizerConfig.json_schema` is the model's JSON schema, one property per field (type,
  default, bounds, description);
- :meth:`OptimizerConfig.convert_text` turns ``"30"`` into the field's JSON type for the CLI.
"""

from __future__ import annotations

import copy
import dataclasses
import numbers
import operator
import typing
from collections.abc import Mapping
from typing import Any, ClassVar, Self

import numpy as np
import pydantic

from drivetune.optimizers.errors import OptimizerError

__all__ = ["MAX_POPULATION", "OptimizerConfig", "option"]

MAX_POPULATION = 10_000
"""Largest population (candidates per iteration) of every optimiser's ``Config``.

More than 300 times the largest default (30, PSO, GWO and DE). One iteration is the unit of
progress reports and history rows, and a population of 10,000 on the longest horizon
(2·10^6 samples) is already many minutes of one core per iteration; the worker still stops inside
an iteration (:mod:`drivetune.jobs.chunks`). The API answers a larger one 422 and the CLI exits 2,
naming ``optimizer.config.population`` (``batch_size`` for random search)."""

#: The Python type pydantic reads a command-line value as, by the field's JSON schema type.
_TEXT_TYPES: dict[str, type] = {"boolean": bool, "integer": int, "number": float, "string": str}

#: The pydantic error types of a limit, and the option limit each one checks.
_LIMIT_ERRORS: dict[str, tuple[str, str]] = {
    "greater_than_equal": ("minimum", ">="),
    "less_than_equal": ("maximum", "<="),
    "greater_than": ("exclusiveMinimum", ">"),
    "less_than": ("exclusiveMaximum", "<"),
}
#: The pydantic constraint of each option limit.
_CONSTRAINTS = {
    "minimum": "ge",
    "maximum": "le",
    "exclusiveMinimum": "gt",
    "exclusiveMaximum": "lt",
}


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


def _plain_number(value: Any) -> Any:
    """``value`` as the Python scalar the strict model judges: a numpy scalar as its Python
    value, another integral or real number (not a bool) as an int or a float."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, numbers.Integral) and not isinstance(value, int):
        return operator.index(value)
    if isinstance(value, numbers.Real) and not isinstance(value, int | float):
        return float(value)
    return value


#: The order of a property's keys in the configuration schema (pydantic sorts them).
_PROPERTY_KEYS = ("type", "enum", "default", *_CONSTRAINTS, "description")


def _property_schema(prop: dict[str, Any]) -> dict[str, Any]:
    """One field's property of the model's JSON schema, in the configuration schema's form: no
    title, a nullable field as ``type: [T, "null"]`` (its ``enum`` ending in ``None``), the keys
    in :data:`_PROPERTY_KEYS`' order."""
    members = prop.get("anyOf")
    if members is not None:
        (inner,) = [m for m in members if m != {"type": "null"}]
        prop = {**prop, **inner, "type": [inner["type"], "null"]}
        if "enum" in inner:
            prop["enum"] = [*inner["enum"], None]
    return {key: prop[key] for key in _PROPERTY_KEYS if key in prop}


def _detail(error: Any, value: Any, prop: dict[str, Any]) -> str:
    """What is wrong with ``value``, by one pydantic error of its field (``prop``: the field's
    property of :meth:`OptimizerConfig.json_schema`, its type, choices and limits)."""
    kind = error["type"]
    types = prop["type"] if isinstance(prop["type"], list) else [prop["type"]]
    number = "number" in types
    if kind in _LIMIT_ERRORS:
        limit, symbol = _LIMIT_ERRORS[kind]
        plain = _plain_number(value)
        return f"must be {symbol} {prop[limit]}, got {float(plain) if number else plain!r}"
    if kind == "finite_number":
        return f"must be finite, got {float(value)!r}"
    if value is None:
        return "must not be null"
    choices = [c for c in prop.get("enum", ()) if c is not None]
    expected = "one of " + ", ".join(choices) if choices else types[0]
    if kind == "literal_error" and isinstance(value, str):
        return f"expected {expected}, got {value!r}"
    return f"expected {expected}, got {type(value).__name__} {value!r}"


@dataclasses.dataclass(frozen=True)
class OptimizerConfig:
    """Base of every optimiser's frozen ``Config``: validation, parsing and schema.

    Subclasses are frozen dataclasses whose fields are made with :func:`option`, and may
    override :meth:`check` for rules that involve several fields.
    """

    population_field: ClassVar[str] = "population"
    """The field holding the number of candidates of the first batch (the smallest budget)."""

    def __post_init__(self) -> None:
        given = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        properties = _schema(type(self))["properties"]  # TypeError: an unsupported field type
        model = _fields_model(type(self))
        try:
            checked = model.model_validate({k: _plain_number(v) for k, v in given.items()})
        except pydantic.ValidationError as exc:
            error = exc.errors()[0]
            name = str(error["loc"][0])
            raise OptimizerError(name, _detail(error, given[name], properties[name])) from None
        for name in given:
            object.__setattr__(self, name, getattr(checked, name))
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
        """Convert ``text`` to the JSON type of field ``key`` (unknown keys raise, named); its
        range and choices are checked when the configuration is built."""
        properties = _schema(cls)["properties"]
        if key not in properties:
            known = ", ".join(sorted(properties))
            raise OptimizerError("config", f"unknown key {key}; known: {known}")
        types = properties[key]["type"]
        nullable = isinstance(types, list)
        json_type = types[0] if nullable else types
        text = text.strip()
        if nullable and text.lower() in ("none", "null"):
            return None
        try:
            return pydantic.TypeAdapter(_TEXT_TYPES[json_type]).validate_python(text)
        except pydantic.ValidationError:
            raise OptimizerError(key, f"cannot read {text!r} as {json_type}") from None

    @classmethod
    def json_schema(cls) -> dict[str, Any]:
        """JSON schema (draft 2020-12) of the configuration: types, defaults, limits, meaning;
        the properties are those of :func:`fields_model`'s schema."""
        return copy.deepcopy(_schema(cls))

    @classmethod
    def fields_model(cls) -> type[pydantic.BaseModel]:
        """The pydantic model that validates the fields: strict types (an int passes as a float),
        finite numbers, the limits of :func:`option` (built once per class)."""
        return _fields_model(cls)


#: Each configuration class's fields model and JSON schema, built on first use.
_MODELS: dict[type[OptimizerConfig], type[pydantic.BaseModel]] = {}
_SCHEMAS: dict[type[OptimizerConfig], dict[str, Any]] = {}


def _fields_model(cls: type[OptimizerConfig]) -> type[pydantic.BaseModel]:
    if cls in _MODELS:
        return _MODELS[cls]
    hints = typing.get_type_hints(cls)
    fields: dict[str, Any] = {
        f.name: (
            hints[f.name],
            pydantic.Field(
                f.default,
                description=f.metadata.get("description", ""),
                **{_CONSTRAINTS[k]: v for k, v in f.metadata.get("limits", {}).items()},
            ),
        )
        for f in dataclasses.fields(cls)
    }
    config = pydantic.ConfigDict(strict=True, allow_inf_nan=False, extra="forbid")
    model = pydantic.create_model(f"{cls.__qualname__}Fields", __config__=config, **fields)
    _MODELS[cls] = model
    return model


def _schema(cls: type[OptimizerConfig]) -> dict[str, Any]:
    """The configuration schema of ``cls`` (shared: callers copy it), built once."""
    if cls in _SCHEMAS:
        return _SCHEMAS[cls]
    model = _fields_model(cls).model_json_schema()
    properties = {k: _property_schema(v) for k, v in model["properties"].items()}
    hints = typing.get_type_hints(cls)
    for name, prop in properties.items():  # a JSON scalar, a string Literal, or either or None
        types = prop.get("type")
        scalar = types if isinstance(types, str) else (types or [None])[0]
        if scalar not in _TEXT_TYPES or not all(
            isinstance(c, str) for c in prop.get("enum", ()) if c is not None
        ):
            raise TypeError(f"unsupported config annotation {hints[name]!r}")
    _SCHEMAS[cls] = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": f"{cls.__module__.rsplit('.', 1)[-1]}.{cls.__qualname__}",
        "description": (cls.__doc__ or "").strip().split("\n\n")[0],
        "type": "object",
        "properties": properties,
        "additionalProperties": False,
    }
    return _SCHEMAS[cls]
