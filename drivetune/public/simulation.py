"""``drivetune.simulate``: the closed-loop responses of one gain set on a problem's drive.

The same loop ``drivetune simulate --problem FILE.json`` runs: the problem's plant, observer,
loop options and scenario (with any changes given), at the load inertias asked for.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from drivetune.public.problem import ProblemLike, as_problem

if TYPE_CHECKING:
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

    chosen = as_problem(problem)
    if scenario:
        data = chosen.to_dict()
        data["scenario"] = {**(data.get("scenario") or {}), **dict(scenario)}
        chosen = as_problem(data)
    values = gains if isinstance(gains, Mapping) else gains.gains
    return chosen.engine_problem().simulate(values, t2_scales=t2_scales)
