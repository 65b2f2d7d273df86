"""The exported controller with plant FMUs built from C (``testsupport/plant_fmus.py``): the
engine's two-mass plant (exact ZOH) and the same drive with shaft backlash (RK4), next to the
engine's prediction for the same gains (Table 1's Structure 1 run 5, default scenario, T2n).

Prints, per plant, the paper's metrics of both loops and the largest differences, then a
markdown summary table between snippet markers (``--8<-- [start:table]``), which
``docs/export.md`` includes as it is.

    .venv/bin/python bench/plant_fmu.py
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from drivetune.export import describe_controller
from drivetune.export.plant_fmu import PlantFmuVerification, verify_plant_fmu
from testsupport.export_cases import CASES
from testsupport.plant_fmus import plant_fmu

#: Backlash half-widths of the twist angle (p.u.·s); the rated shaft torque twists it by Tc.
BACKLASH = (0.0, 0.0005, 0.002)


def summary_table(results: list[tuple[str, PlantFmuVerification]]) -> list[str]:
    """One markdown row per plant: the largest differences and three metrics of both loops."""
    rows = [
        "| plant FMU | max \\|Δω2\\| | max \\|Δms\\| | RMSE_track FMU / engine "
        "| RMSE_tors FMU / engine | peak \\|ms\\| FMU / engine | peak \\|me\\| FMU / engine |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, r in results:
        pairs = [
            f"{r.metrics_fmu[name]:.6g} / {r.metrics_engine[name]:.6g}"
            for name in ("rmse_track", "rmse_tors", "peak_torque_shaft", "peak_torque_motor")
        ]
        rows.append(
            f"| {label} | {r.max_abs['w2']:.3g} | {r.max_abs['ms']:.3g} | "
            + " | ".join(pairs)
            + " |"
        )
    return rows


def main() -> int:
    case = CASES[0]
    d = describe_controller(case.structure, case.gains, problem=case.problem())
    print(f"controller: {case.name} {case.gains} (Python export)")
    with tempfile.TemporaryDirectory() as tmp:
        plants = [("exact ZOH", plant_fmu(Path(tmp) / "exact.fmu", "exact"), {})]
        backlash = plant_fmu(Path(tmp) / "backlash.fmu", "backlash")
        plants += [(f"RK4, backlash {b:g}", backlash, {"backlash": b}) for b in BACKLASH]
        results = []
        for label, path, parameters in plants:
            result = verify_plant_fmu(d, path, parameters=parameters)
            results.append((label, result))
            print()
            print(f"## plant FMU: {label}")
            for line in result.lines()[1:]:
                print(line)
    print()
    print("## summary (docs/export.md)")
    print("--8<-- [start:table]")
    print("\n".join(summary_table(results)))
    print("--8<-- [end:table]")
    return 0


if __name__ == "__main__":
    from bench.provenance import measured

    raise SystemExit(measured(main))
