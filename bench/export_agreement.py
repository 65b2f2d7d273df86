"""Agreement of the exported controllers with the engine, per case, implementation and noise.

Every case of ``testsupport/export_cases.py`` is exported, the C export compiled (double and float),
the Python export loaded and the FMU's sources built by fmpy (stepped as an FMI master would),
each run in closed loop with the engine's exact plant over the
problem's scenario at T2n and 3.6·T2n, without and with measurement noise, and compared with
``drivetune.engine.simulate``. Prints the largest |Δ| over ω1, ω2, me, ms and both inertias,
and the same for one unstable loop for reference (not part of the worst case).

    .venv/bin/python bench/export_agreement.py          # the export's flags (-ffp-contract=off)
    .venv/bin/python bench/export_agreement.py --fma    # gcc fusing multiply-adds instead
                                                         # (C only: no FMU column)
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from drivetune.export import describe_controller
from drivetune.export.verify import COMPILE_FLAGS, verify
from testsupport.export_cases import CASES, NOISE_SEED, NOISE_SIGMA, UNSTABLE

IMPLEMENTATIONS = (("c", "double"), ("python", "double"), ("fmu", "double"), ("c", "float"))


#: ``--fma``: the same warnings, with gcc free to fuse multiply-adds on this x86-64's FMA unit.
FMA_FLAGS = (*(f for f in COMPILE_FLAGS if f != "-ffp-contract=off"), "-mfma", "-ffp-contract=fast")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fma", action="store_true", help="compile with -mfma -ffp-contract=fast")
    args = parser.parse_args()
    flags = FMA_FLAGS if args.fma else COMPILE_FLAGS
    implementations = tuple(i for i in IMPLEMENTATIONS if not (args.fma and i[0] == "fmu"))
    cc = subprocess.run(["cc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    print(f"{platform.machine()}, {cc}, flags: {' '.join(flags)}")
    header = ["case", "noise σ", *(f"{kind} {real}" for kind, real in implementations)]
    rows = []
    worst = {impl: 0.0 for impl in implementations}
    for case in (*CASES, UNSTABLE):
        description = describe_controller(case.structure, case.gains, problem=case.problem())
        for sigma in (0.0, NOISE_SIGMA):
            result = verify(
                description,
                implementations=implementations,
                noise_sigma=sigma,
                noise_seed=NOISE_SEED,
                flags=flags,
            )
            cells = []
            for impl in implementations:
                value = max(
                    a.worst for a in result.agreements if (a.implementation, a.real) == impl
                )
                if case is not UNSTABLE:
                    worst[impl] = max(worst[impl], value)
                cells.append(f"{value:.2e}")
            rows.append([case.name, f"{sigma:g}", *cells])
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    for row in [header, ["-" * w for w in widths], *rows]:
        print("  ".join(str(c).ljust(w) for c, w in zip(row, widths, strict=True)).rstrip())
    print(
        f"worst (without {UNSTABLE.name}): "
        + ", ".join(f"{k} {r} {v:.2e}" for (k, r), v in worst.items())
    )
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench.provenance import measured

    raise SystemExit(measured(main))
