"""``ClosedLoopCall.arguments`` gives the kernel its arguments in the kernel's own order."""

from __future__ import annotations

import dataclasses
import inspect

from drivetune.engine import kernels
from drivetune.engine.simulation import ClosedLoopCall


def test_arguments_follow_the_kernels_parameters() -> None:
    parameters = list(inspect.signature(kernels.closed_loop.py_func).parameters)
    shared = [field.name for field in dataclasses.fields(ClosedLoopCall)]
    per_block = list(inspect.signature(ClosedLoopCall.arguments).parameters)[1:]
    assert sorted(shared + per_block) == sorted(parameters)
    call = ClosedLoopCall(*shared)  # each field holds its own name
    assert list(call.arguments(*per_block)) == parameters
