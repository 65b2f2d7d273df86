"""Every code path of the compiled kernels on a tiny scenario, through the public engine API.

Run as a module it prints the results as JSON; ``scripts/coverage`` runs it with
``NUMBA_DISABLE_JIT=1`` (numba then runs the kernels as plain Python, visible to coverage), and
``tests/engine/test_kernel_paths.py`` checks that the interpreted kernels give what the compiled
ones give.

    NUMBA_DISABLE_JIT=1 .venv/bin/python -m tests.engine.kernel_paths
"""

from __future__ import annotations

import json
import sys
from typing import Any

import numpy as np

from drivetune.engine.parameters import Plant, Scenario
from drivetune.engine.problem import Problem
from drivetune.engine.simulation import LoopOptions, simulate
from drivetune.engine.stability import stability_sweep
from testsupport.engine_cases import PP1, PP2, s1, s3

#: 40 samples with the load step half-way: long enough for every branch, short enough to run
#: interpreted in seconds.
TINY = Scenario(horizon=0.02, Ts=0.5e-3, load_time=0.01)
TINY_NOISY = Scenario(horizon=0.02, Ts=0.5e-3, load_time=0.01, noise_sigma=0.01, noise_seed=3)
#: The bench kernel's measurement paths: encoder, computation delay and noise.
TINY_BENCH = Scenario(
    horizon=0.02,
    Ts=0.5e-3,
    load_time=0.01,
    noise_sigma=0.01,
    noise_seed=3,
    encoder_pulses=36_000,
    rated_speed=157.08,
    delay_samples=1,
)


def _candidates(structure: int) -> np.ndarray:
    """A designed, a saturating and a diverging candidate (the last two get flagged)."""
    designed = {1: s1(5), 2: PP2, 3: s3(5)}[structure]
    names = Problem(structure=structure).gain_names
    row = np.array([designed[name] for name in names])
    harsh = row.copy()
    harsh[0] = 900.0  # kp: saturates the torque
    wild = row.copy()
    wild[2] = -5.0  # k1 far negative: the loop grows
    return np.vstack([row, harsh, wild])


def kernel_paths() -> dict[str, Any]:
    """Scores, flags and one recorded response for every path of the kernels."""
    results: dict[str, Any] = {}
    cases = [
        ("s1", Problem(structure=1, scenario=TINY)),
        ("s1-squared-noisy", Problem(structure=1, scenario=TINY_NOISY, error="squared")),
        ("s1-ideal", Problem(structure=1, scenario=TINY, ideal_feedback=True)),
        ("s2", Problem(structure=2, scenario=TINY)),
        ("s3-lag", Problem(structure=3, scenario=TINY)),
        ("s3-transport", Problem(structure=3, scenario=TINY, delay="transport")),
        ("s3-no-tail", Problem(structure=3, scenario=TINY, tail_fraction=0.0)),
        ("s1-tight", Problem(structure=1, scenario=TINY, divergence_limit=0.5)),
        ("bench-s1-coulomb", Problem(structure=1, plant=Plant(c1=0.05, c2=0.02), scenario=TINY)),
        ("bench-s2-damping", Problem(structure=2, plant=Plant(Dc=0.05, b2=0.01), scenario=TINY)),
        (
            "bench-s3-transport-squared",
            Problem(
                structure=3,
                plant=Plant(Ti=5e-4),
                scenario=TINY_BENCH,
                delay="transport",
                error="squared",
            ),
        ),
        ("bench-s3-lag", Problem(structure=3, scenario=TINY_BENCH, tail_fraction=0.0)),
    ]
    for label, problem in cases:
        scored = problem.evaluate(_candidates(problem.structure))
        results[label] = {"J": scored.J.tolist(), "stable": scored.stable.tolist()}
    response = simulate(
        3,
        s3(5),
        t2_scales=(1.0, 3.6),
        scenario=TINY_NOISY,
        options=LoopOptions(delay="transport"),
    )
    results["simulate"] = {
        "omega_motor": response.omega_motor.tolist(),
        "torque_shaft_estimate": response.torque_shaft_estimate.tolist(),
    }
    results["simulate-ideal"] = {
        "omega_load": simulate(
            1, PP1, scenario=TINY, options=LoopOptions(ideal_feedback=True)
        ).omega_load.tolist()
    }
    results["simulate-bench"] = {
        "torque_motor": simulate(
            1, s1(5), plant=Plant(c1=0.05, Ti=5e-4), scenario=TINY_BENCH
        ).torque_motor.tolist()
    }
    for label, td in (("sweep-transport", 0.203), ("sweep-transport-0", 1e-5)):
        sweep = stability_sweep(3, {**s3(5), "td": td}, t2_scales=(1.0,), delay="transport")
        results[label] = {
            "max_abs_eigenvalue": sweep.full_loop.max_abs_eigenvalue,
            "stable": sweep.full_loop.stable,
        }
    return results


if __name__ == "__main__":
    json.dump(kernel_paths(), sys.stdout)
    sys.stdout.write("\n")
