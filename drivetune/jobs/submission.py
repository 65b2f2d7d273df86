"""Checks a submitted study passes before anything is written, beyond :class:`StudySpec`.

:func:`validate_submission` runs the operator's limits, the optimiser's own configuration
validation (unknown optimisers and keys, ranges, a budget of at least one population) and rejects
text the databases cannot store (NUL characters). The problem is validated by the engine when the
study is enqueued, through :func:`describe_for_submission`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from drivetune.errors import FieldError
from drivetune.jobs.errors import JobsError
from drivetune.jobs.problems import ProblemInfo, describe_problem, optimizer_mismatch
from drivetune.jobs.settings import JobSettings
from drivetune.jobs.spec import StudySpec, parse_spec
from drivetune.optimizers import REGISTRY, OptimizerError, get_optimizer


class InvalidSubmission(JobsError, FieldError):
    """A study the jobs layer refuses, naming the offending field (:attr:`field`)."""


class InvalidProblem(InvalidSubmission):
    """The engine refused the study's problem."""


def _field_and_detail(exc: Exception) -> tuple[str, str]:
    """The field and detail of a refusal (a ``TypeError`` names no field)."""
    return (exc.field, exc.detail) if isinstance(exc, FieldError) else ("", str(exc))


def find_nul(value: Any, where: str = "body") -> str | None:
    """Return the path of the first string (or key) containing a NUL character, else None."""
    if isinstance(value, str):
        return where if "\x00" in value else None
    if isinstance(value, Mapping):
        for key, item in value.items():
            path = f"{where}.{key}"
            if isinstance(key, str) and "\x00" in key:
                return path
            found = find_nul(item, path)
            if found:
                return found
        return None
    if isinstance(value, list | tuple):
        for index, item in enumerate(value):
            found = find_nul(item, f"{where}[{index}]")
            if found:
                return found
    return None


@dataclass(frozen=True)
class Submission:
    """A study validated once at the edge: the spec, and its problem as the engine described
    it (canonical form, hash, bounds, cost), handed down to store or run it."""

    spec: StudySpec
    info: ProblemInfo


def validate_submission(spec: StudySpec | Mapping[str, Any], settings: JobSettings) -> Submission:
    """Return the spec re-validated against ``settings`` with its described problem; raise
    naming the bad field.

    Raises
    ------
    pydantic.ValidationError
        When a limit of ``settings`` is exceeded (runs, max_evals, runs × max_evals).
    InvalidSubmission
        For NUL characters in text, an optimiser configuration its optimiser rejects, a
        problem the engine cannot discretise and simulate (:class:`InvalidProblem`), or more
        simulated samples than ``settings.max_total_samples``.
    """
    checked = parse_spec(spec, settings)
    data = checked.to_json_dict()
    nul = find_nul(data)
    if nul is not None:
        raise InvalidSubmission(nul, "must not contain NUL characters")
    info = describe_for_submission(checked.problem)  # what is tuned, before how much of it
    try:
        optimizer = get_optimizer(checked.optimizer.name)
    except OptimizerError:
        raise InvalidSubmission(
            "optimizer.name",
            f"unknown optimiser {checked.optimizer.name!r}; known: {', '.join(REGISTRY)}",
        ) from None
    try:
        config = optimizer.config_class.parse(dict(checked.optimizer.config))
    except (OptimizerError, TypeError) as exc:
        whole = isinstance(exc, OptimizerError) and exc.field == "config"
        error = InvalidSubmission(*_field_and_detail(exc))
        raise error.located("optimizer." if whole else "optimizer.config.") from None
    try:  # the optimiser owns the rule
        config.check_budget(checked.budget.max_evals)
    except OptimizerError as exc:
        raise InvalidSubmission(exc.field, exc.detail).located("budget.") from None
    mismatch = optimizer_mismatch(optimizer.name, optimizer.multi_objective, info.objectives)
    if mismatch is not None:
        raise InvalidSubmission(*mismatch)
    check_samples(checked, info, settings)
    return Submission(checked, info)


def check_samples(spec: StudySpec, info: ProblemInfo, settings: JobSettings) -> None:
    """Refuse a study that simulates more samples than ``settings.max_total_samples``."""
    per_run = spec.budget.max_evals * info.samples_per_evaluation
    total = spec.runs * per_run
    if total > settings.max_total_samples:
        raise InvalidSubmission(
            "runs",
            f"runs × budget.max_evals × samples per evaluation = {spec.runs} × "
            f"{spec.budget.max_evals} × {info.samples_per_evaluation} = {total} simulated "
            f"samples exceeds {settings.max_total_samples} (DRIVETUNE_MAX_TOTAL_SAMPLES); "
            "shorten the horizon, raise Ts or lower the budget",
        )


def describe_for_submission(problem: Mapping[str, Any]) -> ProblemInfo:
    """Describe a problem with the engine; any refusal becomes :class:`InvalidProblem`."""
    try:
        return describe_problem(problem)
    except (TypeError, ValueError) as exc:
        raise InvalidProblem(*_field_and_detail(exc)).located("problem.") from None
