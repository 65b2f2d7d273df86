"""``--problem FILE.json``: the HTTP API's problem object, read from a file and validated alike.

The file holds one JSON object, exactly what a study's ``problem`` is over HTTP (``structure``
and any of ``plant``, ``observer``, ``scenario``, ``inertia``, ``weights``, ``bounds``,
``delay``, ``ideal_feedback``, ``error``, ``penalty``, ``divergence_limit``, ``tail_fraction``).
It passes the API's checks (:mod:`drivetune.jobs.problem_input`, which ``drivetune.Problem``
uses too). Any refusal is a one-line :class:`~drivetune.cli.CliError` naming the file and the
field.

The validation stack (pydantic, the study spec, the service's problem checks) loads only when a
file is given: a command run with ``--structure`` alone starts without it.
"""

from __future__ import annotations

import argparse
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


def load_problem(path: str, *, describe: bool = True) -> dict[str, Any]:
    """Read and validate a problem file; return the problem object as written (``describe``:
    see :func:`~drivetune.jobs.problem_input.check_problem`).

    Raises
    ------
    CliError
        Naming the file (unreadable, not JSON, not an object) or the offending field.
    """
    from drivetune.jobs.problem_input import InvalidProblem, read_problem_file

    try:
        return read_problem_file(path, describe=describe)
    except InvalidProblem as exc:
        raise CliError(f"--problem: {exc}") from None


def structure_of(
    args: argparse.Namespace, *, describe: bool = True
) -> tuple[int, dict[str, Any] | None]:
    """Resolve ``--structure`` and ``--problem``: the structure and the problem (if a file).

    One of them is needed; given both, they must agree (``describe``: see :func:`load_problem`).
    """
    problem = load_problem(args.problem, describe=describe) if args.problem is not None else None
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
