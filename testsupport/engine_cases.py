"""Gain sets shared by the engine tests: the paper's Table 1 (MODEL.md section 11) and others."""

from __future__ import annotations

from drivetune.engine.paper import TABLE1
from drivetune.engine.parameters import GAIN_NAMES
from testsupport.reference import pole_placement

#: Table 1 (typed once, in :mod:`drivetune.engine.paper`) as rows of numbers in gain order:
#: Structure 1's kp, ki, k1, k4 and Structure 3's kp, ki, k1, k7, td of runs 1-12.
TABLE1_S1 = tuple(tuple(row[name] for name in GAIN_NAMES[1]) for row in TABLE1[1])
TABLE1_S3 = tuple(tuple(row[name] for name in GAIN_NAMES[3]) for row in TABLE1[3])

#: Structure 2 has no row in Table 1: Structure 3's runs without the delay that stay stable as
#: Structure 2 (runs 1, 2, 5, 10, 12; runs 3, 4 and 6 go unstable without the lag).
STRUCTURE2_STABLE_RUNS = (0, 1, 4, 9, 11)


def gains(structure: int, row) -> dict[str, float]:
    """A row of numbers as the structure's ``{name: value}`` gains."""
    return dict(zip(GAIN_NAMES[structure], (float(v) for v in row), strict=True))


def s1(run: int) -> dict[str, float]:
    """Table 1, Structure 1, run ``run`` (1-based)."""
    return gains(1, TABLE1_S1[run - 1])


def s3(run: int) -> dict[str, float]:
    """Table 1, Structure 3, run ``run`` (1-based)."""
    return gains(3, TABLE1_S3[run - 1])


def s2(run: int) -> dict[str, float]:
    """Structure 3's run ``run`` without td, as Structure 2 gains."""
    return gains(2, TABLE1_S3[run - 1][:4])


#: Pole placement at ωrf = 30 s⁻¹, ξr = 0.7 (MODEL.md section 2's check values).
PP1 = pole_placement(1, 30.0, 0.7)
PP2 = pole_placement(2, 30.0, 0.7)
PP3 = {**PP2, "td": 0.05}
