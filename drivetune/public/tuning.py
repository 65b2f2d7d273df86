"""``drivetune.tune``: a whole tuning study in this process, and its result as an object.

:func:`tune` is ``drivetune tune`` for a notebook: the same study spec, validated the same way,
run by the same :func:`drivetune.jobs.runner.run_study_in_process`, so the same seed gives the
same gains and J bit for bit. :class:`TuneResult` holds the runs (Table 1), the study summary the
queue computes (J statistics, best and preferred run) and draws its figures with matplotlib.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from drivetune.jobs.summary import STATISTICS
from drivetune.public.problem import Problem, ProblemLike, as_problem

if TYPE_CHECKING:
    import pandas
    from matplotlib.figure import Figure

    from drivetune.jobs.outcome import RunOutcome
    from drivetune.jobs.submission import Submission
    from drivetune.jobs.tune_report import TuneReport

__all__ = ["STATISTICS", "TuneResult", "TunedRun", "tune"]


@dataclass(frozen=True)
class TunedRun:
    """One independent optimiser run of a study: a row of the paper's Table 1.

    Attributes
    ----------
    index : int
        The run's index in the study, from 0 (Table 1 numbers it ``index + 1``).
    seed : int
        The run's own seed, derived from the study seed.
    gains : dict
        The best gains found, by name in the engine's order.
    J : float
        Their objective value (eq. 23).
    nfev, nit : int
        Objective evaluations and optimiser iterations spent.
    history : tuple of (iteration, evaluations, best J)
        The best-so-far J after each iteration (empty when the source did not keep it).
    stable : bool or None
        Whether the gains' loop is stable over the T2 sweep (None when not evaluated).
    metrics : dict
        RMSE and ITAE of tracking and torsion at T2n, 3·T2n and 5·T2n (eqs. 24-25).
    hypervolume : float or None
        A multi-objective run's front's hypervolume (None for one objective); its ``gains`` and
        ``J`` are then the front's recommended point.
    """

    index: int
    seed: int
    gains: dict[str, float]
    J: float
    nfev: int
    nit: int = 0
    history: tuple[tuple[int, int, float], ...] = ()
    stable: bool | None = None
    metrics: dict[str, Any] = field(default_factory=dict)
    hypervolume: float | None = None

    @classmethod
    def from_outcome(cls, outcome: RunOutcome) -> TunedRun:
        """The run of a computed :class:`~drivetune.jobs.outcome.RunOutcome`."""
        return cls(
            index=outcome.index,
            seed=outcome.seed,
            gains=dict(outcome.gains),
            J=outcome.J,
            nfev=outcome.nfev,
            nit=outcome.nit,
            history=tuple(outcome.history),
            stable=outcome.stable,
            metrics=outcome.metrics.to_dict(),
            hypervolume=outcome.hypervolume,
        )


@dataclass(frozen=True)
class TuneResult:
    """Every run of a tuning study, its summary and its figures.

    Attributes
    ----------
    problem : Problem
        The problem tuned.
    optimizer : str
        The optimiser's registry name (``auto``, ``bioa``, ``pso``, …).
    runs : tuple of TunedRun
        The runs in index order.
    summary : dict
        The study summary as the queue stores it and the service serves it (a dict, as it
        comes from either): ``best``, ``median``, ``worst``, ``mean``, ``std`` of J,
        ``best_run_index``, ``preferred_run_index`` and the ``selection`` rule.
    budget, seed : int
        Evaluations per run and the study seed.
    study_id : int or None
        The study's id when it came from a service (:class:`drivetune.Client`).
    """

    problem: Problem
    optimizer: str
    runs: tuple[TunedRun, ...]
    summary: dict[str, Any]
    budget: int
    seed: int
    study_id: int | None = None
    report: TuneReport | None = field(default=None, repr=False, compare=False)

    @property
    def label(self) -> str:
        """What :func:`drivetune.compare` calls this study: the optimiser (and study id)."""
        return self.optimizer if self.study_id is None else f"{self.optimizer} #{self.study_id}"

    @property
    def J(self) -> list[float]:
        """J of every run, in index order."""
        return [run.J for run in self.runs]

    @property
    def measure(self) -> str:
        """What the study is measured and compared by: ``"J"``, or ``"hypervolume"`` when its
        problem names several objectives (:func:`drivetune.engine.parameters.measure_of`)."""
        from drivetune.engine.parameters import measure_of

        return measure_of(self.problem.to_dict())

    @property
    def measured(self) -> list[float]:
        """The values of :attr:`measure` of the runs that have one, in index order: their J, or
        their fronts' hypervolumes."""
        if self.measure == "J":
            return self.J
        return [run.hypervolume for run in self.runs if run.hypervolume is not None]

    @property
    def best(self) -> TunedRun:
        """The run of the lowest J."""
        return min(self.runs, key=lambda run: (run.J, run.index))

    @property
    def preferred(self) -> TunedRun | None:
        """The preferred run (MODEL.md §9: smallest feedback gains among the near-best runs)."""
        index = self.summary.get("preferred_run_index")
        return None if index is None else self.run(int(index))

    @property
    def best_gains(self) -> dict[str, float]:
        """The gains of the best run."""
        return dict(self.best.gains)

    @property
    def preferred_gains(self) -> dict[str, float]:
        """The gains of the preferred run (of the best run when no run is preferred)."""
        return dict((self.preferred or self.best).gains)

    @property
    def statistics(self) -> dict[str, float]:
        """Best, median, worst, mean and (sample) standard deviation of J over the runs (of
        their fronts' hypervolumes for a multi-objective study, ``summary["measure"]``)."""
        return {key: float(self.summary[key]) for key in STATISTICS}

    def to_dict(self) -> dict[str, Any]:
        """The JSON ``drivetune tune --json`` prints for the same study (computed here).

        Raises
        ------
        ValueError
            For a result read from a service (:class:`drivetune.Client`): it has no report.
        """
        if self.report is None:
            raise ValueError("to_dict: only a study tuned in this process has a tune report")
        return self.report.to_dict()

    def run(self, index: int) -> TunedRun:
        """The run of ``index`` (from 0, as in :attr:`TunedRun.index`)."""
        for run in self.runs:
            if run.index == index:
                return run
        raise IndexError(f"run: no run of index {index} (0 to {len(self.runs) - 1})")

    def to_pandas(self) -> pandas.DataFrame:
        """Table 1 as a DataFrame: one row per run, its gains, J, evaluations and stability.

        Needs pandas (``pip install pandas``).
        """
        try:
            import pandas
        except ImportError:
            raise ImportError("to_pandas: needs pandas (pip install pandas)") from None
        rows = [
            {"run": run.index + 1, **run.gains, "J": run.J, "nfev": run.nfev, "stable": run.stable}
            for run in self.runs
        ]
        return pandas.DataFrame(rows).set_index("run")

    def plot_convergence(self) -> Figure:
        """Best-so-far J (a multi-objective problem's: hypervolume) of every run against
        objective evaluations (matplotlib)."""
        from drivetune.engine.parameters import measure_of
        from drivetune.reports.plots import convergence_figure

        histories = [(f"run {run.index + 1}", run.history) for run in self.runs]
        return convergence_figure(
            histories,
            f"Convergence: Structure {self.problem.structure}, {self.optimizer}",
            measure=measure_of(self.problem.to_dict()),
        )

    def plot_responses(
        self,
        run: TunedRun | int | None = None,
        *,
        t2_scales: Sequence[float] = (1.0, 2.0, 3.0),
        scenario: Mapping[str, Any] | None = None,
    ) -> Figure:
        """ω1, ω2, me and ms of one run's gains at several load inertias (Figs. 10-13).

        Parameters
        ----------
        run : TunedRun or int, optional
            The run (or its index); default the preferred run.
        t2_scales : sequence of float
            Load inertias as multiples of T2n.
        scenario : mapping, optional
            Changes to the problem's scenario, e.g. ``{"wref": 0.5}``.
        """
        from drivetune.public.simulation import simulate
        from drivetune.reports.plots import response_figure

        chosen = self._chosen(run)
        response = simulate(self.problem, chosen.gains, t2_scales=t2_scales, scenario=scenario)
        wref = float(response.wref.max()) if response.wref.size else 0.0
        return response_figure(
            response,
            f"Structure {self.problem.structure}, {self.optimizer} run {chosen.index + 1}, "
            f"ωr = {wref:g} p.u.",
        )

    def _chosen(self, run: TunedRun | int | None) -> TunedRun:
        if run is None:
            return self.preferred or self.best
        return self.run(run) if isinstance(run, int) else run

    def __repr__(self) -> str:
        stats = self.statistics
        return (
            f"<TuneResult Structure {self.problem.structure}, {self.optimizer}, "
            f"{len(self.runs)} runs x {self.budget} evaluations, seed {self.seed}: "
            f"{self.measure} best {stats['best']:.6g}, median {stats['median']:.6g}>"
        )


