"""``drivetune.simulate``: the closed-loop responses of one gain set on a problem's drive.

The same loop ``drivetune simulate --problem FILE.json`` runs: the problem's plant, observer,
loop options and scenario (with any changes given), at the load inertias asked for.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from drivetune.errors import FieldError
from drivetune.public.problem import ProblemLike, as_problem

if TYPE_CHECKING:
    from drivetune.engine.parameters import Scenario
    from drivetune.engine.simulation import Response
    from drivetune.public.tuning import TunedRun

__all__ = ["simulate"]


def simulate(
    problem: ProblemLike,
    gains: Mapping[str, float] | TunedRun,
    *,
    t2_scales: Sequence[float] = (1.0,),
    scenario: Mapping[str, Any] | None = None,
) -> Response:
    """Simulate one gain set on a problem's drive (MODEL.md §§2-5).

    Parameters
    ----------
    problem : Problem, dict or path
        The problem whose drive, observer, loop options and scenario are simulated.
    gains : mapping or TunedRun
        The structure's gains by name (``kp``, ``ki``, ``k1``, …), or a tuned run.
    t2_scales : sequence of float
        Load inertias as multiples of T2n; one response each.
    scenario : mapping, optional
        Changes to the problem's scenario, e.g. ``{"wref": 0.5, "horizon": 3.0}``.

    Returns
    -------
    drivetune.engine.Response
        Time ``t`` and the signals ``omega_motor``, ``omega_load``, ``torque_motor``,
        ``torque_shaft`` (one row per inertia), in p.u.

    Raises
    ------
    ValueError
        For a bad problem, scenario or gain, naming the field.
    """

    engine_problem = as_problem(problem).engine_problem()
    values = gains if isinstance(gains, Mapping) else getattr(gains, "gains", None)  # TunedRun
    if not isinstance(values, Mapping):
        raise FieldError(
            "gains", f"a mapping of gain names to values or a TunedRun, got {type(gains).__name__}"
        )
    return engine_problem.simulate(
        values, t2_scales=t2_scales, scenario=_changed(engine_problem.scenario, scenario)
    )


def _changed(base: Scenario, changes: Mapping[str, Any] | None) -> Scenario:
    """``base`` with ``changes``, as ``drivetune simulate``'s options change it: a horizon may
    cut off the default load step (a response of the reference step alone), a load time given
    past the horizon is refused (it would never act)."""
    from drivetune.engine import EngineError

    if changes is None:
        return base
    if not isinstance(changes, Mapping):
        raise EngineError(
            "scenario", f"must map field names to values, got {type(changes).__name__}"
        )
    changed = type(base).from_dict({**base.to_dict(), **changes}, where="scenario")
    if "load_time" in changes:
        changed.refuse_idle_load_step()
    return changed
