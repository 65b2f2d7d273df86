"""The numbers a reproduction measures, computed from the engine and the optimisers each run.

Nothing here is typed in: pole placement comes from
:func:`drivetune.engine.pole_placement_gains`, the observer from
:class:`drivetune.engine.Observer` and :func:`drivetune.engine.observer_tradeoff`, scores and
metrics from :class:`drivetune.engine.Problem` and :func:`drivetune.engine.evaluate_gains`,
responses from :func:`drivetune.engine.simulate` on the figure scenarios, the tuned study from
:func:`drivetune.jobs.runner.run_study_in_process` and the optimiser comparison from the
repeatability study (:mod:`drivetune.reports.repeatability`). The paper's own numbers enter
only as Table 1's gains (:mod:`drivetune.engine.paper`).

Gain sets are named: ``"run5"`` (the paper's selected run), ``"run1"`` … ``"run12"`` (every row
of Table 1) and ``"tuned"`` (the lowest-J run of drivetune's own study, BiOA at the configured
budget).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from drivetune.engine import (
    GAIN_NAMES,
    GainEvaluation,
    Observer,
    Plant,
    Problem,
    Response,
    Scenario,
    characteristic_polynomial,
    desired_polynomial,
    evaluate_gains,
    figure_scenarios,
    gains_vector,
    metrics_by_inertia,
    observer_tradeoff,
    pole_placement_gains,
    simulate,
)
from drivetune.engine.metrics import Metrics
from drivetune.engine.paper import SELECTED_RUN, TABLE1
from drivetune.engine.scenarios import FIGURE_INERTIAS, FIGURE_SPEEDS
from drivetune.jobs.outcome import RunOutcome
from drivetune.jobs.summary import StudySummary
from drivetune.reports.reproduction.config import (
    OBSERVER_OMEGAS,
    OPTIMIZERS,
    ReproductionConfig,
)

#: Structures the paper optimises and compares (§3.3: "structures 1 and 3 are evaluated").
STRUCTURES: tuple[int, ...] = (1, 3)
#: ωrf and ξr of the paper's pole placement (Fig. 7).
POLE_OMEGA, POLE_XI = 30.0, 0.7
#: Structure 3's lag for the pole-placement comparison of Fig. 7 [choice]: eqs. (13)-(16) ignore
#: the delay, the paper states none for Fig. 7; Table 1's bound td = 0.203 s (= T1) is used.
FIG7_TD = 0.203
#: Share of the horizon whose mean torque is the steady-state torque.
STEADY_FRACTION = 0.1

# The simulated bench of claims 38-41 (§4.2): the engine with the imperfections the paper names
# for its test bench, on Table 2's parameters (T1 = 0.203 s, T2 = 0.285 s, Tc = 0.0026 s, the
# engine's default plant; fs = 2 kHz, the default Ts = 0.5 ms), never a hardware result.
#: Pulses per revolution of the motor encoder the controller reads (§4.2: 36,000).
BENCH_ENCODER_PULSES = 36_000
#: ωN, the speed 1 p.u. stands for (rad/s) [choice: Table 2 gives none; 1500 rpm, the usual
#: rated speed of a 500 W DC machine], which sets the encoder's step in p.u.
BENCH_RATED_SPEED = 157.08
#: Computation delay (samples) [choice: one sample, the torque computed at k applied at k + 1].
BENCH_DELAY_SAMPLES = 1


def bench_scenario(scenario: Scenario) -> Scenario:
    """``scenario`` on the simulated bench: the same steps, noise σ and seed, read through the
    36,000-pulse encoder and applied one sample late (MODEL.md §13)."""
    return dataclasses.replace(
        scenario,
        encoder_pulses=BENCH_ENCODER_PULSES,
        rated_speed=BENCH_RATED_SPEED,
        delay_samples=BENCH_DELAY_SAMPLES,
    )


Tick = Callable[[str], None]
"""Progress: called after each unit of work with a short label."""


def _no_tick(_label: str) -> None:
    return None


def table1_gains(structure: int, run: int) -> dict[str, float]:
    """Gains of Table 1's run ``run`` (1-based) for ``structure``."""
    return dict(TABLE1[structure][run - 1])


