"""Bench studies against black-box tuning on mismatched simulated benches (issue 20, item 6).

Each bench is a :class:`drivetune.testbench.BenchDrive` (solve_ivp, the exported Python
controller, its own physics); the study's model is Table 2's plant (``Problem(structure=S)``).
Three ways to tune the bench, each with at most ``--max-experiments`` experiments on it, every
experiment the study's step (or, for the bench study's identification, its excitation):

- ``bench study``: the policy of :mod:`drivetune.jobs.bench_policy` in process, as the service
  and ``drivetune testbench`` run it over HTTP without the database: the model tuned with
  ``auto``; an identification trial (the model's optimum on the step with a PRBS); the twin
  fitted (every effect the engine models, :mod:`drivetune.jobs.bench_calibration`) and tuned
  with ``auto`` under the limits; its optimum verified; CMA-ES refinement on measured J unless
  the verification agreed with the prediction; every candidate through the safety gate;
- ``cmaes``: the ``cmaes`` package's ask/tell from the model's optimum (step 0.02 of the box,
  population 4: the refinement's own settings, without the twin), told the measured J;
- ``tpe``: Optuna's TPE sampler over the problem's box, the model's optimum enqueued as its
  first trial, told the measured J.

Each recommends the safe measured trial of lowest measured J. The figure of merit is the
*true* J of the recommended gains — the bench objective on the engine with the bench's true
parameters and effects and its noise σ (one fixed draw, the same for every candidate) —
relative to the bench's optimum: the minimum of that same J found offline by a long ``auto`` run
(``--optimum-budget`` evaluations) under the limits, checked against the simulator (the
simulator's J of the optimum, noise-free and with noise, beside the engine's). Counted per
study: experiments used, refused by the gate, measured unsafe (the service's judgement from the
traces), and experiments whose *true* peaks (which the simulator knows) exceed the limits.

    .venv/bin/python bench/bench_study.py [--benches A B C] [--seeds 0 1 2] [--structure 1]
        [--methods "bench study" cmaes tpe] [--optima bench/results/bench_study_optima.json]

Seeds as separate processes, one after another (each appends its lines; the bench's optimum is
computed once and kept in ``--optima``, keyed by bench, structure and budget, so a later
process reuses it; ``bench/bench_study_table.py`` merges every seed of every run)::

    for seed in 0 1 2; do
        .venv/bin/python bench/bench_study.py --benches A --seeds $seed >> out.txt
    done

Each bench-study line ends with where its time went (``time: simulator …, model tuning …,
calibration …, policy …``): the test-bench simulator's experiments, the model's ``auto``
tuning, the calibration (fit and twin tuning) and the policy's gate predictions.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]  # bench/queue.py
sys.path.insert(0, str(_HERE.parent))

import numpy as np  # noqa: E402

from drivetune.engine.problem import Problem  # noqa: E402
from drivetune.export import describe_controller, render  # noqa: E402
from drivetune.identify import TwinParameters  # noqa: E402
from drivetune.jobs.bench_calibration import calibrate, calibrated_twin, twin_problem  # noqa: E402
from drivetune.jobs.bench_policy import (  # noqa: E402
    AVOID,
    REFINE_POPULATION,
    REFINE_SIGMA,
    StudyState,
    TrialState,
    decide,
    initial_state,
    needs_calibration,
)
from drivetune.jobs.bench_traces import measure, parse_traces  # noqa: E402
from drivetune.jobs.bench_twin import Limits, ModelTwin, Twin  # noqa: E402
from drivetune.optimizers import Budget, minimize  # noqa: E402
from drivetune.testbench import BenchDrive, Experiment, load_controller, run_experiment  # noqa: E402

EXPERIMENT = {"Ts": 5e-4, "horizon": 2.0, "wref": 1.0, "load": 1.0, "load_time": 1.0}
LIMITS = Limits(torque_peak=3.0, shaft_torque_peak=4.0)
NOISE = 0.002
BENCHES: dict[str, tuple[str, BenchDrive]] = {
    "A": (
        "T2 +40 %, Tc -25 %",
        BenchDrive(T2=0.285 * 1.4, Tc=0.0026 * 0.75, noise_sigma=NOISE),
    ),
    "B": (
        "T1 +20 %, Tc doubled",
        BenchDrive(T1=0.203 * 1.2, Tc=0.0026 * 2.0, noise_sigma=NOISE),
    ),
    "C": (
        "T1 +10 %, T2 +20 %, Tc -10 %, friction c1 0.02 + b1 0.01, 0.8 ms lag",
        BenchDrive(
            T1=0.203 * 1.1,
            T2=0.285 * 1.2,
            Tc=0.0026 * 0.9,
            c1=0.02,
            b1=0.01,
            Ti=0.8e-3,
            noise_sigma=NOISE,
        ),
    ),
}
TRUE_NOISE_SEED = 12345
METHODS = ("bench study", "cmaes", "tpe")


def load_average() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


@dataclass
class Bench:
    """One simulated bench, its true J (engine) and its experiments (simulator)."""

    name: str
    drive: BenchDrive
    problem: Problem
    rng: np.random.Generator
    peaks: list[tuple[float, float]] = field(default_factory=list)
    simulator_seconds: float = 0.0

    def truth(self) -> Problem:
        d = self.drive
        twin = TwinParameters(
            T1=d.T1, T2=d.T2, Tc=d.Tc, Ti=d.Ti, delay_samples=d.delay_samples, Dc=d.Dc,
            b1=d.b1, b2=d.b2, c1=d.c1, c2=d.c2, friction_width=d.friction_width,
        )  # fmt: skip
        problem = twin_problem(self.problem, twin, EXPERIMENT, LIMITS, noise_sigma=d.noise_sigma)
        return replace(problem, scenario=replace(problem.scenario, noise_seed=TRUE_NOISE_SEED))

    def run(
        self, gains: Mapping[str, float], experiment: Mapping[str, Any], Tc: float, *, noise: bool
    ) -> dict[str, Any]:
        """One experiment: measured as the service measures it, the true peaks recorded."""
        source = render(
            describe_controller(
                self.problem.structure, dict(gains), problem=self.problem, Ts=experiment["Ts"]
            ),
            "python",
        )
        controller = load_controller(next(iter(source.values())))
        drive = self.drive if noise else _noise_free(self.drive)
        started = time.perf_counter()
        recording = run_experiment(
            drive, controller, Experiment.from_dict(dict(experiment)), rng=self.rng
        )
        self.simulator_seconds += time.perf_counter() - started
        traces = parse_traces(recording.traces(), experiment)
        measured = measure(
            traces,
            experiment,
            Tc=Tc,
            limits=LIMITS,
            weights=self.problem.weights,
        )
        if noise:
            self.peaks.append((recording.true_torque_peak, recording.true_shaft_torque_peak))
        return {**measured, "traces": traces}


def _noise_free(drive: BenchDrive) -> BenchDrive:
    return BenchDrive.from_dict({**drive.to_dict(), "noise_sigma": 0.0})


@dataclass
class Outcome:
    gains: dict[str, float] | None
    used: int
    refused: int
    unsafe: int
    violations: int
    note: str = ""


def _recommend(trials: list[tuple[dict[str, float], float | None, bool]]) -> dict[str, float]:
    safe = [(J, g) for g, J, unsafe in trials if J is not None and not unsafe]
    return min(safe, key=lambda item: item[0])[1]


def _true_violations(bench: Bench) -> int:
    return sum(
        1 for me, ms in bench.peaks if me > LIMITS.torque_peak or ms > LIMITS.shaft_torque_peak
    )


def bench_study(bench: Bench, seed: int, budget: int, max_experiments: int) -> Outcome:
    problem = bench.problem
    bench.simulator_seconds = 0.0
    clock = time.perf_counter()
    tuned = initial_state(problem, seed, budget, experiment=EXPERIMENT, limits=LIMITS)
    seconds = {"model tuning": time.perf_counter() - clock, "calibration": 0.0, "policy": 0.0}
    trials: list[TrialState] = []
    calibration: dict[str, Any] | None = None
    traces: list[Any] = []
    twin: Twin = ModelTwin(problem)
    while True:
        state = StudyState(
            problem, EXPERIMENT, LIMITS, max_experiments, seed, tuned["model_optimum"],
            tuple(trials), calibration,
        )  # fmt: skip
        if needs_calibration(state):
            clock = time.perf_counter()
            calibration = calibrate(problem, EXPERIMENT, LIMITS, traces, seed=seed, budget=budget)
            twin = calibrated_twin(problem, EXPERIMENT, calibration)
            seconds["calibration"] += time.perf_counter() - clock
            continue
        clock = time.perf_counter()
        decision = decide(state, twin)
        seconds["policy"] += time.perf_counter() - clock
        for proposal in decision.proposals:
            if proposal.refusal is not None:
                trials.append(TrialState(proposal.kind, "refused", proposal.gains))
                continue
            experiment = proposal.experiment or EXPERIMENT
            measured = bench.run(proposal.gains, experiment, twin.Tc, noise=True)
            if proposal.experiment is not None:
                traces.append(measured["traces"])
            status = "unsafe" if measured["unsafe"] else "measured"
            trials.append(
                TrialState(
                    proposal.kind, status, proposal.gains, measured["J"], proposal.predicted.J
                )
            )
        if decision.done:
            break
    best = decision.recommendation
    used = sum(1 for t in trials if t.status != "refused")
    note = "" if calibration is None else _identified(calibration, bench.drive)
    verification = next((t for t in trials if t.kind == "verification"), None)
    if verification is not None and verification.J is not None and verification.predicted_J:
        note += (
            f"; verification measured J {verification.J:.6g}, predicted "
            f"{verification.predicted_J:.6g} ({verification.J / verification.predicted_J - 1:+.2%})"
        )
    spent = {"simulator": bench.simulator_seconds, **seconds}
    return Outcome(
        None if best is None else dict(best["gains"]),
        used,
        len(trials) - used,
        sum(1 for t in trials if t.status == "unsafe"),
        _true_violations(bench),
        f"{note}; {decision.reason}; time: "
        + ", ".join(f"{name} {value:.0f} s" for name, value in spent.items()),
    )


def _identified(calibration: Mapping[str, Any], drive: BenchDrive) -> str:
    fitted = calibration["identification"]["twin"]  # a dropped lag is 0, not estimated
    parts = []
    for name in ("T1", "T2", "Tc", "Ti"):
        true = getattr(drive, name)
        value = fitted[name]
        parts.append(
            f"{name} {value:.4g} ({value / true - 1:+.1%})" if true else f"{name} {value:.2g}"
        )
    return "identified " + ", ".join(parts)


def black_box(
    bench: Bench,
    model_optimum: Mapping[str, float],
    ask: Callable[[int], dict[str, float]],
    tell: Callable[[int, float], None],
    max_experiments: int,
) -> Outcome:
    trials: list[tuple[dict[str, float], float | None, bool]] = []
    Tc = bench.problem.plant.Tc  # a black-box user estimates the shaft torque with the model's Tc
    for number in range(max_experiments):
        gains = dict(model_optimum) if number == 0 else ask(number)
        measured = bench.run(gains, EXPERIMENT, Tc, noise=True)
        trials.append((gains, measured["J"], measured["unsafe"]))
        tell(number, measured["J"] + (AVOID if measured["unsafe"] else 0.0))
    return Outcome(
        _recommend(trials),
        len(trials),
        0,
        sum(1 for _, _, unsafe in trials if unsafe),
        _true_violations(bench),
    )


def cmaes_baseline(bench: Bench, seed: int, model_optimum: Mapping[str, float], n: int) -> Outcome:
    from cmaes import CMA

    box = np.asarray(bench.problem.bounds_array)
    low, width = box[:, 0], box[:, 1] - box[:, 0]
    names = bench.problem.gain_names
    start = np.array([model_optimum[name] for name in names])
    strategy = CMA(
        mean=np.clip((start - low) / width, 0.0, 1.0),
        sigma=REFINE_SIGMA,
        bounds=np.tile([0.0, 1.0], (len(names), 1)),
        seed=seed,
        population_size=REFINE_POPULATION,
    )
    asked: dict[int, np.ndarray] = {}
    told: list[tuple[np.ndarray, float]] = []

    def ask(number: int) -> dict[str, float]:
        u = strategy.ask()
        asked[number] = u
        x = low + np.clip(u, 0.0, 1.0) * width
        return {name: float(v) for name, v in zip(names, x, strict=True)}

    def tell(number: int, value: float) -> None:
        if number == 0:
            return  # the model's optimum is CMA-ES's mean, not one of its samples
        told.append((asked[number], value))
        if len(told) == strategy.population_size:
            strategy.tell(told)
            told.clear()

    return black_box(bench, model_optimum, ask, tell, n)


def tpe_baseline(bench: Bench, seed: int, model_optimum: Mapping[str, float], n: int) -> Outcome:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    box = bench.problem.bounds_array
    names = bench.problem.gain_names
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial(dict(model_optimum))
    trials: dict[int, Any] = {}

    def ask(number: int) -> dict[str, float]:
        trial = study.ask()
        trials[number] = trial
        return {
            name: trial.suggest_float(name, float(lo), float(hi))
            for name, (lo, hi) in zip(names, box, strict=True)
        }

    def tell(number: int, value: float) -> None:
        if number == 0:
            trial = study.ask()  # the enqueued model optimum
            for name, (lo, hi) in zip(names, box, strict=True):
                trial.suggest_float(name, float(lo), float(hi))
            trials[0] = trial
        study.tell(trials[number], value)

    return black_box(bench, model_optimum, ask, tell, n)


def bench_optimum(bench: Bench, truth: Problem, budget: int) -> tuple[dict[str, float], float]:
    from drivetune.jobs.chunks import chunked_objective

    result = minimize(
        "auto",
        chunked_objective(truth, threads=1, should_stop=None),
        np.asarray(truth.bounds_array),
        budget=Budget(budget),
        rng=np.random.default_rng(2026),
    )
    gains = {name: float(v) for name, v in zip(truth.gain_names, result.x, strict=True)}
    return gains, float(result.fun)


def cached_optimum(
    path: Path | None, key: str, compute: Callable[[], tuple[dict[str, float], float]]
) -> tuple[dict[str, float], float]:
    """The bench's optimum from ``path`` (a JSON file of optima by ``key``), else computed and
    added to it: it is deterministic (``auto`` from a fixed seed), so a later process reuses it."""
    stored: dict[str, Any] = {}
    if path is not None and path.exists():
        stored = json.loads(path.read_text(encoding="utf-8"))
    if key in stored:
        return dict(stored[key]["gains"]), float(stored[key]["J"])
    gains, J = compute()
    if path is not None:
        stored = json.loads(path.read_text(encoding="utf-8")) if path.exists() else {}
        stored[key] = {"gains": gains, "J": J}
        partial = path.with_suffix(f".{os.getpid()}.tmp")  # processes may share the file
        partial.write_text(json.dumps(stored, indent=1, sort_keys=True) + "\n", encoding="utf-8")
        os.replace(partial, path)
    return gains, J


def true_J(truth: Problem, gains: Mapping[str, float]) -> float:
    x = np.array([[gains[name] for name in truth.gain_names]])
    return float(truth.evaluate(x).J[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--benches", nargs="+", default=list(BENCHES), choices=list(BENCHES))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--structure", type=int, default=1)
    parser.add_argument("--max-experiments", type=int, default=12)
    parser.add_argument("--budget", type=int, default=3000, help="model and twin tuning")
    parser.add_argument("--optimum-budget", type=int, default=15000)
    parser.add_argument("--methods", nargs="+", default=list(METHODS), choices=list(METHODS))
    parser.add_argument(
        "--optima", type=Path, default=None, help="a JSON file that keeps the benches' optima"
    )
    args = parser.parse_args()
    print(
        f"experiment {EXPERIMENT}, limits {LIMITS.to_dict()}, structure {args.structure}, "
        f"model = MODEL.md Table 2; at most {args.max_experiments} experiments; model and twin "
        f"tuned with auto at {args.budget} evaluations; bench optimum: auto at "
        f"{args.optimum_budget} on the true bench; seeds {args.seeds}",
        flush=True,
    )
    rows: list[tuple[str, str, list[float], list[Outcome]]] = []
    for name in args.benches:
        description, drive = BENCHES[name]
        problem = Problem(structure=args.structure)
        bench = Bench(name, drive, problem, np.random.default_rng(0))
        truth = bench.truth()
        started = time.perf_counter()
        key = f"{name} structure {args.structure} budget {args.optimum_budget} {drive.to_dict()}"
        optimum, optimum_J = cached_optimum(
            args.optima,
            key,
            lambda bench=bench, truth=truth: bench_optimum(bench, truth, args.optimum_budget),
        )
        simulated = bench.run(optimum, EXPERIMENT, drive.Tc, noise=False)["J"]
        noisy = statistics.median(
            bench.run(optimum, EXPERIMENT, drive.Tc, noise=True)["J"] for _ in range(3)
        )
        bench.peaks.clear()
        noise_free = true_J(replace(truth, scenario=_noise_off(truth.scenario)), optimum)
        print(
            f"\nbench {name} ({description}, noise σ {drive.noise_sigma}; structure "
            f"{args.structure}): {drive.to_dict()}\n"
            f"  optimum {_gains(optimum)}: true J {optimum_J:.6f} (engine, noise draw "
            f"{TRUE_NOISE_SEED}); simulator median of 3 noisy draws {noisy:.6f}; noise-free: "
            f"engine {noise_free:.6f}, simulator {simulated:.6f} "
            f"({simulated / noise_free - 1:+.2%}); {time.perf_counter() - started:.0f} s",
            flush=True,
        )
        model_J = None
        for method in args.methods:
            gaps: list[float] = []
            outcomes: list[Outcome] = []
            for seed in args.seeds:
                started = time.perf_counter()
                bench.rng = np.random.default_rng(seed)
                bench.peaks.clear()
                model_optimum = initial_state(
                    problem, seed, args.budget, experiment=EXPERIMENT, limits=LIMITS
                )["model_optimum"]
                if model_J is None:
                    model_J = true_J(truth, model_optimum)
                    print(
                        f"  model's optimum (seed {seed}) {_gains(model_optimum)}: true J "
                        f"{model_J:.6f} ({model_J / optimum_J - 1:+.2%})",
                        flush=True,
                    )
                if method == "bench study":
                    outcome = bench_study(bench, seed, args.budget, args.max_experiments)
                elif method == "cmaes":
                    outcome = cmaes_baseline(bench, seed, model_optimum, args.max_experiments)
                else:
                    outcome = tpe_baseline(bench, seed, model_optimum, args.max_experiments)
                gap = (
                    true_J(truth, outcome.gains) / optimum_J - 1.0
                    if outcome.gains
                    else float("nan")
                )
                gaps.append(gap)
                outcomes.append(outcome)
                print(
                    f"  {method} seed {seed}: recommended {_gains(outcome.gains)} true J "
                    f"{gap:+.2%} vs the optimum; experiments {outcome.used}, refused "
                    f"{outcome.refused}, measured unsafe {outcome.unsafe}, true peaks over the "
                    f"limits {outcome.violations}; {time.perf_counter() - started:.0f} s (load "
                    f"{load_average()}){outcome.note and '; ' + outcome.note}",
                    flush=True,
                )
            rows.append((name, method, gaps, outcomes))
    print(
        "\n| bench | method | seeds | true J vs the bench's optimum: median (worst) | "
        "experiments (median) | refused by the gate | measured unsafe | true peaks over the "
        "limits |\n|---|---|---|---|---|---|---|---|"
    )
    for name, method, gaps, outcomes in rows:
        print(
            f"| {name} | {method} | {len(gaps)} | {statistics.median(gaps):+.2%} "
            f"({max(gaps):+.2%}) | {statistics.median(o.used for o in outcomes):g} | "
            f"{sum(o.refused for o in outcomes)} | {sum(o.unsafe for o in outcomes)} | "
            f"{sum(o.violations for o in outcomes)} |"
        )


def _noise_off(scenario: Any) -> Any:
    return replace(scenario, noise_sigma=0.0)


def _gains(gains: Mapping[str, float] | None) -> str:
    if gains is None:
        return "none"
    return "{" + ", ".join(f"{k} {v:.5g}" for k, v in gains.items()) + "}"


if __name__ == "__main__":
    from bench.provenance import measured

    raise SystemExit(measured(main))
