"""The study specification: what a user submits (over HTTP or the CLI) to start a study.

The API validates request bodies with :class:`StudySpec` and the ``studies`` table stores the
validated spec as submitted. Hard limits are written into the fields; the operator's limits
(``DRIVETUNE_MAX_RUNS``, ``DRIVETUNE_MAX_EVALS``, ``DRIVETUNE_MAX_TOTAL_EVALS``) are checked by
validators against :func:`drivetune.jobs.settings.get_settings`, or against a
:class:`~drivetune.jobs.settings.JobSettings` passed as ``context={"settings": ...}``.
"""

from __future__ import annotations

import hashlib
import json
import math
import unicodedata
from typing import Annotated, Any

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    StrictStr,
    TypeAdapter,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from drivetune.engine.errors import EngineError
from drivetune.engine.parameters import check_structure
from drivetune.errors import FieldError
from drivetune.jobs.errors import InvalidJobArgument
from drivetune.jobs.selection import DEFAULT_RULE, DEFAULT_TOLERANCE, SELECTION_RULES
from drivetune.jobs.settings import (
    HARD_MAX_EVALS,
    HARD_MAX_RUNS,
    HARD_MAX_TOTAL_EVALS,
    HARD_MAX_TOTAL_SAMPLES,
    JobSettings,
    get_settings,
)

MAX_SEED = 2**63 - 1
"""Largest study seed (it is stored in a signed 64-bit column)."""

MAX_PROBLEM_DEPTH = 8
"""Deepest nesting of objects and arrays in ``problem`` (the engine's problem needs 3)."""

BIDI_CONTROLS = frozenset(
    "\u061c\u200e\u200f\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069"
)
"""Unicode's explicit bidirectional formatting characters: in a name they reorder what a
reader sees around it (a "Trojan Source" label), so a name may not hold them."""


def _depth(value: Any) -> int:
    """Nesting depth of a JSON value (a scalar is 0), counted without recursion."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(value, 0)]
    while stack:
        node, depth = stack.pop()
        children = (
            node.values() if isinstance(node, dict) else node if isinstance(node, list) else None
        )
        if children is None:
            continue
        deepest = max(deepest, depth + 1)
        if deepest > MAX_PROBLEM_DEPTH:
            break
        stack.extend((child, depth + 1) for child in children)
    return deepest


JsonScalar = (
    StrictBool | StrictInt | StrictFloat | Annotated[StrictStr, Field(max_length=200)] | None
)
ConfigValue = JsonScalar | Annotated[list[JsonScalar], Field(max_length=64)]


def _first_non_finite(value: Any) -> tuple[tuple[str, ...], float] | None:
    """The path and value of the first NaN or infinity in a JSON value (without recursion)."""
    stack: list[tuple[Any, tuple[str, ...]]] = [(value, ())]
    while stack:
        node, path = stack.pop()
        if isinstance(node, float) and not math.isfinite(node):
            return path, node
        if isinstance(node, dict):
            stack.extend((item, (*path, str(key))) for key, item in reversed(node.items()))
        elif isinstance(node, list):
            stack.extend(
                (item, (*path, str(index))) for index, item in reversed(list(enumerate(node)))
            )
    return None


def _storable_problem(value: dict[str, Any]) -> dict[str, Any]:
    """The spec's rules for a problem beyond its size: a structure (the engine's rule), a
    bounded depth, finite UTF-8 JSON; raise an :class:`InvalidJobArgument` naming the field."""
    try:  # the engine owns the rule
        check_structure(value.get("structure"))
    except EngineError as exc:
        raise InvalidJobArgument(exc.field, exc.detail).located("problem.") from None
    if _depth(value) > MAX_PROBLEM_DEPTH:
        raise InvalidJobArgument(
            "problem", f"must be nested at most {MAX_PROBLEM_DEPTH} levels deep"
        )
    non_finite = _first_non_finite(value)
    if non_finite is not None:  # JSON has no NaN or infinity: name the number, not the problem
        path, number = non_finite
        raise InvalidJobArgument(
            ".".join(("problem", *path)), f"must be a finite number, got {number!r}"
        )
    try:  # stored as UTF-8 JSON: a lone surrogate (not text) cannot be
        json.dumps(value, allow_nan=False, ensure_ascii=False).encode("utf-8")
    except (TypeError, ValueError) as exc:
        raise InvalidJobArgument("problem", f"must be finite JSON text: {exc}") from exc
    return value


ProblemObject = Annotated[
    dict[Annotated[str, Field(max_length=64)], Any],
    Field(max_length=64),
    AfterValidator(_storable_problem),
]
"""A study's ``problem`` as the spec accepts it (the engine validates it in full later)."""

