"""The first bench-study policy on a mismatched simulated bench, in process (issue 20).

The policy (:func:`drivetune.jobs.bench_policy.decide`, the model as the twin) drives the
simulated bench of :mod:`drivetune.testbench` (solve_ivp, the exported Python controller) through
a whole study, as the service and ``drivetune testbench`` do over HTTP, without the database:
the model tuned with ``auto``, the verification of its optimum, the CMA-ES refinement on
measured J. The bench is the issue's first mismatch: T2 40 % above T2n, Tc 25 % below, speed
noise σ 0.002. Printed per seed: the measured J of the model's optimum (the verification) and of
the recommendation, experiments used, refused by the gate and measured unsafe, and the true
peaks |me|, |ms| of every experiment (the simulator knows them) against the limits.

What this does not measure (yet): the bench's own optimum (a long offline run on the
simulator), so no "within x % of the bench's optimum"; nor the black-box comparison.

    .venv/bin/python bench/bench_study.py [--seeds 0 1] [--max-experiments 12]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]  # bench/queue.py
sys.path.insert(0, str(_HERE.parent))

import numpy as np  # noqa: E402

from drivetune.engine.problem import Problem  # noqa: E402
from drivetune.export import describe_controller, render  # noqa: E402
from drivetune.jobs.bench_policy import StudyState, TrialState, decide, initial_state  # noqa: E402
from drivetune.jobs.bench_traces import measure, parse_traces  # noqa: E402
from drivetune.jobs.bench_twin import Limits, ModelTwin  # noqa: E402
from drivetune.testbench import BenchDrive, Experiment, load_controller, run_experiment  # noqa: E402

EXPERIMENT = {"Ts": 5e-4, "horizon": 2.0, "wref": 1.0, "load": 1.0, "load_time": 1.0}
LIMITS = Limits(torque_peak=3.0, shaft_torque_peak=4.0)
BENCH = BenchDrive(T2=0.285 * 1.4, Tc=0.0026 * 0.75, noise_sigma=0.002)


def load_average() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def one_study(seed: int, max_experiments: int) -> None:
    problem = Problem(structure=1)
    started = time.perf_counter()
    tuned = initial_state(problem, seed)
    twin = ModelTwin(problem)
    trials: list[TrialState] = []
    peaks: list[tuple[float, float]] = []
    rng = np.random.default_rng(seed)
    while True:
        state = StudyState(
            problem,
            EXPERIMENT,
            LIMITS,
            max_experiments,
            seed,
            tuned["model_optimum"],
            tuple(trials),
        )
        decision = decide(state, twin)
        for proposal in decision.proposals:
            if proposal.refusal is not None:
                trials.append(TrialState(proposal.kind, "refused", proposal.gains))
                continue
            source = render(
                describe_controller(1, proposal.gains, problem=problem, Ts=EXPERIMENT["Ts"]),
                "python",
            )
            controller = load_controller(next(iter(source.values())))
            recording = run_experiment(BENCH, controller, Experiment.from_dict(EXPERIMENT), rng=rng)
            measured = measure(
                parse_traces(recording.traces(), EXPERIMENT), EXPERIMENT, Tc=twin.Tc, limits=LIMITS
            )
            status = "unsafe" if measured["unsafe"] else "measured"
            trials.append(TrialState(proposal.kind, status, proposal.gains, measured["J"]))
            peaks.append((recording.true_torque_peak, recording.true_shaft_torque_peak))
        if decision.done:
            break
    verification = trials[0].J or float("nan")
    best = decision.recommendation or {"position": -1, "J": float("nan")}
    used = sum(1 for t in trials if t.status != "refused")
    refused = len(trials) - used
    unsafe = sum(1 for t in trials if t.status == "unsafe")
    true_violations = sum(
        1 for me, ms in peaks if me > LIMITS.torque_peak or ms > LIMITS.shaft_torque_peak
    )
    change = (best["J"] / verification - 1.0) * 100.0
    print(
        f"seed {seed}: model optimum measured J {verification:.6f}; recommended (trial "
        f"{best['position'] + 1}) measured J {best['J']:.6f} ({change:+.2f} %); experiments "
        f"{used}, refused {refused}, measured unsafe {unsafe}, true peaks over the limits "
        f"{true_violations}; max true |me| {max(p[0] for p in peaks):.3f}, |ms| "
        f"{max(p[1] for p in peaks):.3f}; {time.perf_counter() - started:.0f} s "
        f"(load {load_average()})",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--max-experiments", type=int, default=12)
    args = parser.parse_args()
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False
    ).stdout.strip()
    print(f"commit {commit}, {datetime.now(UTC):%Y-%m-%d %H:%M} UTC")
    print("machine: AMD EPYC family 25 model 17 (Zen 4, AVX-512), 2 cores under KVM, shared")
    print(f"bench {BENCH.to_dict()}")
    print(f"experiment {EXPERIMENT}, limits {LIMITS.to_dict()}, structure 1, model = MODEL.md")
    print(f"load average before: {load_average()}")
    for seed in args.seeds:
        one_study(seed, args.max_experiments)


if __name__ == "__main__":
    from bench.provenance import measured

    raise SystemExit(measured(main))
