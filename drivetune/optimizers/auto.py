"""The recommended tuner: plain CMA-ES with a safeguarded L-BFGS-B polish of its best point.

Chosen by measurement on the design part of the held-out suite (``bench/auto_tuner.py --suite
design``; results and the held-out part in ``bench/results/auto_suite_design.txt`` and
``auto_suite_held_out.txt``, ``docs/auto.md``).
On the drive problem the optimum often sits on the box's walls and J is smooth at the scale of
the targets, so a bounded gradient method finishes in a few dozen gradients what an evolution
strategy needs hundreds of generations for; on staircase (transport delay) or noisy landscapes
it does not, and the evolution strategy must keep the budget. Everything runs in the box
normalised to ``[0, 1]^d`` and every candidate goes through the shared driver, so the budget,
history and callback behave as for every optimiser:

1. **evolution** — IPOP CMA-ES exactly as the registry's ``cmaes`` runs it (the same strategy,
   restarts and draws from ``run.rng``), for ``global_fraction`` of the budget;
2. **polish** — ``scipy.optimize.minimize(method="L-BFGS-B")`` from the best point so far,
   bounds ``[0, 1]^d``; each value-and-gradient request is **one batch** of ``d + 1``
   candidates (the point and a forward difference of ``step`` per coordinate, a backward one
   where the forward step would leave the box), i.e. one iteration of the history. It ends
   when it converges (relative decrease below ``polish_ftol``), when its line search fails, or
   when ``polish_patience`` requests in a row have not lowered its best value (the safeguard);
3. back to the **same** CMA-ES, which goes on where it stopped for ``global_fraction`` of the
   remaining budget at a time, and a new polish whenever it has found a better point — as long
   as the polishes keep pace: once a polish has lowered J by less per evaluation than the
   strategy's stretch before it (``polish_pace``), the rest of the budget is the strategy's.

**Small budgets** (at most ``small_budget_per_dim`` evaluations per decision variable, 100 for
the drive's four gains) start differently, chosen by measurement on the suite's first two parts:
the first ``small_global_fraction`` (50 %) of the budget is Optuna's TPE sampler (its first
``population`` points independent and uniform, scored as one batch, then one point per
iteration), which at 100 evaluations spreads over the box where CMA-ES's first generations can
settle in a poor basin; the polish then starts from the best point, in coordinates scaled by
the spread of the ``small_spread_points`` best points per coordinate (a diagonal
preconditioning: L-BFGS-B's steps are then of the size of the good region, not of the box), and
it scores a line search's trial point alone first, computing the forward differences only when
that point is at least as good as the best so far (a trial beyond a stability cliff then costs
one evaluation, not ``d + 1``; L-BFGS-B gets the last gradient with the rejected value, which
its line search only uses to interpolate back). CMA-ES, started after the TPE phase, takes the
rest of the budget when the polish ends.

**A smoothness check** guards the first polish above the small budgets: after its first
gradient, two more points, ``smoothness_step`` (of the box width) and twice that down the
gradient, are scored in one batch; where their secant slopes do not fit the slope the forward
differences predict (:func:`smoothness_mismatch` above ``smoothness_limit``), or the differences
saw no change at all, J is not smooth at the scale of ``step`` (a quantised measurement such as
an encoder's, a staircase) and no polish runs in this run: the rest of the budget is the
evolution strategy's. Measured at CMA-ES's best points after 30, 90 and 300 evaluations (4
seeds) on the suite's 30 problems (``bench/landscape.py``, ``bench/results/landscape.txt``),
the mismatch was at most 0.18 wherever J is smooth and 0.94-1.02 with a 36,000-pulse encoder.
The small-budget mode runs no check: its polish already scores a trial point alone, so a
staircase costs it one evaluation per rejected trial, and on the encoder problem at 100
evaluations the check cost more than it saved (median gap 0.69 % with it, 0.67 % without).

**Under limits** (the objective returns ``Constrained`` scores) the ranking value jumps at the
feasibility boundary (J inside, ``offset + violation`` beyond it), and an active limit's
optimum lies on it: forward differences straddling it mislead L-BFGS-B, and its line searches
creep along the boundary. So above the small budgets no polish runs again once the strategy's
last generation before it held an infeasible candidate (the strategy straddles a limit), or
once a polish has scored an infeasible point while the best point is feasible (it reached
one); the rest of the budget is the strategy's. There a limit that stays away from the best
point and from the polish changes nothing. At small budgets, an objective that declares its limits
(:class:`~drivetune.optimizers.driver.WithLimits`, as the service's do) runs plain IPOP CMA-ES
with no TPE start and no polish; one that only returns ``Constrained`` scores shows them in its
first batch, after the small-budget mode has started, which then runs as planned. Measured on
the suite's fifth part (``bench/auto_tuner.py --suite fifth``: seven problems with active limits,
12 runs, against plain CMA-ES at the same seeds): with the polish as it was, ``auto``'s median
at 300 evaluations was 1.6-7 times plain CMA-ES's (``s1-shaft-limit`` 2.07 % against 0.50 %) and
at 1000 up to 40 times; with the two rules all 14 cells at 300 and 1000 met their targets, as
with no polish at all under limits, where the rule on the polish alone met 4 and the rule on
the generation alone 10. At 100 evaluations the TPE start and its polish lowered
the median on four of the seven but left far-off and infeasible runs: no cell's targets met,
plain CMA-ES's three.

The polish draws nothing from ``run.rng`` and tells the strategy nothing, so above the small
budgets the evolution strategy's batches inside ``auto`` are plain CMA-ES's, generation for
generation, with the polish's batches in between. A request whose batch the budget truncates
ends the run (the driver already holds the best point).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Literal

import numpy as np

from drivetune.optimizers import cmaes
from drivetune.optimizers.config import MAX_POPULATION, OptimizerConfig, option
from drivetune.optimizers.driver import RunState
from drivetune.optimizers.errors import OptimizerError
from drivetune.optimizers.unwind import call_library, score_or_unwind

if TYPE_CHECKING:
    from collections.abc import Callable

    from cmaes import CMA

__all__ = [
    "Config",
    "search",
    "difference_points",
    "smoothness_mismatch",
    "CITATION",
    "DESCRIPTION",
]

DESCRIPTION = (
    "Recommended for the best gains: plain IPOP CMA-ES with a safeguarded L-BFGS-B polish of "
    "its best point, resumed in turns, all in one budget (at small budgets: Optuna's TPE "
    "sampler first, then a scaled polish)"
)
CITATION = (
    "Hansen, N.; Ostermeier, A. Completely Derandomized Self-Adaptation in Evolution "
    "Strategies. Evol. Comput. 2001, 9(2), 159-195. "
    "Auger, A.; Hansen, N. A Restart CMA Evolution Strategy With Increasing Population Size. "
    "IEEE CEC 2005, 1769-1776. "
    "Byrd, R.H.; Lu, P.; Nocedal, J.; Zhu, C. A Limited Memory Algorithm for Bound Constrained "
    "Optimization. SIAM J. Sci. Comput. 1995, 16(5), 1190-1208. "
    "Bergstra, J.; Bardenet, R.; Bengio, Y.; Kegl, B. Algorithms for Hyper-Parameter "
    "Optimization. NeurIPS 2011, 2546-2554 (TPE; Optuna's sampler)."
)


@dataclasses.dataclass(frozen=True)
class Config(OptimizerConfig):
    """Parameters of the recommended tuner (in the box normalised to ``[0, 1]^d``)."""

    population: int = option(
        8,
        "CMA-ES population λ of the first start (as cmaes' default).",
        minimum=4,
        maximum=MAX_POPULATION,
    )
    sigma0: float = option(
        0.3,
        "CMA-ES initial step size σ0 as a fraction of the box width.",
        exclusive_minimum=0.0,
        maximum=1.0,
    )
    mean_region: float = option(
        0.6,
        "CMA-ES initial mean drawn uniformly in this central fraction of the box.",
        minimum=0.0,
        maximum=1.0,
    )
    global_fraction: float = option(
        0.3,
        "Share of the remaining budget CMA-ES spends before the (next) polish.",
        exclusive_minimum=0.0,
        maximum=1.0,
    )
    population_growth: int = option(
        2,
        "IPOP factor: each restart of CMA-ES (its should_stop()) multiplies the population.",
        minimum=1,
    )
    polish_ftol: float = option(
        1e-10,
        "L-BFGS-B's ftol: the polish has converged when J falls by less than this, relatively.",
        minimum=0.0,
    )
    polish_patience: int = option(
        3,
        "The polish gives up after this many value-and-gradient requests in a row that do not "
        "improve its best value.",
        minimum=1,
    )
    step: float = option(
        1e-6,
        "Forward-difference step of the polish's gradient, as a fraction of the box width.",
        exclusive_minimum=0.0,
        maximum=0.1,
    )
    smoothness_step: float = option(
        1e-4,
        "Step of the first polish's smoothness check down its first gradient, as a fraction of "
        "the box width (0: no check; the small-budget mode runs none).",
        minimum=0.0,
        maximum=0.1,
    )
    smoothness_limit: float = option(
        0.5,
        "The check finds J not smooth, and no polish runs again, when the slope it measures "
        "differs from the forward differences' prediction by more than this (relative).",
        exclusive_minimum=0.0,
    )
    small_budget_per_dim: int = option(
        25,
        "Budgets of at most this many evaluations per decision variable run the small-budget "
        "mode: a TPE phase of small_global_fraction, then a polish scaled by the spread of its "
        "best points that scores line-search trial points alone first (0: never).",
        minimum=0,
    )
    polish_pace: float = option(
        1.0,
        "A polish after the first must lower J per evaluation at least this fraction of the "
        "rate of the evolution strategy's stretch before it, or no polish runs again (0: "
        "always polish again).",
        minimum=0.0,
    )
    small_global_fraction: float = option(
        0.5,
        "Share of the budget the first phase (Optuna's TPE sampler) spends in the small-budget "
        "mode.",
        exclusive_minimum=0.0,
        maximum=1.0,
    )
    small_spread_points: int = option(
        10,
        "In the small-budget mode, the first polish is scaled by the spread of this many of "
        "the TPE phase's best points.",
        minimum=2,
    )

    def check(self) -> None:
        """The smoothness check compares secants over ``smoothness_step`` with forward
        differences over ``step``: their own error, of order ``step`` times the curvature, must
        be small beside it, or a smooth J near a minimum fails the check (on a bowl at its
        minimum the mismatch is 0.0087, 0.087 and 0.87 at ratios of 100, 10 and 1)."""
        if self.smoothness_step and self.step > self.smoothness_step / SMOOTHNESS_RATIO:
            raise OptimizerError(
                "step",
                f"must be at most smoothness_step / {SMOOTHNESS_RATIO:g} = "
                f"{self.smoothness_step / SMOOTHNESS_RATIO!r} while the smoothness check runs "
                f"(smoothness_step=0 turns it off), got {self.step!r}",
            )


SMOOTHNESS_RATIO = 10.0
"""``smoothness_step`` is at least this many times the forward differences' ``step``."""


