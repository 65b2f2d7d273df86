"""The controllers the export is verified on: every structure, the lag and the transport delay.

Gains are the paper's (Table 1's selected run 5 and run 10) and pole placement (eqs. 9-16); the
transport-delay cases use delays whose loop is stable (with Table 1's td = 0.203 s a transport
delay makes the loop unstable, MODEL.md section 2, and rounding differences then grow with it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from drivetune.engine import Observer, Problem, pole_placement_gains
from drivetune.engine.paper import SELECTED_RUN, TABLE1


@dataclass(frozen=True)
class Case:
    """One controller to export: structure, gains, problem settings."""

    name: str
    structure: int
    gains: dict[str, float]
    delay: Literal["lag", "transport"] = "lag"
    observer: dict[str, Any] = field(default_factory=dict)

    def problem(self) -> Problem:
        """The problem the case's gains are exported from."""
        return Problem(
            structure=self.structure, delay=self.delay, observer=Observer(**self.observer)
        )


RUN5 = {s: TABLE1[s][SELECTED_RUN - 1] for s in (1, 3)}

CASES: tuple[Case, ...] = (
    Case("S1 run 5", 1, RUN5[1]),
    Case("S1 pole placement", 1, pole_placement_gains(1, 30.0, 0.7)),
    Case("S2 pole placement", 2, pole_placement_gains(2, 30.0, 0.7)),
    Case("S3 run 5 lag", 3, RUN5[3]),
    Case("S3 run 10 transport", 3, TABLE1[3][9], delay="transport"),
    Case("S3 run 5 transport td=0.02", 3, {**RUN5[3], "td": 0.02}, delay="transport"),
    Case("S1 run 5 Euler observer", 1, RUN5[1], observer={"discretisation": "euler"}),
)

#: For reference only (not asserted): Table 1's run 5 with a transport delay of td = 0.203 s, an
#: unstable loop (MODEL.md section 2) in which rounding differences grow with the oscillation.
UNSTABLE = Case("S3 run 5 transport td=0.203 (unstable)", 3, RUN5[3], delay="transport")

#: σ (p.u.) of the measurement noise on ω1 in the noisy verification runs (seeded).
NOISE_SIGMA = 0.002
NOISE_SEED = 0