def study_request(
    problem: Problem,
    optimizer: Any,
    runs: Any,
    budget: Any,
    seed: Any,
    config: Mapping[str, Any] | None,
) -> dict[str, Any]:
    """The study spec of :func:`tune`'s arguments (and :meth:`drivetune.Client.tune`'s).

    Raises
    ------
    drivetune.jobs.submission.InvalidSubmission
        For a ``config`` that is not a mapping.
    """
    if config is not None and not isinstance(config, Mapping):
        from drivetune.jobs.submission import InvalidSubmission

        kind = type(config).__name__
        raise InvalidSubmission("config", f"must map option names to values, got {kind}")
    return {
        "problem": problem.to_dict(),
        "optimizer": {"name": optimizer, "config": dict(config or {})},
        "budget": {"max_evals": budget},
        "runs": runs,
        "seed": seed,
    }


_ARGUMENTS = (
    ("budget.max_evals", "budget"),
    ("optimizer.name", "optimizer"),
    ("optimizer.config", "config"),
)
"""The spec fields :func:`tune` sets from other arguments, and those arguments' names."""


def _validated(request: dict[str, Any]) -> Submission:
    """The submission of :func:`study_request`'s spec, validated as the CLI's; a refusal names
    the argument (``budget``, not ``budget.max_evals``), in one line."""
    from pydantic import ValidationError

    from drivetune.jobs.settings import get_settings
    from drivetune.jobs.spec import first_field_error, parse_spec
    from drivetune.jobs.submission import InvalidProblem, InvalidSubmission, validate_submission

    try:
        return validate_submission(parse_spec(request), get_settings())
    except InvalidProblem:
        raise  # its field is the problem's: problem.plant.T2n
    except (ValidationError, InvalidSubmission) as exc:
        refusal = first_field_error(exc) if isinstance(exc, ValidationError) else exc
        field = refusal.field
        for spec_field, argument in _ARGUMENTS:
            if field == spec_field or field.startswith(f"{spec_field}."):
                field = argument + field.removeprefix(spec_field)
        raise InvalidSubmission(field, refusal.detail) from None