def rise_time(t: np.ndarray, speed: np.ndarray, reference: float) -> float | None:
    """10 → 90 % rise time of ``speed`` towards a step of ``reference`` (None if never reached)."""
    if reference == 0.0:
        return None
    scaled = speed / reference
    low = np.flatnonzero(scaled >= 0.1)
    high = np.flatnonzero(scaled >= 0.9)
    if low.size == 0 or high.size == 0:
        return None
    return float(t[high[0]] - t[low[0]])


def figure_case_metrics(response: Response, labels: tuple[str, ...]) -> dict[str, Metrics]:
    """Metrics of each inertia row of a figure response: the engine's plus the phase metrics.

    Added to :func:`drivetune.engine.metrics_by_inertia`: ``rise_time`` (10-90 % of ω2),
    ``peak_me_start`` (max |me| before the load step), ``peak_me_load`` (max |me| after it),
    ``min_me`` (the deepest negative torque excursion), ``steady_me`` (mean me over the last
    10 % of the horizon), ``torque_ripple`` (mean |me[k] − me[k−1]|, p.u. per sample: how
    rough the torque is) and ``score``, the per-plant score of a scenario set (issue 21),
    ``0.8·(mean|ωr − ω2| + mean|ω1 − ω2|) + 0.2·mean|me − mL|`` (eq. 23's terms, one plant).
    """
    metrics = metrics_by_inertia(response, labels)
    split = response.load_step_index
    steady = max(1, int(round(STEADY_FRACTION * response.t.size)))
    reference = float(response.wref[0])
    for row, label in enumerate(labels):
        me = response.torque_motor[row]
        metrics[label].update(
            rise_time=rise_time(response.t, response.omega_load[row], reference),
            peak_me_start=float(np.max(np.abs(me[:split]))) if split > 0 else None,
            peak_me_load=float(np.max(np.abs(me[split:]))) if split < me.size else None,
            min_me=float(me.min()),
            steady_me=float(me[-steady:].mean()),
            torque_ripple=float(np.mean(np.abs(np.diff(me)))),
            score=float(
                0.8
                * (
                    np.mean(np.abs(response.wref - response.omega_load[row]))
                    + np.mean(np.abs(response.omega_motor[row] - response.omega_load[row]))
                )
                + 0.2 * np.mean(np.abs(me - response.load))
            ),
        )
    return metrics


def inertia_label(scale: float) -> str:
    """``1.0 -> "T2n"``, ``3.0 -> "3T2n"``."""
    return "T2n" if scale == 1.0 else f"{scale:g}T2n"


def speed_label(speed: float) -> str:
    """``0.05 -> "0.05 p.u."``."""
    return f"{speed:g} p.u."


