"""A problem object from a user — a dict or a JSON file — checked exactly as the HTTP API checks it.

The object is what a study's ``problem`` is over HTTP (``structure`` and any of ``plant``,
``observer``, ``scenario``, ``inertia``, ``weights``, ``bounds``, ``delay``, ``ideal_feedback``,
``error``, ``penalty``, ``divergence_limit``, ``tail_fraction``). :func:`check_problem` applies
the study spec's rules for a problem (an object of at most 64 keys with ``structure`` 1, 2 or 3,
finite JSON) and the engine's full validation (:func:`describe_for_submission`);
:func:`read_problem_file` reads one from a file first. Both raise :class:`InvalidProblem` with a
one-line message naming the field (and the file). ``drivetune --problem FILE.json`` and
``drivetune.Problem`` both come through here.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from pydantic import ValidationError

from drivetune.jobs.spec import PROBLEM_OBJECT, first_field_error
from drivetune.jobs.submission import InvalidProblem, describe_for_submission
from drivetune.strict_json import InvalidJson
from drivetune.strict_json import read_file as read_json_file

__all__ = ["InvalidProblem", "check_problem", "read_problem_file"]


def check_problem(data: Mapping[str, Any], *, describe: bool = True) -> None:
    """Validate a problem object as ``POST /api/v1/studies`` validates a study's ``problem``.

    ``describe=False`` checks the spec's rules only, for a caller whose
    :func:`~drivetune.jobs.submission.validate_submission` has the engine describe it next.

    Raises
    ------
    InvalidProblem
        Naming the offending field, e.g. ``plant.T2n: must be positive, got -1``.
    """
    if not isinstance(data, Mapping):
        raise InvalidProblem("problem", f"must be an object, got {type(data).__name__}")
    try:
        PROBLEM_OBJECT.validate_python(dict(data))
    except ValidationError as exc:
        error = first_field_error(exc, "problem.")
        raise InvalidProblem(error.field, error.detail) from None
    if describe:
        describe_for_submission(data)


def read_problem_file(path: str | os.PathLike[str], *, describe: bool = True) -> dict[str, Any]:
    """Read a problem file (one JSON object), check it (:func:`check_problem`, passing
    ``describe``), and return the object as written.

    Raises
    ------
    InvalidProblem
        Naming the file (unreadable, not UTF-8, not JSON, not an object) or the field.
    """
    try:
        data = read_json_file(path)
    except InvalidJson as exc:
        raise InvalidProblem("", str(exc)) from None
    if not isinstance(data, dict):
        raise InvalidProblem("", f"{path} must hold a JSON object, got {type(data).__name__}")
    try:
        check_problem(data, describe=describe)
    except InvalidProblem as exc:
        raise InvalidProblem(str(path), str(exc)) from None
    return data
