"""``--problem FILE.json``: the HTTP API's problem object, read from a file and validated alike.

The file holds one JSON object, exactly what a study's ``problem`` is over HTTP (``structure``
and any of ``plant``, ``observer``, ``scenario``, ``inertia``, ``weights``, ``bounds``,
``delay``, ``ideal_feedback``, ``error``, ``penalty``, ``divergence_limit``, ``tail_fraction``).
It passes the API's checks: the study spec's rules for a problem (an object of at most 64 keys
with ``structure`` 1, 2 or 3, finite JSON) and the engine's full validation through
:func:`drivetune.service.submission.describe_for_submission`. Any refusal is a one-line
:class:`~drivetune.cli.CliError` naming the file and the field.

The validation stack (pydantic, the study spec, the service's problem checks) loads only when a
file is given: a command run with ``--structure`` alone starts without it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from drivetune.cli import CliError

__all__ = ["add_problem_argument", "load_problem", "structure_of"]

HELP = (
    "a problem definition as JSON, the same object as a study's 'problem' over HTTP "
    "(structure, plant, observer, scenario, inertia, weights, bounds, ...)"
)


def add_problem_argument(parser: argparse.ArgumentParser) -> None:
    """Attach ``--problem FILE.json`` to a subcommand."""
    parser.add_argument("--problem", metavar="FILE.json", help=HELP)


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not allowed (JSON numbers must be finite)")


def load_problem(path: str) -> dict[str, Any]:
    """Read and validate a problem file; return the problem object as written.

    Raises
    ------
    CliError
        Naming the file (unreadable, not JSON, not an object) or the offending field.
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise CliError(f"--problem: cannot read {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise CliError(f"--problem: {path} is not UTF-8 text") from None
    try:
        data = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise CliError(
            f"--problem: {path} is not valid JSON: {exc.msg} (line {exc.lineno}, "
            f"column {exc.colno})"
        ) from None
    except ValueError as exc:
        raise CliError(f"--problem: {path}: {exc}") from None
    if not isinstance(data, dict):
        raise CliError(f"--problem: {path} must hold a JSON object, got {type(data).__name__}")
    from pydantic import ValidationError

    from drivetune.jobs.spec import parse_spec
    from drivetune.service.submission import InvalidProblem, describe_for_submission

    try:
        parse_spec(
            {"problem": data, "optimizer": {"name": "bioa"}, "budget": {"max_evals": 1}},
            operator_limits=False,
        )
    except ValidationError as exc:
        problems = [e for e in exc.errors() if e["loc"][:1] == ("problem",)]
        if problems:
            first = problems[0]
            where = ".".join(str(p) for p in first["loc"])
            message = str(first["msg"]).removeprefix("Value error, ")
            if not message.startswith(where):
                message = f"{where}: {message}"
            raise CliError(f"--problem: {path}: {message}") from None
    try:
        describe_for_submission(data)
    except InvalidProblem as exc:
        raise CliError(f"--problem: {path}: {exc}") from None
    return data


def structure_of(args: argparse.Namespace) -> tuple[int, dict[str, Any] | None]:
    """Resolve ``--structure`` and ``--problem``: the structure and the problem (if a file).

    One of them is needed; given both, they must agree.
    """
    problem = load_problem(args.problem) if args.problem is not None else None
    if problem is None:
        if args.structure is None:
            raise CliError("give --structure or --problem FILE.json")
        return int(args.structure), None
    structure = int(problem["structure"])
    if args.structure is not None and int(args.structure) != structure:
        raise CliError(
            f"--structure {args.structure} contradicts structure {structure} in {args.problem}"
        )
    return structure, problem