@dataclass(frozen=True)
class FigureMetrics:
    """Figs. 10-13 measured for one gain set of one structure."""

    #: Speed label → inertia label → :func:`figure_case_metrics`.
    metrics: Mapping[str, Mapping[str, Metrics]]
    #: Speed label → mean |ω2(T2n) − ω2(3·T2n)|: how much the load inertia moves the load speed.
    inertia_sensitivity: Mapping[str, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form: ``{"metrics": {speed: {inertia: {...}}}, "inertia_sensitivity"}``."""
        return {
            "metrics": {
                speed: {inertia: dict(m) for inertia, m in rows.items()}
                for speed, rows in self.metrics.items()
            },
            "inertia_sensitivity": dict(self.inertia_sensitivity),
        }


@dataclass
class FigureResponses:
    """Responses of Figs. 10-13 for any gain set, simulated on demand and cached.

    :meth:`measure` gives a :class:`FigureMetrics`. With ``bench`` the scenarios run on the
    simulated bench (:func:`bench_scenario`).
    """

    noise_sigma: float
    seed: int
    bench: bool = False
    _cache: dict[tuple[int, str], FigureMetrics] = field(default_factory=dict)

    def measure(self, structure: int, name: str, gains: dict[str, float]) -> FigureMetrics:
        """Metrics per speed and inertia, and the inertia sensitivity per speed."""
        key = (structure, name)
        if key not in self._cache:
            labels = tuple(inertia_label(s) for s in FIGURE_INERTIAS)
            metrics: dict[str, dict[str, Metrics]] = {}
            sensitivity: dict[str, float] = {}
            for case in figure_scenarios(self.noise_sigma, self.seed):
                scenario = bench_scenario(case.scenario) if self.bench else case.scenario
                response = simulate(structure, gains, t2_scales=case.t2_scales, scenario=scenario)
                speed = speed_label(case.scenario.wref)
                metrics[speed] = figure_case_metrics(response, labels)
                nominal = case.t2_scales.index(1.0)
                heavy = case.t2_scales.index(3.0)
                sensitivity[speed] = float(
                    np.mean(np.abs(response.omega_load[nominal] - response.omega_load[heavy]))
                )
            self._cache[key] = FigureMetrics(metrics, sensitivity)
        return self._cache[key]


@dataclass(frozen=True)
class Fig7Case:
    """Fig. 7 for one structure: the pole-placement gains and the metrics at T2n."""

    gains: dict[str, float]
    #: :func:`figure_case_metrics` at the nominal inertia.
    metrics: Metrics

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form: ``{"gains", "metrics"}``."""
        return {"gains": dict(self.gains), "metrics": dict(self.metrics)}


@dataclass(frozen=True)
class TunedStudy:
    """drivetune's own study of one structure (:func:`tuned_study`)."""

    #: Every run, evaluated (gains, J, metrics, stability), in run order.
    runs: tuple[RunOutcome, ...]
    #: The study's summary: statistics, best and preferred run (the paper's rule).
    summary: StudySummary

    @property
    def best(self) -> RunOutcome:
        """The summary's best run: the lowest J, the lowest index among equals."""
        index = self.summary.best_run_index
        return next(run for run in self.runs if run.index == index)

    @property
    def evaluation(self) -> GainEvaluation:
        """The best run's gains, J, metrics and stability sweep."""
        return run_evaluation(self.best)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form: ``{"runs", "summary", "best"}``, a run as ``{"index", "gains", "J",
        "stable", "metrics", "stability"}``."""
        runs = [_run_dict(run) for run in self.runs]
        return {"runs": runs, "summary": self.summary.to_dict(), "best": _run_dict(self.best)}


def run_evaluation(run: RunOutcome) -> GainEvaluation:
    """An evaluated run as the :class:`~drivetune.engine.GainEvaluation` of its gains."""
    if run.stable is None or run.stability is None:
        raise ValueError(f"run {run.index} was not evaluated")
    return GainEvaluation(
        gains=dict(run.gains),
        J=run.J,
        stable=run.stable,
        metrics=dict(run.metrics.by_inertia),
        stability=run.stability,
        limits=run.metrics.limits,
    )


def _run_dict(run: RunOutcome) -> dict[str, Any]:
    return {
        "index": run.index,
        "gains": dict(run.gains),
        "J": run.J,
        "stable": run.stable,
        "metrics": run.metrics.to_dict(),
        "stability": run.stored_stability,
    }


@dataclass(frozen=True)
class FitnessStatistics:
    """:func:`drivetune.jobs.summary.summarize_fitness` of a set of runs."""

    count: int
    best: float | None
    median: float | None
    worst: float | None
    mean: float | None
    std: float | None


@dataclass(frozen=True)
class PairTest:
    """Two optimisers' J compared (:func:`drivetune.reports.stats.compare_samples`)."""

    a: str
    b: str
    u: float | None
    p_value: float | None
    p_holm: float | None
    a12: float | None
    magnitude: str | None
    lower: str | None
    better: str | None


@dataclass(frozen=True)
class OptimiserRuns:
    """One optimiser's runs on one structure in the repeatability study."""

    J: FitnessStatistics
    #: (median J − best seen) / |best seen|.
    median_gap: float
    #: J of every run, in run order.
    run_J: tuple[float, ...]


@dataclass(frozen=True)
class OptimiserComparison:
    """BiOA, PSO and GWO on one structure at equal budgets (:func:`repeatability`)."""

    #: The lowest J any optimiser reached.
    best_seen: float
    optimizers: Mapping[str, OptimiserRuns]
    #: Every pair of optimisers, in the study's order.
    pairs: tuple[PairTest, ...]

    @classmethod
    def from_report(cls, report: Mapping[str, Any]) -> OptimiserComparison:
        """Read one structure of the repeatability report
        (:func:`drivetune.reports.repeatability.analysis.structure_report`)."""
        return cls(
            best_seen=report["best_seen"],
            optimizers={
                name: OptimiserRuns(
                    J=FitnessStatistics(**cell["J"]),
                    median_gap=cell["median_gap"],
                    run_J=tuple(run["J"] for run in cell["runs"]),
                )
                for name, cell in report["optimizers"].items()
            },
            pairs=tuple(PairTest(**pair) for pair in report["pairs"]),
        )

    def to_dict(self) -> dict[str, Any]:
        """The report's summary of it: ``{"best_seen", "optimizers": {name: {"J",
        "median_gap"}}, "pairs"}``."""
        return {
            "best_seen": self.best_seen,
            "optimizers": {
                name: {"J": dataclasses.asdict(cell.J), "median_gap": cell.median_gap}
                for name, cell in self.optimizers.items()
            },
            "pairs": [dataclasses.asdict(pair) for pair in self.pairs],
        }


@dataclass
class Evidence:
    """Everything measured for one reproduction; the claims read their checks from here."""

    config: ReproductionConfig
    pole_placement: dict[int, PolePlacement]
    observer: ObserverAnalysis
    fig7: dict[int, Fig7Case]
    table1: dict[int, tuple[GainEvaluation, ...]]
    tuned: dict[int, TunedStudy]
    repeatability: dict[int, OptimiserComparison]
    figures: FigureResponses
    bench_figures: FigureResponses

    def gains(self, structure: int, name: str) -> dict[str, float]:
        """A named gain set: ``"runN"`` (Table 1) or ``"tuned"``."""
        if name == "tuned":
            return dict(self.tuned[structure].best.gains)
        return table1_gains(structure, int(name.removeprefix("run")))

    def figure(self, structure: int, name: str) -> FigureMetrics:
        """Figs. 10-13 metrics of a named gain set (see :class:`FigureResponses`)."""
        return self.figures.measure(structure, name, self.gains(structure, name))

    def bench_figure(self, structure: int, name: str) -> FigureMetrics:
        """The same metrics on the simulated bench (:func:`bench_scenario`)."""
        return self.bench_figures.measure(structure, name, self.gains(structure, name))

    def on_bench(self) -> Evidence:
        """This evidence with the figure responses of the simulated bench in place of the
        simulation's, so a response claim's measurement reads the bench."""
        return dataclasses.replace(self, figures=self.bench_figures)

    def evaluation(self, structure: int, name: str) -> GainEvaluation:
        """J, metrics at T2n/3T2n/5T2n and the stability sweep of a named gain set."""
        if name == "tuned":
            return self.tuned[structure].evaluation
        return self.table1[structure][int(name.removeprefix("run")) - 1]


@dataclass(frozen=True)
class PolePlacement:
    """Eqs. (9)-(16)'s gains for one structure and the roots of (6)/(7) against those of (8)."""

    gains: dict[str, float]
    #: Roots of (6)/(7) with the gains, as (real, imaginary).
    poles: tuple[tuple[float, float], ...]
    #: Roots of the desired polynomial (8), as (real, imaginary).
    desired: tuple[tuple[float, float], ...]
    #: Largest distance of a root of (6)/(7) from the nearest root of (8), / ωrf.
    max_distance: float


@dataclass(frozen=True)
class ObserverPoles:
    """The error poles of (18) at one observer bandwidth ``omega`` (ξo = 1)."""

    omega: float
    #: Largest real part of a root (negative: every root in the left half-plane).
    max_real: float
    #: Largest distance of a root from the repeated root −ωo, / ωo.
    max_distance: float


@dataclass(frozen=True)
class TradeoffPoint:
    """One bandwidth of Fig. 6d's trade-off (:func:`drivetune.engine.observer_tradeoff`)."""

    omega: float
    #: Settling time of m̂s after a torque step (s); None when it never settles.
    settling_time: float | None
    #: Steady-state RMS error of m̂s with the measurement noise (p.u.).
    rms_error: float


@dataclass(frozen=True)
class ObserverAnalysis:
    """Fig. 6: the observer's error poles and its settling/noise trade-off over ωo."""

    poles: tuple[ObserverPoles, ...]
    tradeoff: tuple[TradeoffPoint, ...]
    #: The ωo nearest the trade-off's ideal corner (:func:`tradeoff_knee`), None below 2 points.
    knee_omega: float | None


def pole_placement() -> dict[int, PolePlacement]:
    """Gains of eqs. (9)-(16) and the roots of (6)/(7) against those of (8), per structure."""
    desired = np.roots(desired_polynomial(POLE_OMEGA, POLE_XI))
    out: dict[int, PolePlacement] = {}
    for structure in (1, 2):
        gains = pole_placement_gains(structure, POLE_OMEGA, POLE_XI)
        poles = np.roots(characteristic_polynomial(structure, gains))
        distance = max(float(np.min(np.abs(desired - p))) for p in poles) / POLE_OMEGA
        out[structure] = PolePlacement(
            gains=gains,
            poles=tuple((float(p.real), float(p.imag)) for p in poles),
            desired=tuple((float(p.real), float(p.imag)) for p in desired),
            max_distance=distance,
        )
    return out


def observer_analysis(seed: int) -> ObserverAnalysis:
    """Fig. 6: the error poles of (18) and the settling/noise trade-off over ωo at ξo = 1."""
    T1 = Plant().T1
    rows = []
    for omega in OBSERVER_OMEGAS:
        q = Observer(xi=1.0, omega=omega).gains(T1)
        roots = np.roots([1.0, *(qi / T1 for qi in q)])
        rows.append(
            ObserverPoles(
                omega=omega,
                max_real=float(roots.real.max()),
                max_distance=float(np.abs(roots + omega).max() / omega),
            )
        )
    tradeoff = observer_tradeoff(np.array(OBSERVER_OMEGAS), rng=np.random.default_rng(seed))
    return ObserverAnalysis(
        poles=tuple(rows),
        tradeoff=tuple(
            TradeoffPoint(r["omega"], r["settling_time"], r["rms_error"]) for r in tradeoff
        ),
        knee_omega=tradeoff_knee(tradeoff),
    )


def tradeoff_knee(rows: Sequence[Mapping[str, Any]]) -> float | None:
    """The ωo of the trade-off curve closest to the ideal corner (0 settling, 0 noise).

    Both axes are normalised to [0, 1] over the sweep (min → 0, max → 1) so neither unit wins;
    rows that never settle are left out.
    """
    usable = [r for r in rows if r["settling_time"] is not None]
    if len(usable) < 2:
        return None
    settle = np.array([r["settling_time"] for r in usable])
    noise = np.array([r["rms_error"] for r in usable])

    def unit(values: np.ndarray) -> np.ndarray:
        span = values.max() - values.min()
        return (values - values.min()) / span if span > 0 else np.zeros_like(values)

    distance = np.hypot(unit(settle), unit(noise))
    return float(usable[int(np.argmin(distance))]["omega"])


def fig7() -> dict[int, Fig7Case]:
    """Fig. 7: each structure with the pole-placement gains, nominal inertia, the default scenario.

    Structure 3 gets Structure 2's gains and ``td`` = :data:`FIG7_TD`.
    """
    out: dict[int, Fig7Case] = {}
    for structure in (1, 2, 3):
        gains = pole_placement_gains(structure, POLE_OMEGA, POLE_XI)
        if structure == 3:
            gains["td"] = FIG7_TD
        response = simulate(structure, gains, scenario=Scenario())
        metrics = figure_case_metrics(response, ("T2n",))["T2n"]
        out[structure] = Fig7Case(gains, metrics)
    return out


def table1_evaluations() -> dict[int, tuple[GainEvaluation, ...]]:
    """Every Table 1 row under drivetune's default problem of its structure (eq. 23 + metrics)."""
    out: dict[int, tuple[GainEvaluation, ...]] = {}
    for structure in STRUCTURES:
        problem = Problem(structure=structure)
        out[structure] = tuple(
            evaluate_gains(problem, gains_vector(structure, gains)) for gains in TABLE1[structure]
        )
    return out


def tuned_study(config: ReproductionConfig, structure: int, tick: Tick) -> TunedStudy:
    """drivetune's own study of a structure: BiOA, ``runs`` × ``budget``, through the jobs runner:
    the evaluated runs and the summary (best and preferred run by the paper's rule)."""
    from drivetune.jobs.runner import execute_run, run_study_in_process

    def execute(spec: Any, index: int, callback: Any) -> Any:
        outcome = execute_run(spec, index, callback)
        tick(f"S{structure} tuned run {index + 1}")
        return outcome

    spec = {
        "problem": {"structure": structure},
        "optimizer": {"name": "bioa"},
        "budget": {"max_evals": config.budget},
        "runs": config.runs,
        "seed": config.seed,
        "name": f"reproduction S{structure}",
    }
    result = run_study_in_process(spec, execute=execute)
    return TunedStudy(runs=tuple(result.runs), summary=result.summary)


def repeatability(config: ReproductionConfig, tick: Tick) -> dict[int, OptimiserComparison]:
    """BiOA, PSO and GWO at equal budgets on Structures 1 and 3 (the repeatability study)."""
    from drivetune.reports.repeatability.analysis import build_report
    from drivetune.reports.repeatability.study import BenchConfig, problem_of, run_study

    bench = BenchConfig(
        structures=STRUCTURES,
        optimizers=OPTIMIZERS,
        runs=config.runs,
        budget=config.budget,
        seed=config.seed,
    )
    study = run_study(bench, tick)
    problems = {}
    for structure in STRUCTURES:
        problem = problem_of(structure)
        problems[structure] = (problem.gain_names, problem.bounds_array)
    report = build_report(bench, study, problems)
    return {
        structure: OptimiserComparison.from_report(report["structures"][str(structure)])
        for structure in STRUCTURES
    }


def repeatability_units(config: ReproductionConfig) -> int:
    """Progress units of :func:`repeatability` (runs plus determinism repeats)."""
    return len(STRUCTURES) * len(OPTIMIZERS) * (config.runs + 1)


def measure(config: ReproductionConfig, tick: Tick = _no_tick) -> Evidence:
    """Compute the evidence every claim reads (the expensive part of a reproduction)."""
    table1 = table1_evaluations()
    tick("Table 1 under eq. (23)")
    tuned = {s: tuned_study(config, s, tick) for s in STRUCTURES}
    comparison = repeatability(config, tick)
    return Evidence(
        config=config,
        pole_placement=pole_placement(),
        observer=observer_analysis(config.seed),
        fig7=fig7(),
        table1=table1,
        tuned=tuned,
        repeatability=comparison,
        figures=FigureResponses(config.noise_sigma, config.seed),
        bench_figures=FigureResponses(config.noise_sigma, config.seed, bench=True),
    )


def measure_units(config: ReproductionConfig) -> int:
    """Progress units of :func:`measure`."""
    return 1 + len(STRUCTURES) * config.runs + repeatability_units(config)


__all__ = [
    "GAIN_NAMES",
    "SELECTED_RUN",
    "STRUCTURES",
    "Evidence",
    "FigureResponses",
    "bench_scenario",
    "FIGURE_INERTIAS",
    "FIGURE_SPEEDS",
    "measure",
    "measure_units",
    "rise_time",
    "table1_gains",
    "tradeoff_knee",
]
