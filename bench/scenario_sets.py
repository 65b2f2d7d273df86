"""Scenario sets and limits (issue 21, items 2-3): cost per (candidate, scenario), and targets.

1. cost: the nominal objective (eq. 23, 2 simulations per candidate) against a 12-scenario set
   (inertia {1, 3, 6, 10}·T2n × Tc {0.5, 1, 2}×), ``Problem.evaluate`` and the kernel alone
   (``run_batch``), one thread, paired rounds: the figure is the median over rounds of the cost
   per simulation and of the per-round ratio (target: within 10 %);
2. worst-case tuning over that set, S1 and S3, 12 ``auto`` runs of 3000 evaluations each
   (target: every run within 0.5 % of the best worst-case J known, 0.5820 S1, 0.5771 S3);
3. limits: peak |ms| <= 3.0 p.u. over eq. (23)'s two inertias with every listed optimiser,
   12 runs of 1000 evaluations (target: 12/12 feasible), and an unreachable 0.5 p.u. (target:
   "no feasible gains found", no crash).

    .venv/bin/python bench/scenario_sets.py [--part cost|worst|limits|all] [--rounds 7]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != ROOT / "bench"]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from drivetune.engine.problem import Problem  # noqa: E402
from drivetune.engine.simulation import gains_vector, run_batch  # noqa: E402
from drivetune.jobs.runner import execute_run  # noqa: E402
from testsupport.engine_cases import s1  # noqa: E402

TC = 0.0026
SET = {"inertia": [1.0, 3.0, 6.0, 10.0], "plant.Tc": [0.5 * TC, TC, 2.0 * TC]}
BEST_KNOWN = {1: 0.5820, 3: 0.5771}
OPTIMIZERS = ("auto", "cmaes", "bioa", "pso", "gwo", "de")


def cost(batch: int, rounds: int) -> None:
    nominal = Problem(structure=1)
    worst = Problem.from_dict({"structure": 1, "scenarios": {**SET, "aggregate": "worst"}})
    rng = np.random.default_rng(0)
    base = gains_vector(1, s1(5))
    X = base * (1.0 + 0.02 * rng.standard_normal((batch, base.size)))
    X[:, 0] = np.clip(X[:, 0], 0.0, 30.0)
    lanes = {nominal: 2, worst: 12}

    def evaluate(problem: Problem) -> tuple[float, float]:
        wall, cpu = time.perf_counter(), time.process_time()
        problem.evaluate(X)
        return per_simulation(problem, time.perf_counter() - wall, time.process_time() - cpu)

    def kernel(problem: Problem) -> tuple[float, float]:
        wall, cpu = time.perf_counter(), time.process_time()
        run_batch(1, X, **problem.loop_arguments)
        return per_simulation(problem, time.perf_counter() - wall, time.process_time() - cpu)

    def per_simulation(problem: Problem, *seconds: float) -> tuple[float, float]:
        wall, cpu = (s / (batch * lanes[problem]) * 1e6 for s in seconds)
        return wall, cpu

    # Wall time and this process's CPU time: on a shared machine the wall clock also counts
    # the time the process waited for a core, the CPU time only what it computed.
    print(f"\n## 1. Cost per simulation, one thread, batch {batch}, 4000 samples "
          f"(median of {rounds} paired rounds; wall clock and CPU time)")  # fmt: skip
    print(f"{'path':28s} {'clock':5s} {'nominal_us':>10s} {'set12_us':>9s} {'ratio':>6s} "
          f"{'q1':>6s} {'q3':>6s}")  # fmt: skip
    for label, timed in (("Problem.evaluate", evaluate), ("run_batch (kernel only)", kernel)):
        timed(nominal), timed(worst)  # compile and warm
        pairs = [(timed(nominal), timed(worst)) for _ in range(rounds)]
        for clock, which in (("wall", 0), ("cpu", 1)):
            a = [x[which] for x, _ in pairs]
            b = [y[which] for _, y in pairs]
            r = [y / x for x, y in zip(a, b, strict=True)]
            q1, _, q3 = statistics.quantiles(r, n=4)
            print(f"{label:28s} {clock:5s} {statistics.median(a):10.2f} "
                  f"{statistics.median(b):9.2f} {statistics.median(r):6.3f} {q1:6.3f} "
                  f"{q3:6.3f}")  # fmt: skip


def spec(problem: dict, optimizer: str, evals: int, runs: int) -> dict:
    return {"problem": problem, "optimizer": {"name": optimizer}, "budget": {"max_evals": evals},
            "runs": runs, "seed": 2026}  # fmt: skip


def worst_case(runs: int, evals: int) -> None:
    print(
        f"\n## 2. Worst-case tuning over the 12-plant set, auto, {runs} runs x {evals} evaluations"
    )
    print(f"{'structure':9s} {'best_known':>10s} {'best':>8s} {'median':>8s} {'worst':>8s} "
          f"{'within_0.5%':>11s} {'s/run':>6s}")  # fmt: skip
    for structure in (1, 3):
        problem = {"structure": structure, "scenarios": {**SET, "aggregate": "worst"}}
        start = time.perf_counter()
        J = [execute_run(spec(problem, "auto", evals, runs), i, evaluate=False).J
             for i in range(runs)]  # fmt: skip
        elapsed = (time.perf_counter() - start) / runs
        known = min(BEST_KNOWN[structure], min(J))
        within = sum(j <= known * 1.005 for j in J)
        print(f"S{structure:<8d} {BEST_KNOWN[structure]:10.4f} {min(J):8.4f} "
              f"{statistics.median(J):8.4f} {max(J):8.4f} {within:>8d}/{runs} "
              f"{elapsed:6.1f}")  # fmt: skip


def limits(runs: int, evals: int) -> None:
    print(f"\n## 3. Limit peak |ms| <= 3.0 over eq. (23)'s pair: feasible runs of {runs} x "
          f"{evals} evaluations; and an unreachable 0.5")  # fmt: skip
    print(f"{'optimizer':10s} {'S1 feasible':>11s} {'S1 median J':>11s} {'S3 feasible':>11s} "
          f"{'S3 median J':>11s} {'limit 0.5 (S1, 1 run)':>30s}")  # fmt: skip
    for optimizer in OPTIMIZERS:
        row = []
        for structure in (1, 3):
            problem = {"structure": structure, "limits": {"shaft_torque_peak": 3.0}}
            outcomes = [execute_run(spec(problem, optimizer, evals, runs), i) for i in range(runs)]
            feasible = [o for o in outcomes if o.metrics.feasible]
            median = statistics.median(o.J for o in feasible) if feasible else float("nan")
            row.append(f"{len(feasible):>8d}/{runs} {median:11.4f}")
        problem = {"structure": 1, "limits": {"shaft_torque_peak": 0.5}}
        try:
            message = execute_run(spec(problem, optimizer, evals, 1), 0).message.split(";")[0]
        except Exception as exc:  # a crash is what this part looks for
            message = f"CRASH {type(exc).__name__}: {exc}"
        print(f"{optimizer:10s} {row[0]} {row[1]}   {message}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", default="all", choices=("cost", "worst", "limits", "all"))
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--runs", type=int, default=12)
    args = parser.parse_args()
    os.environ.setdefault("DRIVETUNE_ENGINE_THREADS", "1")
    if args.part in ("cost", "all"):
        cost(args.batch, args.rounds)
    if args.part in ("worst", "all"):
        worst_case(args.runs, 3000)
    if args.part in ("limits", "all"):
        limits(args.runs, 1000)
    print(f"# load average at the end {' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    from bench.provenance import measured

    raise SystemExit(measured(main))
