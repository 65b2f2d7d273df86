"""Counting the jobs layer's engine descriptions of a problem."""

from __future__ import annotations

from typing import Any

import pytest


def counting_descriptions(monkeypatch: pytest.MonkeyPatch) -> list[object]:
    """Count every engine description of a problem in the jobs layer (issue 25: once)."""
    from drivetune.jobs import problems, queue, runner, studies, submission

    calls: list[object] = []
    real = problems.describe_problem

    def counted(problem: Any) -> Any:
        calls.append(problem)
        return real(problem)

    for module in (problems, queue, runner, studies, submission):
        monkeypatch.setattr(module, "describe_problem", counted)
    return calls