class _Evolution:
    """Plain IPOP CMA-ES, advanced in stretches: the trajectory of :mod:`cmaes`'s ``search``.

    The strategy, its restarts (a fresh mean and ``population_growth`` times the population
    when the library's ``should_stop()`` fires) and the draws from ``run.rng`` are those of the
    registry's ``cmaes`` at the same configuration, so the evaluations the evolution strategy
    spends inside ``auto`` follow plain CMA-ES's, generation for generation.
    """

    def __init__(self, run: RunState, config: Config) -> None:
        self.run = run
        self.config = config
        self.population = config.population
        self.strategy = self._new_strategy()
        self.spread = np.ones(run.dim)
        """Standard deviation per coordinate of the last generation (normalised box)."""
        self.at_limits = False
        """Whether the last generation held an infeasible candidate (under limits)."""

    def _new_strategy(self) -> CMA:
        config = self.config
        return cmaes.new_strategy(
            self.run,
            population=self.population,
            sigma0=config.sigma0,
            mean_region=config.mean_region,
        )

    def advance(self, until: int) -> bool:
        """Generations while the next one fits in ``until`` evaluations (at least one).

        Returns False when the run is over (budget spent or the callback stopped it).
        """
        run = self.run
        while True:
            strategy = self.strategy
            unit = np.array([strategy.ask() for _ in range(strategy.population_size)])
            scores = run.evaluate(cmaes.to_box(run, unit))
            self.spread = unit.std(axis=0)
            self.at_limits = bool((scores[np.isfinite(scores)] >= run.feasible_below).any())
            if not run.end_iteration():
                return False
            strategy.tell([(u, float(f)) for u, f in zip(unit, scores, strict=True)])
            if strategy.should_stop():
                growth = self.config.population_growth
                self.population = min(self.population * growth, MAX_POPULATION)
                self.strategy = self._new_strategy()
            if run.nfev + self.strategy.population_size > until:
                return True


