"""The engine's 512-bit vector preference against LLVM's 256-bit default, at several batches.

``bench/engine.py`` measures the pair at batch 256 only; the optimisers score batches of one
population (8-30 candidates) and ``drivetune objective --candidates`` thousands. For each batch,
``--rounds`` rounds of two child processes in turn on the same candidates (``width_rates`` of
``bench/engine.py``): kernel only, one thread, per CPU-second; the paired ratio is the engine's
choice over LLVM's default (above 1: the preference pays).

    .venv/bin/python bench/vector_width.py --batches 8 32 256 4096 --rounds 5
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != ROOT / "bench"]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from bench.engine import host_features, width_rates  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, nargs="+", default=[8, 32, 256, 4096])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    if "avx512f" not in host_features():
        print("no AVX-512 on this CPU: the preference changes nothing here")
        return 0
    print("batch   512-bit preferred   LLVM default (256)   paired ratio: median (quartiles)")
    for batch in args.batches:
        pairs = width_rates(batch, args.rounds)
        if pairs is None:
            print(f"{batch:>5}   a child process failed")
            return 1
        ratios = sorted(a / b for a, b in pairs)
        q1, q3 = (float(q) for q in np.percentile(ratios, [25, 75]))
        print(
            f"{batch:>5}   {statistics.median(a for a, _ in pairs):>13,.0f}/CPU-s"
            f"   {statistics.median(b for _, b in pairs):>14,.0f}/CPU-s"
            f"   {statistics.median(ratios):.2f}x ({q1:.2f}-{q3:.2f})"
        )
    return 0


if __name__ == "__main__":
    from bench.provenance import measured

    raise SystemExit(measured(main, kernel=True))
