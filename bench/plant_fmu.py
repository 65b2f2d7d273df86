"""The exported controller with plant FMUs built from C (``testsupport/plant_fmus.py``): the
engine's two-mass plant (exact ZOH) and the same drive with shaft backlash (RK4), next to the
engine's prediction for the same gains (Table 1's Structure 1 run 5, default scenario, T2n).

Prints, per plant, the paper's metrics of both loops and the largest differences.

    .venv/bin/python bench/plant_fmu.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from datetime import UTC, datetime
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.export_agreement import cpu_model
from drivetune.export import describe_controller
from drivetune.export.plant_fmu import verify_plant_fmu
from testsupport.export_cases import CASES
from testsupport.plant_fmus import plant_fmu

#: Backlash half-widths of the twist angle (p.u.·s); the rated shaft torque twists it by Tc.
BACKLASH = (0.0, 0.0005, 0.002)


def main() -> int:
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    print(f"commit {commit}, {datetime.now(UTC):%Y-%m-%d %H:%M} UTC, {cpu_model()}")
    print(f"load average: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    case = CASES[0]
    d = describe_controller(case.structure, case.gains, problem=case.problem())
    print(f"controller: {case.name} {case.gains} (Python export)")
    with tempfile.TemporaryDirectory() as tmp:
        plants = [("exact ZOH", plant_fmu(Path(tmp) / "exact.fmu", "exact"), {})]
        backlash = plant_fmu(Path(tmp) / "backlash.fmu", "backlash")
        plants += [(f"RK4, backlash {b:g}", backlash, {"backlash": b}) for b in BACKLASH]
        for label, path, parameters in plants:
            result = verify_plant_fmu(d, path, parameters=parameters)
            print()
            print(f"## plant FMU: {label}")
            for line in result.lines()[1:]:
                print(line)
    return 0


if __name__ == "__main__":
    from bench.provenance import measured

    raise SystemExit(measured(main))