@dataclasses.dataclass(frozen=True)
class _Polish:
    """How one polish runs: its coordinates' scale, whether it scores trial points alone,
    whether it checks that J is smooth (the run's first polish) and whether it ends, with no
    polish again, at its first infeasible point while the best point is feasible (above the
    small budgets)."""

    scale: np.ndarray
    lazy: bool
    check: bool
    ends_at_limits: bool


class _Stalled(Exception):  # not an error: the polish gives the budget back
    """Raised from inside L-BFGS-B when its last requests have not improved its best point."""


class _NotSmooth(Exception):  # not an error: no polish runs again
    """Raised from inside L-BFGS-B when the smoothness check finds J not smooth at its step."""


def _scored(run: RunState, plan: _Polish, points: np.ndarray) -> np.ndarray:
    """The polish's batch scored; :class:`_NotSmooth` where ``plan`` ends it at a limit."""
    values = score_or_unwind(run, cmaes.to_box(run, points))
    if plan.ends_at_limits and run.best_f < run.feasible_below:
        if (values >= run.feasible_below).any():
            raise _NotSmooth
    return values


Outcome = Literal["over", "ended", "not smooth"]
"""How a polish ended: the run is over, it gave the budget back, or J is not smooth."""


def difference_points(u: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The polish's forward-difference stencil at the normalised point ``u``.

    Returns the ``(d + 1, d)`` points — ``u``, then ``u`` moved by ``h`` along each coordinate,
    backward (``-h``) where the forward step would leave the box — and the ``(d,)`` steps.
    """
    d = u.size
    steps = np.where(u + h <= 1.0, h, -h)
    points = np.repeat(u[None, :], d + 1, axis=0)
    points[1:][np.arange(d), np.arange(d)] += steps
    return points, steps


def smoothness_mismatch(
    score: Callable[[np.ndarray], np.ndarray],
    u: np.ndarray,
    value: float,
    gradient: np.ndarray,
    step: float,
) -> float:
    """How far the slopes down ``gradient`` are from the forward differences' prediction.

    ``score`` maps normalised points ``(n, d)`` to J, ``u`` is the normalised point, ``value``
    its J and ``gradient`` the forward differences' (normalised coordinates). Scores one batch
    of two points, ``t`` = ``step`` and twice that down the gradient (coordinates at a wall it
    points out of held), and returns ``|s(2t) − 2 s(t) + g| / max(|g|, |s(t)|, |s(2t)|)`` for
    the secant slopes ``s`` and the predicted slope ``g``: where J is smooth the numerator is of
    third order in ``t`` (the curvature cancels), so it is small near a minimum too, where the
    slope is small and the curvature is not. Infinite when the differences saw no change at all
    (a plateau or a staircase); 0 when the gradient points out of the box at a corner (nothing
    to check, no evaluation).
    """
    if not gradient.any():
        return np.inf
    reach = 2.0 * step
    direction = -gradient
    held = ((u >= 1.0 - reach) & (direction > 0.0)) | ((u <= reach) & (direction < 0.0))
    direction[held] = 0.0
    norm = float(np.linalg.norm(direction))
    if norm == 0.0:
        return 0.0
    direction /= norm
    moves = np.array([step, reach])
    secant = (score(u + moves[:, None] * direction) - value) / moves
    predicted = float(gradient @ direction)
    mismatch = abs(secant[1] - 2.0 * secant[0] + predicted)
    return float(mismatch / max(abs(predicted), *np.abs(secant)))


def _smooth_along(
    run: RunState,
    config: Config,
    plan: _Polish,
    u: np.ndarray,
    value: float,
    gradient: np.ndarray,
) -> bool:
    """The smoothness check of the first polish (:func:`smoothness_mismatch`, one batch)."""

    def score(points: np.ndarray) -> np.ndarray:
        return _scored(run, plan, points)

    mismatch = smoothness_mismatch(score, u, value, gradient, config.smoothness_step)
    return mismatch <= config.smoothness_limit


def _polish(run: RunState, config: Config, plan: _Polish) -> Outcome:
    """L-BFGS-B from the best point so far, ended as :data:`Outcome` says.

    L-BFGS-B works in ``v``, the normalised point being ``u = plan.scale * v`` (with a scale
    of ones, exactly the normalised box: the polish of larger budgets is unscaled). The
    polish ends, giving the rest of the budget back to the evolution strategy, when it has
    converged, when its line search fails, or when its last ``polish_patience`` requests have
    not lowered its best value (a line search circling on a noisy or staircase landscape,
    where forward differences mislead it). With ``plan.check``, its first request is followed by
    the smoothness check (:func:`_smooth_along`).
    """
    from scipy.optimize import minimize as scipy_minimize  # here: the API starts without it

    scale = plan.scale
    origin = (run.best_x - run.lower) / run.width / scale
    d = run.dim
    h = config.step
    patience = config.polish_patience
    bests = [run.best_f]
    gradient = np.zeros(d)

    def record(best: float) -> None:
        bests.append(min(bests[-1], best))
        if len(bests) > patience and bests[-1 - patience] <= bests[-1]:
            raise _Stalled

    def value_and_gradient(v: np.ndarray) -> tuple[float, np.ndarray]:
        nonlocal gradient
        u = np.clip(scale * v, 0.0, 1.0)
        points, steps = difference_points(u, h)
        if plan.lazy and len(bests) > 1:  # the first request is the start, not a trial
            value = _scored(run, plan, points[:1])
            if value[0] > bests[-1]:  # a rejected trial: its gradient would not be used
                record(float(value[0]))
                return float(value[0]), gradient
            f = np.concatenate([value, _scored(run, plan, points[1:])])
        else:
            f = _scored(run, plan, points)
        differences = f[1:] - f[0]
        if plan.check and len(bests) == 1:  # the first request
            if not _smooth_along(run, config, plan, u, float(f[0]), differences / steps):
                raise _NotSmooth
        record(float(f.min()))
        gradient = scale * differences / steps
        return float(f[0]), gradient

    try:
        finished, _ = call_library(
            scipy_minimize,
            value_and_gradient,
            origin,
            jac=True,
            method="L-BFGS-B",
            bounds=list(zip(np.zeros(d), 1.0 / scale, strict=True)),
            options={"maxiter": 10**6, "maxfun": 10**6, "ftol": config.polish_ftol, "gtol": 0.0},
        )
    except _Stalled:
        return "ended"
    except _NotSmooth:
        return "not smooth"
    return "ended" if finished else "over"


_SMALLEST_SCALE = 1e-12
"""Floor of the small-budget polish's scale per coordinate (a collapsed coordinate)."""


def _tpe_start(run: RunState, config: Config, evaluations: int) -> np.ndarray | None:
    """The small-budget mode's first phase: Optuna's TPE sampler over the normalised box.

    The sampler (seeded from ``run.rng``) starts with ``population`` independent uniform
    points, asked together and scored as the run's first batch (its ``n_startup_trials``), and
    then asks one point per iteration, ``evaluations`` in all (at least the first batch).
    Returns the standard deviation per coordinate of the ``small_spread_points`` best of them
    (the first polish's scale), or None when the run is over.
    """
    import optuna  # here: only the small-budget mode needs it

    optuna.logging.set_verbosity(optuna.logging.WARNING)  # no line per trial in the service log
    sampler = optuna.samplers.TPESampler(
        n_startup_trials=config.population, seed=run.library_seed()
    )
    study = optuna.create_study(sampler=sampler)
    evaluations = min(max(evaluations, config.population), run.remaining)
    points = np.empty((evaluations, run.dim))
    values = np.empty(evaluations)
    done = 0
    while done < evaluations:
        size = config.population if done == 0 else 1
        trials = [study.ask() for _ in range(size)]
        for i, trial in enumerate(trials, start=done):
            points[i] = [trial.suggest_float(f"u{j}", 0.0, 1.0) for j in range(run.dim)]
        values[done : done + size] = run.evaluate(cmaes.to_box(run, points[done : done + size]))
        if not run.end_iteration():
            return None
        for i, trial in enumerate(trials, start=done):
            study.tell(trial, float(values[i]))
        done += size
    best = points[np.argsort(values, kind="stable")[: config.small_spread_points]]
    return np.asarray(best.std(axis=0))


def search(run: RunState, config: Config) -> None:
    """CMA-ES, then L-BFGS-B from its best point; back to the same CMA-ES when it converges.

    The polish runs again after every stretch of the evolution strategy that found a better
    point, as long as it keeps pace: once a polish has lowered J by less per evaluation than
    ``polish_pace`` times the stretch before it did (a rugged or staircase landscape, where
    forward differences mislead L-BFGS-B), the rest of the budget is the strategy's; so it is
    when the first polish's smoothness check finds J not smooth at the polish's step, and
    under limits as the module docstring says (no polish once the strategy straddles a limit
    or a polish reaches one; none at small budgets with declared limits).
    """
    small_budget = run.budget.max_evals <= config.small_budget_per_dim * run.dim
    small = small_budget and not run.constrained  # declared limits: plain CMA-ES
    if small:
        spread = _tpe_start(run, config, int(config.small_global_fraction * run.remaining))
        if spread is None:
            return
        evolution = _Evolution(run, config)
        evolution.spread = spread
    else:
        evolution = _Evolution(run, config)
        if not evolution.advance(run.nfev + int(config.global_fraction * run.remaining)):
            return
    polished = np.inf
    stretch_rate: float | None = None  # J lowered per evaluation by the last stretch
    polish_again = True
    check = config.smoothness_step > 0.0 and not small
    while True:
        if run.constrained and not small and (small_budget or evolution.at_limits):
            polish_again = False  # limits (module docstring)
        if polish_again and run.best_f < polished and run.remaining >= run.dim + 1:
            plan = _Polish(np.ones(run.dim), lazy=False, check=check, ends_at_limits=True)
            if small:
                scale = np.maximum(evolution.spread, _SMALLEST_SCALE)
                plan = _Polish(scale, lazy=True, check=check, ends_at_limits=False)
            started, before = run.nfev, run.best_f
            outcome = _polish(run, config, plan)
            if outcome == "over":
                return
            check = False
            polish_again = outcome != "not smooth"
            polished = run.best_f
            if polish_again and stretch_rate is not None:
                rate = (before - polished) / max(run.nfev - started, 1)
                polish_again = rate >= config.polish_pace * stretch_rate
        stretch = max(int(config.global_fraction * run.remaining), 1)
        started, before = run.nfev, run.best_f
        if not evolution.advance(run.nfev + stretch):
            return
        stretch_rate = (before - run.best_f) / max(run.nfev - started, 1)