def tune(
    problem: ProblemLike,
    optimizer: str = "auto",
    runs: int = 12,
    budget: int = 1000,
    seed: int = 0,
    progress: bool = True,
    *,
    config: Mapping[str, Any] | None = None,
) -> TuneResult:
    """Tune a problem: ``runs`` independent seeded optimiser runs, in this process.

    The same arguments give the same numbers as ``drivetune tune --optimizer OPTIMIZER --runs
    RUNS --budget BUDGET --seed SEED`` (and as a study over HTTP with that spec).

    Parameters
    ----------
    problem : Problem, dict or path
        A :class:`Problem`, the dict a study's ``problem`` is over HTTP, or the path of its JSON
        file.
    optimizer : str
        The optimiser: ``auto`` (recommended: CMA-ES, then an L-BFGS-B polish), ``bioa`` (the
        paper's), ``pso``, ``gwo``, ``de``, ``cmaes`` or ``random``.
    runs : int
        Independent runs.
    budget : int
        Objective evaluations per run.
    seed : int
        The study seed; run ``i`` draws from ``SeedSequence(seed).spawn(runs)[i]``.
    progress : bool
        Show a progress bar (tqdm, on stderr).
    config : mapping, optional
        The optimiser's configuration, e.g. ``{"population": 30}``.

    Returns
    -------
    TuneResult

    Raises
    ------
    ValueError
        For a bad problem, optimiser, configuration or budget, naming the field.

    Examples
    --------
    >>> import drivetune
    >>> result = drivetune.tune({"structure": 1}, runs=2, budget=60, progress=False)
    >>> len(result.runs)
    2
    """
    # one function: over half is its docstring (with a doctest); the body is one sequence
    from drivetune.jobs.progress_bar import StudyProgressBar
    from drivetune.jobs.runner import run_study_in_process
    from drivetune.jobs.tune_report import tune_report

    chosen = as_problem(problem)
    submission = _validated(study_request(chosen, optimizer, runs, budget, seed, config))
    spec = submission.spec
    if progress:
        with StudyProgressBar(spec) as bar:
            study = run_study_in_process(spec, progress=bar.update, info=submission.info)
    else:
        study = run_study_in_process(spec, info=submission.info)
    report = tune_report(study.runs, study.summary)
    return TuneResult(
        problem=chosen,
        optimizer=spec.optimizer.name,
        runs=tuple(TunedRun.from_outcome(o) for o in study.runs),
        summary=report.summary.to_dict(),
        budget=spec.budget.max_evals,
        seed=spec.seed,
        report=report,
    )
