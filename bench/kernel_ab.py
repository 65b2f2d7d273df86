"""The compiled kernel of an earlier commit against this tree's, in paired rounds on one thread.

For a shared machine, where a rate moves by 20 % from one minute to the next: each round runs
the same batch through both kernels back to back (the order alternating), and the figure is the
median of the per-round speed ratios, with its quartiles. Both modes of the default problem
(Structure 1): the kernel alone (``run_batch``) and ``Problem.evaluate`` with the growth test
(which this comparison leaves as it is). The two kernels' outputs must be bitwise equal.

    .venv/bin/python bench/kernel_ab.py [--rev 631ed9c] [--batch 256] [--rounds 40]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != ROOT / "bench"]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from drivetune.engine import Problem, simulation  # noqa: E402
from drivetune.engine.simulation import gain_matrix, run_batch  # noqa: E402

#: The engine before issue 12's second pass (the kernel of bench/results/engine.txt's Xeon runs).
BEFORE = "631ed9c"


def kernels_at(rev: str, folder: Path):
    """``drivetune/engine/kernels.py`` as of ``rev``, imported as its own module."""
    source = subprocess.run(
        ["git", "show", f"{rev}:drivetune/engine/kernels.py"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    path = folder / f"kernels_{rev}.py"
    path.write_text(source)
    name = f"kernels_{rev}"
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # numba's cache finds the module again by name
    spec.loader.exec_module(module)
    return module


def under_current_call(old, current):
    """``old`` as the current ``run_batch`` calls it: names the old module lacks (constants of
    newer kernels) from ``current``, and ``closed_loop`` given the leading arguments its own
    signature has (newer kernels added trailing ones, e.g. issue 21's per-lane outputs)."""
    names = {k: getattr(current, k) for k in dir(current) if not k.startswith("__")}
    names.update({k: getattr(old, k) for k in dir(old) if not k.startswith("__")})
    count = old.closed_loop.py_func.__code__.co_argcount
    names["closed_loop"] = lambda *arguments: old.closed_loop(*arguments[:count])
    return types.SimpleNamespace(**names)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rev", default=BEFORE)
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--rounds", type=int, default=40)
    args = parser.parse_args()
    problem = Problem(structure=1)
    lo, hi = problem.bounds_array.T
    X = gain_matrix(1, np.random.default_rng(0).uniform(lo, hi, size=(args.batch, lo.size)))
    kwargs = problem.loop_arguments
    current = simulation.kernels
    print(f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())} (shared machine)")
    with tempfile.TemporaryDirectory() as folder:
        old = under_current_call(kernels_at(args.rev, Path(folder)), simulation.kernels)
        outputs = {}
        for label, module in (("before", old), ("now", current)):
            simulation.kernels = module
            out = run_batch(1, X, **kwargs)
            outputs[label] = (out.sums, out.peak_speed, out.tail_torque, problem.evaluate(X).J)
        simulation.kernels = current
        same = all(
            a.tobytes() == b.tobytes()
            for a, b in zip(outputs["before"], outputs["now"], strict=True)
        )
        print(
            f"kernel of {args.rev} ('before') against this tree's ('now'), batch {args.batch},"
            f" one thread, {args.rounds} paired rounds; outputs bitwise equal: {same}"
        )
        modes = {
            "kernel only": lambda: run_batch(1, X, **kwargs),
            "with the growth test": lambda: problem.evaluate(X),
        }
        for mode, work in modes.items():

            def timed(module, work=work) -> float:
                simulation.kernels = module
                start = time.thread_time()
                work()
                return time.thread_time() - start

            timed(old), timed(current)
            ratios, before, now = [], [], []
            for index in range(args.rounds):
                pair = (old, current) if index % 2 == 0 else (current, old)
                first, second = timed(pair[0]), timed(pair[1])
                t_old, t_now = (first, second) if index % 2 == 0 else (second, first)
                ratios.append(t_old / t_now)
                before.append(t_old)
                now.append(t_now)
            simulation.kernels = current
            q1, _, q3 = statistics.quantiles(ratios, n=4)
            print(
                f"  {mode:<21} now/before speed {statistics.median(ratios):.3f} (quartiles"
                f" {q1:.3f}-{q3:.3f}); per CPU-second, median before"
                f" {args.batch / statistics.median(before):,.0f}, now"
                f" {args.batch / statistics.median(now):,.0f}; best before"
                f" {args.batch / min(before):,.0f}, now {args.batch / min(now):,.0f}"
            )
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench.provenance import measured

    raise SystemExit(measured(main, kernel=True))
