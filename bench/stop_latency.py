"""How fast a real ``drivetune serve`` stops the longest work a study may ask for (issue 27).

The study: population :data:`~drivetune.optimizers.MAX_POPULATION` (10,000) on the longest
horizon (20 s at Ts = 1e-5, 2·10^6 samples), two runs on ``serve --workers 2``; one iteration
is many minutes of one core, and the worker scores it in chunks (:mod:`drivetune.jobs.chunks`).
Measured, ``--repeats`` times each, a few seconds into the first iteration:

- cancel: seconds from ``POST /studies/{id}/cancel`` until both workers use < 10 % of a core
  (target: within 2 s);
- SIGTERM: seconds until ``serve`` exits, its exit code, and the runs' (status, attempts)
  (target: exit 0 within the 30 s grace period, runs back to ``queued`` with 0 attempts);
- the chunk itself: seconds to score one chunk (32 candidates at 2·10^6 samples) in this
  process, and the engine's rate there.

Medians are printed with every figure and the load average: the machine may be shared, and the
workers run at nice 10 under ``serve``.

    .venv/bin/python bench/stop_latency.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import sys
import tempfile
import time
from pathlib import Path

# bench/queue.py would shadow the stdlib's queue: keep this folder off sys.path.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
sys.path.insert(0, str(_HERE.parent))

import httpx  # noqa: E402
import numpy as np  # noqa: E402

from drivetune.engine.problem import Problem  # noqa: E402
from drivetune.jobs.chunks import chunk_candidates  # noqa: E402
from testsupport.process import ServeProcess  # noqa: E402
from testsupport.stopping import (  # noqa: E402
    API,
    ENV,
    long_study,
    seconds_until_idle,
    stored_runs,
    submit_and_wait_running,
    worker_pids,
)

INTO_ITERATION = 3.0


def load_average() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def cancel_once(root: Path) -> float:
    server = ServeProcess(root / "data", workers=2, env=ENV)
    url = server.start()
    try:
        study_id = submit_and_wait_running(url, runs=2)
        time.sleep(INTO_ITERATION)
        cancelled = time.monotonic()
        httpx.post(  # X-Requested-With: a bodiless write must show it is no cross-site form
            f"{url}{API}/studies/{study_id}/cancel",
            headers={"X-Requested-With": "bench"},
            timeout=30.0,
        ).raise_for_status()
        return seconds_until_idle(worker_pids(server), since=cancelled)
    finally:
        server.stop()


def sigterm_once(root: Path) -> tuple[float, int, list[tuple[str, int]]]:
    server = ServeProcess(root / "data", workers=2, env=ENV)
    url = server.start()
    submit_and_wait_running(url, runs=2)
    time.sleep(INTO_ITERATION)
    signalled = time.monotonic()
    code = server.stop(signal.SIGTERM, timeout=120.0)
    return time.monotonic() - signalled, code, stored_runs(root / "data")


def chunk_seconds(repeats: int) -> tuple[int, float, float]:
    problem = Problem.from_dict(dict(long_study(1)["problem"]))
    size = chunk_candidates(problem, threads=1)
    X = np.tile(problem.bounds_array.mean(axis=1), (size, 1))
    problem.batch_objective(X[:1])
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        problem.batch_objective(X)
        times.append(time.perf_counter() - start)
    seconds = statistics.median(times)
    return size, seconds, size * problem.scenario.steps * len(problem.inertia) / seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    # The machine, commit, date and load before and after: bench.provenance's header/footer.
    size, seconds, rate = chunk_seconds(5)
    print(
        f"one chunk: {size} candidates x 2e6 samples x 2 inertias in {seconds:.3f} s "
        f"(median of 5; {rate:.3g} sample-inertias/s, one thread, nice 0)"
    )
    cancels, stops = [], []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as root:
            cancels.append(cancel_once(Path(root)))
        print(f"cancel -> both workers idle after {cancels[-1]:.2f} s (load {load_average()})")
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as root:
            stops.append(sigterm_once(Path(root)))
        took, code, runs = stops[-1]
        print(
            f"SIGTERM -> serve exited {code} after {took:.2f} s, runs {runs} "
            f"(load {load_average()})"
        )
    print(f"median cancel -> idle {statistics.median(cancels):.2f} s (target < 2 s)")
    print(
        f"median SIGTERM -> exit {statistics.median(s[0] for s in stops):.2f} s, exit codes "
        f"{[s[1] for s in stops]} (target: 0 within the 30 s grace period)"
    )


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench.provenance import measured

    raise SystemExit(measured(main))
