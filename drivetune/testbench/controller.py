"""The controller the bench runs: the module ``drivetune export --format python`` writes.

The exported module is dependency-free Python with ``init() -> State`` and
``step(state, w1_measured, w_ref) -> torque`` (p.u.), the C export's arithmetic in the same
order. The bench loads it from its source text — the service's own export, so it is trusted as
the service is; any object with the same two functions serves as well.
"""

from __future__ import annotations

import types
from pathlib import Path
from typing import Any, Protocol

from drivetune.testbench.drive import TestbenchError


class Controller(Protocol):
    """A speed controller sampled every Ts: a zero state and one step per sample."""

    def init(self) -> Any: ...

    def step(self, state: Any, w1_measured: float, w_ref: float) -> float: ...


def load_controller(source: str | Path) -> Controller:
    """The exported controller from its source text, or from a path to ``drivetune_ctrl.py``."""
    if isinstance(source, Path):
        try:
            source = source.read_text(encoding="utf-8")
        except OSError as exc:
            raise TestbenchError("controller", f"cannot read {source}: {exc.strerror}") from None
    module = types.ModuleType("drivetune_ctrl")
    try:
        exec(
            compile(source, "drivetune_ctrl.py", "exec"), module.__dict__
        )  # the service's own export
    except SyntaxError as exc:
        raise TestbenchError("controller", f"not a Python module: {exc.msg}") from None
    for name in ("init", "step"):
        if not callable(getattr(module, name, None)):
            raise TestbenchError("controller", f"the module has no {name}() function")
    controller: Controller = module
    return controller
