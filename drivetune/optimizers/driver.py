"""The loop machinery every optimiser shares.

An algorithm is a *search* function ``search(run, config) -> None`` that only holds its update
equations. It draws every random number from ``run.rng``, sends whole populations through
:meth:`RunState.evaluate` and closes every iteration with :meth:`RunState.end_iteration`, which
tells it whether to go on. The :class:`RunState` (named apart from the stored
``drivetune.jobs.models.Run`` row) does everything else
(:meth:`drivetune.optimizers.RegisteredOptimizer.run` creates one per run):

- budget accounting in objective evaluations: ``nfev`` never exceeds ``budget.max_evals``; the
  last population is truncated to the remaining budget (rows beyond it score ``+inf`` and are
  never sent to the objective);
- validation of the bounds, the generator, the budget and the objective's output (shape ``(n,)``,
  finite: anything else raises :class:`OptimizerError` naming ``objective``);
- best-so-far tracking, the history and the per-iteration callback that can stop the run;
- limits: an objective may return :class:`Constrained` scores (``f`` and a total normalised
  violation per candidate), and the driver ranks them feasibility-first by Deb's rules — any
  feasible candidate beats any infeasible one, feasible ones by ``f``, infeasible ones by their
  violation — by handing the algorithm the ranking value ``f`` (feasible) or
  ``offset + violation`` (infeasible), with ``offset`` above every feasible ``f``. So every
  algorithm handles limits with no code of its own; the result reports the best candidate's own
  ``f``, its violation, and "no feasible gains found" when none was feasible. An objective
  wrapped in :class:`WithLimits` declares its limits before its first batch
  (:attr:`RunState.constrained` is then True from the start), for an algorithm that plans its
  phases on them (``auto``);
- assembly of the :class:`OptimizationResult`;
- several objectives: an objective may return :class:`MultiObjective` scores (``(n, m)``
  values, a violation per candidate and the hypervolume's reference point); a multi-objective
  search (:mod:`.nsga2`) sends its populations through :meth:`RunState.evaluate_vectors`, the
  driver keeps the non-dominated set of every feasible candidate (:mod:`.front`), and the
  history's value is the negated hypervolume of that set (non-increasing, like every history);
  the result carries the set, its hypervolume and the recommended point as ``x``.

Iterations are numbered from 0: iteration 0 is the evaluation of the initial population (or, for
random search, the first batch), so ``history[0]`` is the best initial value and ``nit`` is the
number of update iterations after it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np

from drivetune.optimizers.config import OptimizerConfig
from drivetune.optimizers.errors import OptimizerError
from drivetune.optimizers.front import FrontArchive, hypervolume, recommended_index

__all__ = [
    "Budget",
    "Constrained",
    "WithLimits",
    "MultiObjective",
    "Progress",
    "OptimizationResult",
    "Objective",
    "Callback",
    "BoundsLike",
    "Search",
    "RunState",
    "linear_schedule",
    "parse_bounds",
]


@dataclasses.dataclass(frozen=True)
class Constrained:
    """An objective's scores of a batch under limits.

    Attributes
    ----------
    f : numpy.ndarray
        ``(n,)`` objective values, finite, each below ``offset``.
    violation : numpy.ndarray
        ``(n,)`` total normalised violation, finite and ``>= 0``; 0 means feasible.
    offset : float
        A value every ``f`` lies below: infeasible candidates rank as ``offset + violation``.
    """

    f: np.ndarray
    violation: np.ndarray
    offset: float

    def ranking(self) -> np.ndarray:
        """The values the optimisers minimise: ``f`` where feasible, else ``offset + violation``."""
        return np.where(self.violation == 0.0, self.f, self.offset + self.violation)


@dataclasses.dataclass(frozen=True)
class MultiObjective:
    """An objective's scores of a batch in several objectives, every one minimised.

    Attributes
    ----------
    F : numpy.ndarray
        ``(n, m)`` objective values, finite, ``m >= 2``.
    violation : numpy.ndarray
        ``(n,)`` total normalised violation of the limits, finite and ``>= 0`` (0: feasible).
    reference : numpy.ndarray
        ``(m,)`` the hypervolume's reference point.
    """

    F: np.ndarray
    violation: np.ndarray
    reference: np.ndarray


Objective = Callable[[np.ndarray], "np.ndarray | Constrained | MultiObjective"]
"""``objective(X: (n, d) float64) -> (n,) float64`` (or :class:`Constrained`), minimised."""


class WithLimits:
    """An objective that returns :class:`Constrained` scores, declared as such: the run knows
    of its limits before its first batch (:attr:`RunState.constrained`)."""

    def __init__(self, objective: Objective) -> None:
        self.objective = objective

    def __call__(self, X: np.ndarray) -> np.ndarray | Constrained | MultiObjective:
        return self.objective(X)


def _candidates(X: np.ndarray) -> np.ndarray:
    """A copy of a batch the objective may keep; a candidate that is not a finite number (an
    optimiser's arithmetic overflowed) raises naming the candidates."""
    batch = np.array(X, dtype=np.float64, order="C")
    if not np.isfinite(batch).all():
        raise OptimizerError(
            "candidates",
            "the optimiser proposed a candidate that is not a finite number (its configuration "
            "may drive its steps beyond the float range)",
        )
    return batch


BoundsLike = Sequence[tuple[float, float]] | np.ndarray
"""A sequence of ``(lo, hi)`` pairs or an array of shape ``(d, 2)``."""


@dataclasses.dataclass(frozen=True)
class Budget:
    """The evaluation budget of one run.

    Attributes
    ----------
    max_evals : int
        Objective evaluations (candidates scored) the run may spend; never exceeded. Compare
        optimisers at equal ``max_evals``.
    """

    max_evals: int

    def __post_init__(self) -> None:
        value = self.max_evals
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise OptimizerError("max_evals", f"expected an integer, got {value!r}")
        if value < 1:
            raise OptimizerError("max_evals", f"must be >= 1, got {value}")
        object.__setattr__(self, "max_evals", int(value))


@dataclasses.dataclass(frozen=True)
class Progress:
    """What the callback sees after every iteration.

    Attributes
    ----------
    iteration : int
        The iteration just finished (0: the initial population).
    nfev : int
        Objective evaluations spent so far.
    best_x : numpy.ndarray
        Best candidate found so far (a copy).
    best_f : float
        Its objective value.
    """

    iteration: int
    nfev: int
    best_x: np.ndarray
    best_f: float


@dataclasses.dataclass(frozen=True)
class OptimizationResult:
    """The outcome of one run.

    Attributes
    ----------
    x : numpy.ndarray
        Best candidate found, inside the bounds.
    fun : float
        ``objective(x)``.
    nfev : int
        Objective evaluations spent (``<= budget.max_evals``).
    nit : int
        Update iterations after the initial population.
    message : str
        Why the run ended ("no feasible gains found ..." first when the objective returned
        :class:`Constrained` scores and no candidate was feasible).
    history : list of (int, int, float)
        ``(iteration, nfev so far, best-so-far f)``, one entry per iteration, from iteration 0
        (under limits, the ranking value: ``offset + violation`` while nothing is feasible).
    seed : int or None
        The integer the generator was seeded with, when it was created directly from one
        (``numpy.random.default_rng(seed)``); ``None`` for spawned or entropy-seeded generators.
    config : dict
        The validated configuration, as a plain dict.
    violation : float
        The best candidate's total normalised violation (0 without limits).
    feasible : bool
        Whether it is feasible (always without limits).
    front_x, front_f : numpy.ndarray or None
        Several objectives: the non-dominated feasible set of every candidate scored, ``(p, d)``
        and ``(p, m)`` (minimised sense); ``x`` is its recommended point
        (:func:`.front.recommended_index`) and ``fun`` that point's first objective. While
        nothing was feasible: the least-violating candidate. None for one objective.
    hypervolume : float or None
        Several objectives: the hypervolume of the front against the objective's reference.
    """

    x: np.ndarray
    fun: float
    nfev: int
    nit: int
    message: str
    history: list[tuple[int, int, float]]
    seed: int | None
    config: dict[str, Any]
    violation: float = 0.0
    feasible: bool = True
    front_x: np.ndarray | None = None
    front_f: np.ndarray | None = None
    hypervolume: float | None = None


Callback = Callable[[Progress], "bool | None"]
"""``callback(progress) -> bool | None``, once per iteration; ``True`` stops the run."""


def parse_bounds(bounds: BoundsLike) -> tuple[np.ndarray, np.ndarray]:
    """Validate a box and return its lower and upper corners.

    Parameters
    ----------
    bounds
        ``(lo, hi)`` per dimension, as a sequence of pairs or an array of shape ``(d, 2)``.

    Returns
    -------
    lower, upper : numpy.ndarray
        Float64 arrays of shape ``(d,)``.

    Raises
    ------
    OptimizerError
        Naming ``bounds`` when the box is empty, not ``(d, 2)``, not finite or has ``lo >= hi``.
    """
    try:
        box = np.array(bounds, dtype=np.float64)
    except (TypeError, ValueError):
        raise OptimizerError("bounds", "expected a sequence of (lo, hi) pairs") from None
    if box.ndim != 2 or box.shape[1] != 2 or box.shape[0] == 0:
        raise OptimizerError("bounds", f"expected shape (d, 2) with d >= 1, got {box.shape}")
    if not np.all(np.isfinite(box)):
        raise OptimizerError("bounds", "every bound must be finite")
    bad = np.flatnonzero(box[:, 0] >= box[:, 1])
    if bad.size:
        raise OptimizerError("bounds", f"need lo < hi, violated in dimension(s) {bad.tolist()}")
    return box[:, 0].copy(), box[:, 1].copy()


def linear_schedule(start: float, end: float, iteration: int, iterations: int) -> float:
    """A parameter moving linearly from ``start`` (iteration 1) to ``end`` (``iterations``).

    Used for PSO's inertia weight and GWO's ``a``; ``iterations`` is the number of update
    iterations the budget allows (:meth:`RunState.planned_iterations`).
    """
    if iterations <= 1:
        return start
    fraction = min(max((iteration - 1) / (iterations - 1), 0.0), 1.0)
    return start + (end - start) * fraction


def _seed_of(rng: np.random.Generator) -> int | None:
    seed_seq = getattr(rng.bit_generator, "seed_seq", None)
    if isinstance(seed_seq, np.random.SeedSequence) and not seed_seq.spawn_key:
        if isinstance(seed_seq.entropy, int):
            return seed_seq.entropy
    return None


_LIBRARY_SEED_LIMIT = 2**32
"""``numpy.random.RandomState`` takes integer seeds in ``[0, 2**32)``."""


class RunState:
    """State of one optimisation run: budget, evaluations, best so far, history, callback.

    Parameters
    ----------
    objective
        Batch objective ``(n, d) -> (n,)``, minimised.
    bounds
        The box, see :func:`parse_bounds`.
    budget
        Evaluation budget.
    rng
        The only source of randomness of the run.
    config
        The validated configuration (recorded in the result; its ``initial_evaluations`` is the
        smallest admissible budget).
    callback
        Called once per iteration with a :class:`Progress`; returning ``True`` stops the run.

    Raises
    ------
    OptimizerError
        For bad bounds, a budget that is not a :class:`Budget` or is smaller than one
        population, or an ``rng`` that is not a ``numpy.random.Generator``.
    """

    def __init__(
        self,
        objective: Objective,
        bounds: BoundsLike,
        *,
        budget: Budget,
        rng: np.random.Generator,
        config: OptimizerConfig,
        callback: Callback | None = None,
    ) -> None:
        if not isinstance(budget, Budget):
            raise OptimizerError("budget", f"expected a Budget, got {type(budget).__name__}")
        if not isinstance(rng, np.random.Generator):
            raise OptimizerError(
                "rng", f"expected a numpy.random.Generator, got {type(rng).__name__}"
            )
        if not callable(objective):
            raise OptimizerError("objective", "must be callable")
        self.lower, self.upper = parse_bounds(bounds)
        config.check_budget(budget.max_evals)
        self.rng = rng
        self.budget = budget
        self.config = config
        self._objective = objective
        self._callback = callback
        self.nfev = 0
        self.iteration = 0
        self.best_x = np.full(self.dim, np.nan)
        self.best_f = np.inf  # the ranking value (f itself without limits)
        self._best_objective = np.inf
        self._best_violation = 0.0
        self._constrained = False
        self.feasible_below = np.inf
        """Ranking values below this are feasible: the objective's offset under limits (an
        infeasible candidate ranks as ``offset + violation``), infinite without limits."""
        self.history: list[tuple[int, int, float]] = []
        self._stop_message: str | None = None
        self._front: FrontArchive | None = None
        self._reference: np.ndarray | None = None

    @property
    def constrained(self) -> bool:
        """Whether the objective has limits: declared (:class:`WithLimits`) or seen (it has
        returned :class:`Constrained` scores)."""
        return self._constrained or isinstance(self._objective, WithLimits)

    @property
    def dim(self) -> int:
        """Number of decision variables ``d``."""
        return self.lower.size

    @property
    def width(self) -> np.ndarray:
        """Box width per dimension, ``upper - lower``."""
        width: np.ndarray = self.upper - self.lower
        return width

    @property
    def remaining(self) -> int:
        """Evaluations still allowed."""
        return self.budget.max_evals - self.nfev

    def planned_iterations(self, per_iteration: int) -> int:
        """Update iterations the budget allows after the initial population.

        The last one may be truncated; schedules (PSO's inertia, GWO's ``a``) run over this.
        """
        after_init = self.budget.max_evals - self.config.initial_evaluations
        return max(-(-after_init // per_iteration), 1)

    def library_seed(self) -> int:
        """A seed for a library's own generator (``cmaes``, pymoo, Optuna), drawn from ``rng``.

        In ``[0, 2**32)``, the seeds ``numpy.random.RandomState`` (which those libraries use)
        takes.
        """
        return int(self.rng.integers(_LIBRARY_SEED_LIMIT))

    def uniform(self, n: int) -> np.ndarray:
        """``n`` points drawn uniformly in the box from ``rng``, shape ``(n, d)``."""
        return self.clip(self.lower + self.rng.random((n, self.dim)) * self.width)

    def clip(self, X: np.ndarray) -> np.ndarray:
        """``X`` clipped to the box (a new array)."""
        clipped: np.ndarray = np.clip(X, self.lower, self.upper)
        return clipped

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        """Score a population through the objective, within the budget.

        Parameters
        ----------
        X
            Candidates, shape ``(n, d)``, inside the box.

        Returns
        -------
        numpy.ndarray
            Shape ``(n,)``. Rows beyond the remaining budget are not evaluated and score
            ``+inf``; when no budget remains the objective is not called at all.

        Under limits (the objective returns :class:`Constrained`) the values are the
        feasibility-first ranking values (module docstring).

        Raises
        ------
        OptimizerError
            Naming ``objective`` when it returns the wrong shape or a non-finite value.
        """
        n = X.shape[0]
        f = np.full(n, np.inf)
        k = min(n, self.remaining)
        if k == 0:
            return f
        batch = _candidates(X[:k])
        raw = self._objective(batch)
        if isinstance(raw, Constrained):
            self._constrained = True
            self.feasible_below = float(raw.offset)
            objective = _checked_scores(raw.f, k, X, "objective")
            violation = _checked_scores(raw.violation, k, X, "objective.violation")
            if np.any(violation < 0.0) or np.any(objective >= raw.offset):
                raise OptimizerError(
                    "objective",
                    f"a violation below 0 or a value not below the offset {raw.offset!r}",
                )
            out = Constrained(objective, violation, raw.offset).ranking()
        else:
            out = _checked_scores(raw, k, X, "objective")
            objective, violation = out, np.zeros(k)
        self.nfev += k
        f[:k] = out
        i = int(np.argmin(out))
        if out[i] < self.best_f:
            self.best_f = float(out[i])
            self.best_x = X[i].copy()
            self._best_objective = float(objective[i])
            self._best_violation = float(violation[i])
        return f

    def evaluate_vectors(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Score a population through a multi-objective objective, within the budget.

        Parameters
        ----------
        X
            Candidates, shape ``(n, d)``, inside the box.

        Returns
        -------
        F, violation : numpy.ndarray
            ``(k, m)`` and ``(k,)`` for the first ``k = min(n, remaining)`` rows (the rest are
            not evaluated; ``k = 0`` without calling the objective, ``m`` then 0).

        Raises
        ------
        OptimizerError
            Naming ``objective`` when it does not return :class:`MultiObjective` scores of the
            right shapes, or returns non-finite values or a negative violation.
        """
        k = min(X.shape[0], self.remaining)
        if k == 0:
            return np.zeros((0, 0)), np.zeros(0)
        batch = _candidates(X[:k])
        raw = self._objective(batch)
        if not isinstance(raw, MultiObjective):
            raise OptimizerError(
                "objective",
                "this optimiser needs several objectives (MultiObjective scores); "
                f"got {type(raw).__name__}",
            )
        F = np.asarray(raw.F, dtype=np.float64)
        if F.ndim != 2 or F.shape[0] != k or F.shape[1] < 2:
            raise OptimizerError("objective", f"expected shape ({k}, m >= 2), got {F.shape}")
        for column in range(F.shape[1]):
            _checked_scores(F[:, column], k, X, f"objective[{column}]")
        violation = _checked_scores(raw.violation, k, X, "objective.violation")
        reference = np.asarray(raw.reference, dtype=np.float64)
        if reference.shape != (F.shape[1],) or not np.all(np.isfinite(reference)):
            raise OptimizerError(
                "objective.reference", f"expected {F.shape[1]} finite values, got {reference!r}"
            )
        if np.any(violation < 0.0):
            raise OptimizerError("objective.violation", "a violation below 0")
        if self._front is None:
            self._front = FrontArchive(self.dim)
        self._reference = reference
        self.nfev += k
        self._front.add(batch, F, violation)
        front = self._front
        self.best_f = -hypervolume(front.F, reference) if front.feasible else 0.0
        i = recommended_index(front.F)
        self.best_x = front.X[i].copy()
        self._best_objective = float(front.F[i, 0])
        self._best_violation = front.violation
        self._constrained = True
        return F, violation

    def end_iteration(self) -> bool:
        """Close the current iteration: record history, call the callback.

        Returns
        -------
        bool
            ``True`` when the search should run another iteration; ``False`` when the budget
            is spent or the callback asked to stop.
        """
        self.history.append((self.iteration, self.nfev, self.best_f))
        if self._callback is not None:
            progress = Progress(self.iteration, self.nfev, self.best_x.copy(), self.best_f)
            if self._callback(progress) is True:
                self._stop_message = f"stopped by the callback after iteration {self.iteration}"
        self.iteration += 1
        return self._stop_message is None and self.remaining > 0

    def stop(self, message: str) -> None:
        """Record that the search ended for its own reason (e.g. convergence)."""
        self._stop_message = message

    def result(self) -> OptimizationResult:
        """The :class:`OptimizationResult` of the run so far."""
        if self._stop_message is not None:
            message = self._stop_message
        elif self.remaining == 0:
            message = f"evaluation budget of {self.budget.max_evals} exhausted"
        else:
            message = "search ended before the budget was spent"
        feasible = self._best_violation == 0.0
        if not feasible:
            message = (
                f"no feasible gains found (least total normalised violation "
                f"{self._best_violation:.6g}); {message}"
            )
        return OptimizationResult(
            x=self.best_x.copy(),
            fun=self._best_objective if self._constrained else self.best_f,
            violation=self._best_violation,
            feasible=feasible,
            nfev=self.nfev,
            nit=max(self.iteration - 1, 0),
            message=message,
            history=list(self.history),
            seed=_seed_of(self.rng),
            config=dataclasses.asdict(self.config),
            front_x=None if self._front is None else self._front.X.copy(),
            front_f=None if self._front is None else self._front.F.copy(),
            hypervolume=None if self._front is None else 0.0 - self.best_f,
        )


def _checked_scores(raw: Any, k: int, X: np.ndarray, name: str) -> np.ndarray:
    """``raw`` as a finite ``(k,)`` float array, or :class:`OptimizerError` naming ``name``."""
    try:
        out = np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise OptimizerError(name, f"output is not a float array: {exc}") from exc
    if out.shape != (k,):
        raise OptimizerError(
            f"{name}", f"expected shape ({k},) for a batch of {k} candidates, got {out.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(out))
    if bad.size:
        raise OptimizerError(
            f"{name}",
            f"returned non-finite values {out[bad[:3]].tolist()} for "
            f"{bad.size} of {k} candidates (first at {X[bad[0]].tolist()})",
        )
    return out


class Search(Protocol):
    """An algorithm's update loop: draws from ``run.rng``, evaluates through ``run``."""

    def __call__(self, run: RunState, config: Any, /) -> None: ...