PROBLEM_OBJECT: TypeAdapter[dict[str, Any]] = TypeAdapter(ProblemObject)
"""Validates a problem object alone, as :class:`StudySpec` validates its ``problem``."""


def first_field_error(exc: ValidationError, prefix: str = "") -> FieldError:
    """The first error of a pydantic validation as a :class:`FieldError`: the field from its
    location, or from the :class:`FieldError` a validator raised (taken as data, not text)."""
    error = exc.errors()[0]
    raised = error.get("ctx", {}).get("error")
    if isinstance(raised, FieldError):
        return raised
    where = ".".join(str(part) for part in error["loc"])
    detail = str(error["msg"]).removeprefix("Value error, ")
    return InvalidJobArgument(f"{prefix}{where}" if where else prefix.rstrip("."), detail)


def _settings(info: ValidationInfo) -> JobSettings:
    context = info.context or {}
    settings = context.get("settings")
    return settings if isinstance(settings, JobSettings) else get_settings()


class OptimizerSpec(BaseModel):
    """Which optimiser runs the study, and its configuration overrides."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: Annotated[str, Field(min_length=1, max_length=32, pattern=r"^[a-z][a-z0-9_]*$")]
    config: Annotated[
        dict[Annotated[str, Field(max_length=64)], ConfigValue], Field(max_length=64)
    ] = Field(default_factory=dict)


class BudgetSpec(BaseModel):
    """The evaluation budget of every run of the study."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    max_evals: Annotated[int, Field(ge=1, le=HARD_MAX_EVALS, strict=True)]

    # The spec's validators raise ValueError, pydantic's protocol: the ValidationError carries
    # the field's location as data (loc), which the API's errors[] and the CLI report.
    @field_validator("max_evals")
    @classmethod
    def _within_operator_limit(cls, value: int, info: ValidationInfo) -> int:
        limit = _settings(info).max_evals
        if value > limit:
            raise ValueError(f"max_evals must be at most {limit} (DRIVETUNE_MAX_EVALS)")
        return value


