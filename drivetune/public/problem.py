"""``drivetune.Problem``: a tuning problem, the same object a study's ``problem`` is over HTTP.

A :class:`Problem` holds that JSON object (``structure`` and any of ``plant``, ``observer``,
``scenario``, ``inertia``, ``weights``, ``bounds``, ``delay``, ``ideal_feedback``, ``error``,
``penalty``, ``divergence_limit``, ``tail_fraction``), checked when it is made exactly as
``POST /api/v1/studies`` and ``drivetune --problem`` check it
(:mod:`drivetune.jobs.problem_input`). What the fields mean: MODEL.md and the engine's
:class:`drivetune.engine.Problem`, which :meth:`Problem.engine_problem` builds.
"""

from __future__ import annotations

import copy
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from drivetune.jobs.problem_input import InvalidProblem, check_problem, read_problem_file

if TYPE_CHECKING:
    from drivetune.engine.problem import Problem as EngineProblem

__all__ = ["InvalidProblem", "Problem", "ProblemLike", "as_problem"]


class Problem:
    """A tuning problem: a control structure, its drive, scenario, objective and search box.

    Parameters
    ----------
    structure : int
        Control structure 1, 2 or 3 (the paper's eqs. 2-3).
    **fields
        Any other field of the HTTP problem object, as plain JSON values, e.g.
        ``plant={"T2n": 0.57, "Tc": 0.005}``, ``bounds={"kp": [0, 40]}``,
        ``scenario={"wref": 0.5}``; omitted fields take the paper's values.

    Raises
    ------
    InvalidProblem
        A ``ValueError`` naming the offending field, e.g. ``plant.T2n: ...``.

    Examples
    --------
    >>> import drivetune
    >>> drive = drivetune.Problem(structure=1, plant={"T2n": 0.57, "Tc": 0.005})
    >>> drive.structure
    1
    >>> drivetune.Problem.from_dict({"structure": 3}).to_dict()
    {'structure': 3}
    """

    __slots__ = ("_data",)

    def __init__(self, structure: int, **fields: Any) -> None:
        data = {"structure": structure, **fields}
        check_problem(data)
        self._data: dict[str, Any] = copy.deepcopy(data)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Problem:
        """The problem of a JSON-style mapping (a study's ``problem`` over HTTP)."""
        if not isinstance(data, Mapping):
            raise InvalidProblem("problem", f"must be an object, got {type(data).__name__}")
        if "structure" not in data:
            raise InvalidProblem("structure", "missing")
        fields = {str(k): v for k, v in data.items() if k != "structure"}
        return cls(data["structure"], **fields)

    @classmethod
    def from_json(cls, path: str | os.PathLike[str]) -> Problem:
        """The problem in a JSON file (the file ``drivetune --problem FILE.json`` reads).

        Raises
        ------
        InvalidProblem
            Naming the file (unreadable, not JSON, not an object) or the offending field.
        """
        return cls.from_dict(read_problem_file(path))

    @property
    def structure(self) -> int:
        """The control structure, 1, 2 or 3."""
        structure: int = self._data["structure"]
        return structure

    def to_dict(self) -> dict[str, Any]:
        """The problem object as given (a copy): what ``POST /api/v1/studies`` takes."""
        return copy.deepcopy(self._data)

    def to_json(self) -> str:
        """The problem object as JSON text (for a file ``--problem`` reads)."""
        return json.dumps(self._data, indent=2, sort_keys=True)

    def engine_problem(self) -> EngineProblem:
        """The engine's problem (every default filled in); loads the numerical stack."""
        from drivetune.engine.problem import Problem as EngineProblem

        return EngineProblem.from_dict(self.to_dict())

    def gain_bounds(self) -> dict[str, tuple[float, float]]:
        """The search box by gain name, in the engine's gain order (defaults filled in)."""
        return {name: (lo, hi) for name, lo, hi in self.engine_problem().bounds}

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Problem):
            return NotImplemented
        return self._data == other._data

    def __hash__(self) -> int:
        return hash(json.dumps(self._data, sort_keys=True))

    def __repr__(self) -> str:
        fields = ", ".join(f"{k}={v!r}" for k, v in self._data.items())
        return f"Problem({fields})"


ProblemLike = Problem | Mapping[str, Any] | str | os.PathLike[str]
"""What the functions take as a problem: a :class:`Problem`, its dict, or a JSON file's path."""


def as_problem(problem: ProblemLike) -> Problem:
    """The :class:`Problem` of a problem, a problem dict or the path of a problem file."""
    if isinstance(problem, Problem):
        return problem
    if isinstance(problem, Mapping):
        return Problem.from_dict(problem)
    if isinstance(problem, str | os.PathLike):
        return Problem.from_json(Path(problem))
    raise InvalidProblem(
        "problem",
        f"a drivetune.Problem, a dict or a JSON file's path, got {type(problem).__name__}",
    )
