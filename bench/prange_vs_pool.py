"""Multi-core evaluation two ways: numba ``prange`` over blocks, or a thread pool over nogil calls.

Both run the same compiled kernel on the same blocks (``drivetune.engine.blocks``) of a
Structure 1 batch, kernel only; prints wall-clock rates, their ratio and numba's threading layer.
The engine uses the thread pool (see ``docs/architecture.md``); this script is the measurement
behind that choice.

    .venv/bin/python bench/prange_vs_pool.py [--batch 16384] [--repeats 5]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != ROOT / "bench"]
sys.path.insert(0, str(ROOT))

import numba  # noqa: E402
import numpy as np  # noqa: E402
from numba import njit, prange  # noqa: E402

from drivetune.engine import Problem, kernels  # noqa: E402
from drivetune.engine.blocks import DEFAULT_BLOCK, block_ranges  # noqa: E402
from drivetune.engine.simulation import (  # noqa: E402
    ClosedLoopCall,
    controller_coefficients,
    gain_matrix,
    kernel_arguments,
    loop_matrices,
    run_batch,
    scenario_signals,
)
from drivetune.jobs.threads import available_cores  # noqa: E402


@njit(parallel=True, nogil=True)
def prange_blocks(starts, stops, ctrl, delay, shared, sums, peak, tail):
    """The engine's kernel on every block in a ``prange``, as :func:`run_batch` runs it on a
    pool: the block's own outputs, copied out after (``shared``: :attr:`ClosedLoopCall.shared`)."""
    for b in prange(starts.size):
        a, z = starts[b], stops[b]
        s = np.zeros((kernels.N_TERMS, z - a))
        p = np.zeros((peak.shape[0], z - a))
        t = np.zeros((tail.shape[0], z - a))
        kernels.closed_loop(
            *kernel_arguments(
                shared, np.ascontiguousarray(ctrl[:, a:z]), delay[a:z].copy(), s, p, t,
                np.zeros((1, 1, 1, 1)), np.zeros((kernels.N_LANE_TERMS, 1, 1)),
                np.zeros((kernels.N_LANE_STATS, 1, 1)),
            )
        )  # fmt: skip
        sums[:, a:z] = s
        peak[:, a:z] = p
        tail[:, a:z] = t


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=16384)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    threads = available_cores()
    numba.set_num_threads(threads)
    problem = Problem(structure=1)
    lo, hi = problem.bounds_array.T
    X = gain_matrix(1, np.random.default_rng(0).uniform(lo, hi, size=(args.batch, 4)))
    sc = problem.scenario
    phi, gam, inv_t2, obs_a, obs_b = loop_matrices(
        problem.plant, problem.observer, sc.Ts, problem.inertia
    )
    ctrl, delay = controller_coefficients(1, X, sc.Ts, "lag")
    wref, load, noise = scenario_signals(sc, 2)
    call = ClosedLoopCall(
        phi, gam, inv_t2, obs_a, obs_b, wref, load, noise, sc.Ts, problem.plant.T1,
        problem.plant.Tc, problem.plant.torque_limit, ideal=False, transport=False,
        filtered=False, squared=False,
        tail_start=int(math.floor(sc.steps * (1.0 - problem.tail_fraction))), do_record=False,
        per_lane=False, settle_end=0, band=0.0, with_stats=True,
    )  # fmt: skip
    ranges = np.array(block_ranges(args.batch, DEFAULT_BLOCK, threads))
    outs = [
        np.zeros((kernels.N_TERMS, args.batch)),
        np.zeros((2, args.batch)),
        np.zeros((2, args.batch)),
    ]

    def with_prange() -> None:
        prange_blocks(ranges[:, 0].copy(), ranges[:, 1].copy(), ctrl, delay, call.shared, *outs)

    def with_pool() -> None:
        run_batch(
            1,
            X,
            plant=problem.plant,
            observer=problem.observer,
            scenario=sc,
            scales=problem.inertia,
            options=problem.options,
            threads=threads,
        )

    results = {}
    for name, run in (("prange", with_prange), ("thread pool", with_pool)):
        run()
        rates = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            run()
            rates.append(args.batch / (time.perf_counter() - start))
        results[name] = statistics.median(rates)
    expected = run_batch(
        1,
        X,
        plant=problem.plant,
        observer=problem.observer,
        scenario=sc,
        scales=problem.inertia,
        options=problem.options,
    )
    same = np.array_equal(outs[0], expected.sums.T)
    print(
        f"batch {args.batch:,}, {threads} threads, block {DEFAULT_BLOCK}, load average "
        f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}; numba layer "
        f"{numba.threading_layer()}"
    )
    for name, rate in results.items():
        print(f"  {name:>11}: {rate:>9,.0f} evaluations/s (wall, median of {args.repeats})")
    print(f"  pool / prange: {results['thread pool'] / results['prange']:.2f}; same sums: {same}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench.provenance import measured

    raise SystemExit(measured(main, kernel=True))