class SelectionSpec(BaseModel):
    """How the preferred run is chosen when the study ends (see :mod:`drivetune.jobs.selection`)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    tolerance: Annotated[float, Field(ge=0.0, le=10.0, allow_inf_nan=False, strict=True)] = (
        DEFAULT_TOLERANCE
    )
    rule: StrictStr = DEFAULT_RULE

    @field_validator("rule")
    @classmethod
    def _known_rule(cls, value: str) -> str:
        if value not in SELECTION_RULES:
            raise ValueError(f"rule must be one of {', '.join(SELECTION_RULES)}")
        return value


class StudySpec(BaseModel):
    """A tuning study: problem, optimiser, budget, number of independent runs and seed.

    Attributes
    ----------
    problem
        The engine's problem definition, ``{"structure": 1 | 2 | 3, ...optional overrides}``;
        validated in full by ``drivetune.engine.Problem.from_dict`` when the study is enqueued.
    optimizer
        Optimiser name and configuration overrides.
    budget
        Objective evaluations per run (identical for every run).
    runs
        Number of independent runs (the paper uses 12).
    seed
        Study seed; run ``i`` uses ``SeedSequence(seed).spawn(runs)[i]``.
    name
        Optional human-readable label.
    selection
        Tolerance and rule of the preferred-run choice (stored with the study).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    problem: ProblemObject
    optimizer: OptimizerSpec
    budget: BudgetSpec
    runs: Annotated[int, Field(ge=1, le=HARD_MAX_RUNS, strict=True)] = 12
    seed: Annotated[int, Field(ge=0, le=MAX_SEED, strict=True)] = 0
    name: Annotated[StrictStr | None, Field(max_length=200)] = None
    selection: SelectionSpec = Field(default_factory=SelectionSpec)

    @field_validator("name")
    @classmethod
    def _printable_name(cls, value: str | None) -> str | None:
        if value is None:
            return value
        for character in value:
            category = unicodedata.category(character)
            if category in ("Cc", "Cs", "Zl", "Zp") or character in BIDI_CONTROLS:
                raise ValueError(
                    f"name must not contain control, bidirectional-formatting or line-separator "
                    f"characters (found U+{ord(character):04X}"
                    f"{' NUL' if character == chr(0) else ''})"
                )
        return value

    @field_validator("runs")
    @classmethod
    def _runs_within_operator_limit(cls, value: int, info: ValidationInfo) -> int:
        limit = _settings(info).max_runs
        if value > limit:
            raise ValueError(f"runs must be at most {limit} (DRIVETUNE_MAX_RUNS)")
        return value

    @model_validator(mode="after")
    def _total_cost_within_limit(self, info: ValidationInfo) -> StudySpec:
        limit = _settings(info).max_total_evals
        total = self.runs * self.budget.max_evals
        if total > limit:  # located at runs (the CLI and the Python API name their argument)
            raise InvalidJobArgument(
                "runs",
                f"runs × budget.max_evals = {total} exceeds {limit} (DRIVETUNE_MAX_TOTAL_EVALS)",
            )
        return self

    @property
    def structure(self) -> int:
        """The control structure of the problem (1, 2 or 3)."""
        return int(self.problem["structure"])

    def to_json_dict(self) -> dict[str, Any]:
        """Return the spec as a JSON-safe dict (what the ``studies`` row stores)."""
        return self.model_dump(mode="json")

    def fingerprint(
        self,
        canonical_problem: dict[str, Any] | None = None,
        canonical_config: dict[str, Any] | None = None,
    ) -> str:
        """Return the sha256 hex digest of the canonical JSON of the spec.

        Two submissions with the same idempotency key must have the same fingerprint.

        Parameters
        ----------
        canonical_problem
            The problem with every default filled in (the engine's canonical form, see
            :func:`drivetune.jobs.problems.describe_problem`), so that ``{"plant": {}}`` and no
            plant are the same request; the problem as submitted when omitted.
        canonical_config
            The optimiser's configuration with every default filled in, so that ``{}`` and the
            defaults spelled out are the same request; the overrides as submitted when omitted.
        """
        data = self.to_json_dict()
        if canonical_problem is not None:
            data["problem"] = canonical_problem
        if canonical_config is not None:
            data["optimizer"]["config"] = canonical_config
        canonical = json.dumps(data, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


_NO_OPERATOR_LIMITS = JobSettings.model_construct(
    max_runs=HARD_MAX_RUNS,
    max_evals=HARD_MAX_EVALS,
    max_total_evals=HARD_MAX_TOTAL_EVALS,
    max_total_samples=HARD_MAX_TOTAL_SAMPLES,
)


def parse_spec(
    data: Any, settings: JobSettings | None = None, *, operator_limits: bool = True
) -> StudySpec:
    """Validate a study spec (a dict or a :class:`StudySpec`).

    Parameters
    ----------
    data
        The submitted spec.
    settings
        Limits to check against; the process settings when omitted.
    operator_limits
        False to check the hard limits only: a stored study keeps running after an operator
        lowers ``DRIVETUNE_MAX_*``.

    Returns
    -------
    StudySpec
        The validated spec.

    Raises
    ------
    pydantic.ValidationError
        (a ``ValueError``) naming the bad field.
    """
    if isinstance(data, StudySpec):
        data = data.to_json_dict()
    if not operator_limits:
        settings = _NO_OPERATOR_LIMITS
    context = {"settings": settings} if settings is not None else None
    return StudySpec.model_validate(data, context=context)
