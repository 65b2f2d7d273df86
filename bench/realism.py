"""The bench's imperfections (MODEL.md section 13): the integration scheme's accuracy, and cost.

1. Accuracy of the Coulomb-friction scheme (Lawson's integrating-factor RK4,
   ``engine/bench_kernel.py``) against the solve_ivp reference (``testsupport/reference_bench.py``)
   for 1, 2, 4 and 8 substeps per sample: max |Δ| over every recorded signal at T2n and 3·T2n.
2. Cost per simulation of the bench kernel, one effect at a time and all together, against the
   default kernel (``run_batch``, the compiled loop alone, one thread), in paired rounds: each
   round runs the same batch through the default and then the bench configuration; the figure is
   the median over rounds of the per-simulation time and of the per-round ratio.

    .venv/bin/python bench/realism.py [--batch 256] [--rounds 7]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != ROOT / "bench"]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from drivetune.engine.parameters import Observer, Plant, Scenario  # noqa: E402
from drivetune.engine.simulation import (  # noqa: E402
    LoopOptions,
    gains_vector,
    run_batch,
    scenario_signals,
)
from testsupport.engine_cases import s1, s3  # noqa: E402
from testsupport.reference_bench import bench_reference_of  # noqa: E402

RATED_SPEED = 157.08
SHORT = Scenario(horizon=0.3, load_time=0.15)
ACCURACY_CASES = {
    "S1 c1=c2=0.1, low speed 0.05 p.u. (load step reverses w2)": (
        1,
        Plant(c1=0.1, c2=0.1),
        dataclasses.replace(SHORT, wref=0.05),
    ),
    "S3 every effect, Ti=0.5 ms, noise": (
        3,
        Plant(Dc=0.05, b1=0.01, b2=0.02, c1=0.05, c2=0.03, Ti=0.5e-3),
        dataclasses.replace(
            SHORT,
            encoder_pulses=36_000,
            rated_speed=RATED_SPEED,
            delay_samples=2,
            noise_sigma=0.005,
            noise_seed=7,
        ),
    ),
}
FULL = Scenario()
COST_CASES = {
    "shaft damping + viscous": (Plant(Dc=0.05, b1=0.01, b2=0.02), FULL),
    "coulomb (4 substeps)": (Plant(c1=0.05, c2=0.03), FULL),
    "encoder 36,000 pulses": (Plant(), dataclasses.replace(FULL, encoder_pulses=36_000,
                                                           rated_speed=RATED_SPEED)),
    "delay 1 sample": (Plant(), dataclasses.replace(FULL, delay_samples=1)),
    "current loop Ti=0.5 ms": (Plant(Ti=0.5e-3), FULL),
    "all together": (
        Plant(Dc=0.05, b1=0.01, b2=0.02, c1=0.05, c2=0.03, Ti=0.5e-3),
        dataclasses.replace(FULL, encoder_pulses=36_000, rated_speed=RATED_SPEED,
                            delay_samples=1),
    ),
}  # fmt: skip
SCALES = (1.0, 3.6)


def accuracy() -> None:
    print("\n## 1. Coulomb scheme against solve_ivp (max |delta| p.u. over 5 signals, 2 inertias)")
    print(f"{'case':58s} " + " ".join(f"{f'S={s}':>9s}" for s in (1, 2, 4, 8)))
    for label, (structure, plant, scenario) in ACCURACY_CASES.items():
        gains = s1(5) if structure == 1 else s3(5)
        X = gains_vector(structure, gains)[None, :]
        _, _, noise = scenario_signals(scenario, len(SCALES))
        refs = [
            bench_reference_of(structure, gains, scale, plant, scenario, noise[lane])
            for lane, scale in enumerate(SCALES)
        ]
        row = []
        for substeps in (1, 2, 4, 8):
            out = run_batch(
                structure, X, plant=plant, observer=Observer(), scenario=scenario, scales=SCALES,
                options=LoopOptions(), record=True, coulomb_substeps=substeps,
            )  # fmt: skip
            assert out.record is not None
            worst = 0.0
            for lane, ref in enumerate(refs):
                for index, key in enumerate(("w1", "w2", "me", "ms", "ms_hat")):
                    worst = max(worst, float(np.max(np.abs(out.record[index, lane, 0] - ref[key]))))
            row.append(worst)
        print(f"{label:58s} " + " ".join(f"{v:9.1e}" for v in row))


def cost(batch: int, rounds: int) -> None:
    print(
        f"\n## 2. Cost per simulation (run_batch, one thread, batch {batch} x {len(SCALES)} "
        f"inertias, {FULL.steps} samples; median of {rounds} paired rounds)"
    )
    rng = np.random.default_rng(0)
    base = gains_vector(1, s1(5))
    X = base * (1.0 + 0.02 * rng.standard_normal((batch, base.size)))
    X[:, 0] = np.clip(X[:, 0], 0.0, 30.0)
    common = {"observer": Observer(), "scales": SCALES, "options": LoopOptions()}
    sims = batch * len(SCALES)

    def timed(plant: Plant, scenario: Scenario) -> float:
        start = time.perf_counter()
        run_batch(1, X, plant=plant, scenario=scenario, threads=1, **common)
        return (time.perf_counter() - start) / sims * 1e6

    for plant, scenario in COST_CASES.values():  # compile and warm every path
        timed(plant, scenario)
    timed(Plant(), FULL)
    print(f"{'configuration':28s} {'default_us':>10s} {'bench_us':>9s} {'ratio':>6s} "
          f"{'ratio_q1':>8s} {'ratio_q3':>8s}")  # fmt: skip
    for label, (plant, scenario) in COST_CASES.items():
        defaults, benches, ratios = [], [], []
        for _ in range(rounds):
            d = timed(Plant(), FULL)
            b = timed(plant, scenario)
            defaults.append(d)
            benches.append(b)
            ratios.append(b / d)
        q1, _, q3 = statistics.quantiles(ratios, n=4)
        print(
            f"{label:28s} {statistics.median(defaults):10.2f} {statistics.median(benches):9.2f} "
            f"{statistics.median(ratios):6.2f} {q1:8.2f} {q3:8.2f}"
        )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    accuracy()
    cost(args.batch, args.rounds)
    print(f"# load average at the end {' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    from bench.provenance import measured

    raise SystemExit(measured(main))
