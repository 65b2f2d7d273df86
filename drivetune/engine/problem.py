"""A tuning problem: structure, plant, observer, scenario, inertia pair, weights, search box.

:meth:`Problem.batch_objective` is eq. (23) for a whole population in one compiled call — the
hot path of every study. A problem serialises to a canonical dict whose hash identifies it, so
studies of the same problem can be ranked together.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any, Literal

import numpy as np

from drivetune.engine import kernels
from drivetune.engine.errors import EngineError
from drivetune.engine.limits import Limits, LimitValues, lane_min_damping, limit_values
from drivetune.engine.linear import MAX_LOOP_STATES
from drivetune.engine.objectives import check_objectives, check_reference_point
from drivetune.engine.parameters import (
    DEFAULT_BOUNDS,
    GAIN_LIMITS,
    GAIN_NAMES,
    ObjectiveWeights,
    Observer,
    Plant,
    Scenario,
    check_finite,
    check_structure,
)
from drivetune.engine.scenario_set import MAX_SET_SAMPLES, ScenarioSet
from drivetune.engine.simulation import (
    BatchOutput,
    Lanes,
    LoopOptions,
    Response,
    bench_effects,
    check_scales,
    controller_coefficients,
    gain_matrix,
    lane_matrices,
    linear_stability,
    loop_matrices,
    run_batch,
    simulate,
)
from drivetune.engine.stability import loop_states

ErrorKind = Literal["abs", "squared"]

_FIELDS = (
    "structure",
    "plant",
    "observer",
    "scenario",
    "inertia",
    "weights",
    "bounds",
    "delay",
    "ideal_feedback",
    "error",
    "penalty",
    "divergence_limit",
    "tail_fraction",
    "scenarios",
    "limits",
    "objectives",
    "reference_point",
)
#: The plant fields a scenario set may vary, by axis name.
_PLANT_AXES = {"plant.Tc": "Tc", "plant.Dc": "Dc", "plant.b1": "b1", "plant.b2": "b2",
               "plant.c1": "c1", "plant.c2": "c2"}  # fmt: skip


@dataclass(frozen=True)
class Scores:
    """Scores of a batch: ``J`` (n,), always finite, and ``stable`` (n,) flags; with limits,
    each limit's worst value over the scenarios, its margin and the total violation."""

    J: np.ndarray
    stable: np.ndarray
    limits: LimitValues | None = None


@dataclass(frozen=True)
class Problem:
    """The objective of eq. (23) and the box it is minimised over.

    Parameters
    ----------
    structure : int
        Control structure 1, 2 or 3.
    inertia : (float, float)
        The nominal and the robust load inertia as multiples of ``T2n`` (paper: u1 = 1,
        u3 = 3.6).
    bounds : tuple of (name, lo, hi)
        Search box in gain order; default from MODEL.md section 7.
    error : "abs" or "squared"
        Absolute errors as in eq. (23) [choice], or their squares.
    penalty : float
        Score of a flagged candidate: ``penalty + min(J, penalty)``, or ``2·penalty`` if the raw
        score is not finite — large, finite, and still ordered for the optimiser.
    divergence_limit : float
        A run whose ``|w1| + |w2|`` ever exceeds this (p.u.) has diverged.
    tail_fraction : float
        A run whose torque still touches the limit in this final fraction of the horizon is
        flagged unstable (a limit cycle held by saturation).
    scenarios : ScenarioSet, optional
        Score over a set of plants instead of eq. (23)'s pair (:mod:`.scenario_set`); with
        ``"aggregate": "paper"`` the set's inertia pair replaces ``inertia``.
    limits : Limits, optional
        Limits evaluated over every scenario (:mod:`.limits`; without a set, over the inertia
        pair).
    objectives : tuple of str
        Empty: the single objective of eq. (23) (or the set's aggregate). Two or three names
        of :data:`~drivetune.engine.objectives.OBJECTIVES`: a multi-objective problem
        (:mod:`.objectives`), its limits still constraints.
    reference_point : tuple of float, optional
        The hypervolume's reference point, one value per objective (default per objective:
        :mod:`.objectives`); only with ``objectives``.
    """

    structure: int
    plant: Plant = field(default_factory=Plant)
    observer: Observer = field(default_factory=Observer)
    scenario: Scenario = field(default_factory=Scenario)
    inertia: tuple[float, float] = (1.0, 3.6)
    weights: ObjectiveWeights = field(default_factory=ObjectiveWeights)
    bounds: tuple[tuple[str, float, float], ...] = ()
    delay: Literal["lag", "transport"] = "lag"
    ideal_feedback: bool = False
    error: ErrorKind = "abs"
    penalty: float = 1000.0
    divergence_limit: float = 10.0
    tail_fraction: float = 0.05
    scenarios: ScenarioSet | None = None
    limits: Limits | None = None
    objectives: tuple[str, ...] = ()
    reference_point: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        structure = check_structure(self.structure)
        scales = check_scales(self.inertia, "inertia")
        if len(scales) != 2:
            raise EngineError(
                "inertia", f"needs exactly two scales (nominal, robust), got {self.inertia!r}"
            )
        object.__setattr__(self, "inertia", scales)
        object.__setattr__(self, "bounds", _check_bounds(structure, self.bounds))
        if self.error not in ("abs", "squared"):
            raise EngineError("error", f"must be 'abs' or 'squared', got {self.error!r}")
        object.__setattr__(self, "penalty", check_finite("penalty", self.penalty, positive=True))
        object.__setattr__(
            self,
            "divergence_limit",
            check_finite("divergence_limit", self.divergence_limit, positive=True),
        )
        tail = check_finite("tail_fraction", self.tail_fraction, nonneg=True)
        if tail >= 1.0:
            raise EngineError("tail_fraction", f"must be below 1, got {self.tail_fraction!r}")
        object.__setattr__(self, "tail_fraction", tail)
        LoopOptions(self.delay, self.ideal_feedback)  # validates both
        if self.ideal_feedback and self.bench_effects:
            raise EngineError(
                "ideal_feedback",
                "not available with the bench's imperfections (MODEL.md section "
                "13: plant.Dc, b1, b2, c1, c2, Ti, scenario.encoder_pulses, delay_samples)",
            )
        if structure != 3:  # only Structure 3 has F(s): equal problems must hash equal
            object.__setattr__(self, "delay", "lag")
        if self.scenarios is not None and not isinstance(self.scenarios, ScenarioSet):
            raise EngineError("scenarios", "must be a ScenarioSet")
        if self.limits is not None and not isinstance(self.limits, Limits):
            raise EngineError("limits", "must be a Limits")
        if self.scenarios is not None:
            samples = self.scenarios.size * self.scenario.steps
            if samples > MAX_SET_SAMPLES:
                raise EngineError(
                    "scenarios",
                    f"{self.scenarios.size} scenarios × {self.scenario.steps} samples "
                    f"= {samples:,} per candidate; at most {MAX_SET_SAMPLES:,}",
                )
        if self.scenarios is not None and self.scenarios.aggregate == "paper":
            object.__setattr__(self, "inertia", tuple(self.scenarios.axes[0][1]))
        objectives = check_objectives(self.objectives)
        object.__setattr__(self, "objectives", objectives)
        object.__setattr__(
            self,
            "reference_point",
            check_reference_point(self.reference_point, objectives, self.plant.torque_limit),
        )
        if "aggregate" in objectives and (
            self.scenarios is None or self.scenarios.aggregate == "paper"
        ):
            raise EngineError(
                "objectives",
                "'aggregate' is the score of a scenario set: the problem needs "
                "scenarios with an aggregate of 'mean', 'worst' or 'cvar'",
            )
        self._check_runnable()
        if (
            self.ideal_feedback
            and self.scenarios is not None
            and any(name in _PLANT_AXES for name, _ in self.scenarios.axes)
        ):
            raise EngineError(
                "scenarios",
                "plant axes are not available with ideal_feedback (it feeds eq. (1)'s "
                "true states at the problem's plant)",
            )

    def _check_runnable(self) -> None:
        """Refuse a problem that cannot be discretised, simulated and analysed as a whole.

        The load step must fall inside the horizon (else the robust terms of eq. (23) measure
        nothing), the discrete plant and observer must be finite at every inertia, and the
        longest transport delay of the box must fit the loop analysis of the final evaluation.
        """
        scenario = self.scenario
        if not scenario.load_step_in_horizon:
            raise EngineError(
                "scenario.load_time",
                f"must lie inside the horizon [0, {scenario.horizon:g}), got "
                f"{scenario.load_time!r}",
            )
        try:
            with np.errstate(all="ignore"):
                matrices = loop_matrices(self.plant, self.observer, scenario.Ts, self.inertia)
            finite = all(np.isfinite(m).all() for m in matrices)
        except (np.linalg.LinAlgError, ArithmeticError, ValueError):
            finite = False
        if not finite:
            raise EngineError(
                "plant",
                "the loop cannot be discretised at scenario.Ts = "
                f"{scenario.Ts!r} (plant {self.plant.to_dict()}, observer omega "
                f"{self.observer.omega!r}): its matrices are not finite",
            )
        if self.delay == "transport":
            td_max = dict((name, hi) for name, _, hi in self.bounds)["td"]
            states = loop_states(3, td_max, scenario.Ts, "transport")
            if states > MAX_LOOP_STATES:
                raise EngineError(
                    "bounds.td",
                    f"a transport delay of up to {td_max:g} s at scenario.Ts = "
                    f"{scenario.Ts:g} makes a loop of {states} states; the final evaluation's "
                    f"stability analysis takes at most {MAX_LOOP_STATES} states",
                )

    # -- description -------------------------------------------------------------------------
    @property
    def gain_names(self) -> tuple[str, ...]:
        """The candidate vector's gain names, in order."""
        return GAIN_NAMES[self.structure]

    @property
    def bounds_array(self) -> np.ndarray:
        """The search box as a ``(d, 2)`` array of ``[lo, hi]`` rows."""
        return np.array([[lo, hi] for _, lo, hi in self.bounds], dtype=np.float64)

    @cached_property
    def lanes(self) -> tuple[tuple[float, ...], Lanes | None]:
        """The simulated lanes: inertia scales and, for a scenario set, each lane's plant and
        noise stream (None: eq. (23)'s pair at the problem's plant)."""
        if self.scenarios is None or self.scenarios.aggregate == "paper":
            return self.inertia, None
        points = self.scenarios.points()
        scales = tuple(float(point.get("inertia", self.inertia[0])) for point in points)
        plants = tuple(
            replace(self.plant, **{_PLANT_AXES[k]: v for k, v in point.items() if k in _PLANT_AXES})
            for point in points
        )
        seeded = any(name == "scenario.noise_seed" for name, _ in self.scenarios.axes)
        seeds = tuple(int(point["scenario.noise_seed"]) for point in points) if seeded else None
        return scales, Lanes(plants, seeds)

    @property
    def bench_effects(self) -> bool:
        """Whether any of the bench's imperfections (MODEL.md section 13) is on: the loop then
        runs in :mod:`.bench_kernel`, without the linear growth test (its loop is not eq. (1)'s
        and, with friction or an encoder, not linear)."""
        _, lanes = self.lanes
        plants = (self.plant,) if lanes is None else (self.plant, *lanes.plants)
        return any(bench_effects(plant, self.scenario) for plant in plants)

    @property
    def options(self) -> LoopOptions:
        return LoopOptions(self.delay, self.ideal_feedback)

    @property
    def loop_arguments(self) -> dict[str, Any]:
        """The closed loop this problem simulates, as keyword arguments of
        :func:`~drivetune.engine.simulation.run_batch`: plant, observer, scenario, inertia
        scales, loop options and a scenario set's lanes."""
        scales, lanes = self.lanes
        return {
            "plant": self.plant,
            "observer": self.observer,
            "scenario": self.scenario,
            "scales": scales,
            "options": self.options,
            "lanes": lanes,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Problem:
        """Build from a JSON-style dict; only ``structure`` is required. Unknown keys raise."""
        if not isinstance(data, dict):
            raise EngineError("problem", f"must be an object, got {type(data).__name__}")
        unknown = sorted(set(data) - set(_FIELDS))
        if unknown:
            raise EngineError(unknown[0], f"unknown problem field (known: {list(_FIELDS)})")
        if "structure" not in data:
            raise EngineError("structure", "missing")
        kwargs: dict[str, Any] = {
            k: v
            for k, v in data.items()
            if k
            not in (
                "plant",
                "observer",
                "scenario",
                "weights",
                "bounds",
                "inertia",
                "scenarios",
                "limits",
                "objectives",
                "reference_point",
            )  # fmt: skip
        }
        kwargs["plant"] = Plant.from_dict(data.get("plant"), where="plant")
        kwargs["observer"] = Observer.from_dict(data.get("observer"), where="observer")
        kwargs["scenario"] = Scenario.from_dict(data.get("scenario"), where="scenario")
        kwargs["weights"] = ObjectiveWeights.from_dict(data.get("weights"), where="weights")
        if data.get("scenarios") is not None:
            kwargs["scenarios"] = ScenarioSet.from_dict(data["scenarios"])
        if data.get("limits") is not None:
            kwargs["limits"] = Limits.from_dict(data["limits"])
        if data.get("objectives") is not None:
            kwargs["objectives"] = data["objectives"]
        if data.get("reference_point") is not None:
            kwargs["reference_point"] = data["reference_point"]
        if "inertia" in data:
            inertia = data["inertia"]
            if not isinstance(inertia, list | tuple):
                raise EngineError("inertia", f"must be a pair of scales, got {inertia!r}")
            kwargs["inertia"] = tuple(inertia)
        if data.get("bounds") is not None:
            kwargs["bounds"] = _bounds_from_mapping(data["structure"], data["bounds"])
        return cls(**kwargs)

    def to_dict(self) -> dict[str, Any]:
        """Canonical JSON-safe form with every default filled in (``scenarios``, ``limits`` and
        ``objectives`` with ``reference_point`` only when set, so that a problem without them
        keeps its hash)."""
        extra: dict[str, Any] = {}
        if self.scenarios is not None:
            extra["scenarios"] = self.scenarios.to_dict()
        if self.limits is not None:
            extra["limits"] = self.limits.to_dict()
        if self.objectives:
            assert self.reference_point is not None
            extra["objectives"] = list(self.objectives)
            extra["reference_point"] = list(self.reference_point)
        return {
            "structure": self.structure,
            "plant": self.plant.to_dict(),
            "observer": self.observer.to_dict(),
            "scenario": self.scenario.to_dict(),
            "inertia": list(self.inertia),
            "weights": self.weights.to_dict(),
            "bounds": {name: [lo, hi] for name, lo, hi in self.bounds},
            "delay": self.delay,
            "ideal_feedback": self.ideal_feedback,
            "error": self.error,
            "penalty": self.penalty,
            "divergence_limit": self.divergence_limit,
            "tail_fraction": self.tail_fraction,
            **extra,
        }

    def problem_hash(self) -> str:
        """SHA-256 of the canonical dict: equal problems, equal hashes."""
        canonical = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canonical.encode()).hexdigest()

    def with_changes(self, **changes: Any) -> Problem:
        return replace(self, **changes)

    def simulate(
        self,
        gains: Mapping[str, float],
        *,
        t2_scales: Sequence[float] = (1.0,),
        observer: Observer | None = None,
        scenario: Scenario | None = None,
        options: LoopOptions | None = None,
        reference: np.ndarray | None = None,
    ) -> Response:
        """One gain set's sampled responses in this problem's loop (MODEL.md sections 2-5):
        :func:`~drivetune.engine.simulation.simulate` with the problem's plant, observer,
        scenario and loop options, each of the last three replaceable here."""
        return simulate(
            self.structure,
            gains,
            t2_scales=t2_scales,
            plant=self.plant,
            observer=self.observer if observer is None else observer,
            scenario=self.scenario if scenario is None else scenario,
            options=self.options if options is None else options,
            reference=reference,
        )

    # -- scoring -----------------------------------------------------------------------------
    def evaluate(
        self,
        candidates: np.ndarray | Sequence[Sequence[float]],
        *,
        threads: int = 1,
        block: int | None = None,
    ) -> Scores:
        """Eq. (23) for every candidate: both inertias in one compiled loop.

        The one way to score: one gain set by name is ``evaluate(gains_vector(structure,
        gains)[None, :])``; everything a study stores about a gain set is
        :func:`drivetune.engine.evaluation.evaluate_gains`.

        ``J`` is finite for every candidate; ``stable`` is False where the run diverged
        (non-finite, or ``|w1| + |w2|`` above ``divergence_limit`` at either inertia), the
        torque was still at its limit in the tail window, or the unsaturated loop grows at either
        inertia (:mod:`.linear`; not for the transport delay) — and those score the penalty.
        The growth test runs only for candidates the simulation did not already flag (it cannot
        change their score).

        Parameters
        ----------
        candidates : (n, d) array
            Gain vectors in :attr:`gain_names` order.
        threads : int
            Threads the blocks of the batch run on (the caller's choice; the engine reads no
            setting). Results are bitwise the same for every thread count.
        block : int, optional
            Candidates per block (default :data:`~drivetune.engine.blocks.DEFAULT_BLOCK`);
            results are bitwise the same for every block size.
        """
        # one function: a third is its docstring; then simulate, score, growth test, penalty
        X = gain_matrix(self.structure, candidates)
        scales, lanes = self.lanes
        out = run_batch(
            self.structure,
            X,
            **self.loop_arguments,
            squared=self.error == "squared",
            tail_fraction=self.tail_fraction,
            threads=threads,
            block=block,
            per_lane=self.limits is not None,
        )
        saturated = self.plant.torque_limit * (1.0 - 1e-12)
        if lanes is None:
            # term by term, elementwise: a BLAS product would sum in an order that depends on
            # the batch size, and a candidate's score must not depend on its batch (one compiled
            # pass: a dozen numpy calls cost as much as the growth test at small batches)
            raw = np.empty(X.shape[0])
            simulated_ok = np.empty(X.shape[0], dtype=np.bool_)
            kernels.score_terms(
                out.sums.T,  # (6, n), C-contiguous
                np.array(self.weights.as_tuple()),
                self.scenario.steps,
                out.tail_torque,
                self.tail_fraction != 0.0,
                saturated,
                out.peak_speed,
                self.divergence_limit,
                raw,
                simulated_ok,
            )
        else:
            raw, simulated_ok = self._scenario_scores(out, saturated)
        finite = np.isfinite(raw)
        tested = np.flatnonzero(simulated_ok)
        grows = np.zeros(X.shape[0], dtype=np.bool_)
        if self.bench_effects:  # the growth test is of eq. (1)'s linear loop
            tested = tested[:0]
        grows[tested] = ~linear_stability(
            self.structure,
            X[tested],
            plant=self.plant,
            observer=self.observer,
            Ts=self.scenario.Ts,
            scales=scales,
            options=self.options,
            threads=threads,
            block=block,
            lanes=lanes,
        ).all(axis=0)
        stable = simulated_ok & ~grows
        J = np.where(
            stable,
            raw,
            np.where(
                finite,
                self.penalty + np.minimum(np.where(finite, raw, 0.0), self.penalty),
                2.0 * self.penalty,
            ),
        )
        return Scores(J=J, stable=stable, limits=self._limit_values(X, out))

    def _scenario_scores(self, out: BatchOutput, saturated: float) -> tuple[np.ndarray, np.ndarray]:
        """A scenario set's aggregate score and which candidates ran well in every scenario.

        Each scenario's score is ``(w_tracking·Σ|ωr − ω2| + w_torsion·Σ|ω1 − ω2| +
        w_effort·Σ|me − mL|)/N``, elementwise (batch-independent).
        """
        assert self.scenarios is not None and out.lane_sums is not None
        w = self.weights
        terms = out.lane_sums
        per_scenario = (
            w.tracking * terms[0] + w.torsion * terms[1] + w.effort_nominal * terms[2]
        ) / self.scenario.steps
        raw = self.scenarios.aggregate_scores(per_scenario)
        ok = np.isfinite(per_scenario).all(axis=0) & np.isfinite(raw)
        ok &= (out.peak_speed <= self.divergence_limit).all(axis=0)
        if self.tail_fraction != 0.0:
            ok &= ~(out.tail_torque >= saturated).any(axis=0)
        return raw, ok

    def _limit_values(self, X: np.ndarray, out: BatchOutput) -> LimitValues | None:
        """Each limit over every lane (:mod:`.limits`), or None without limits."""
        if self.limits is None:
            return None
        assert out.lane_stats is not None
        damping = None
        if "min_damping" in self.limits.names:
            scales, lanes = self.lanes
            ctrl, delay_steps = controller_coefficients(
                self.structure, X, self.scenario.Ts, self.delay
            )
            damping = lane_min_damping(
                ctrl,
                delay_steps,
                lane_matrices(self.plant, self.observer, self.scenario.Ts, scales, lanes),
                Ts=self.scenario.Ts,
                T1=self.plant.T1,
                Tc=self.plant.Tc,
                transport=self.delay == "transport",
            )
        return limit_values(
            self.limits, out.lane_stats, self.scenario.Ts, self.scenario.wref, damping
        )

    def batch_objective(self, candidates: np.ndarray, *, threads: int = 1) -> np.ndarray:
        """The optimisers' view of :meth:`evaluate`: ``(n, d) -> (n,)`` scores ``J``."""
        return self.evaluate(candidates, threads=threads).J


def _bounds_from_mapping(structure: Any, mapping: Any) -> tuple[tuple[str, float, float], ...]:
    structure = check_structure(structure)
    if not isinstance(mapping, dict):
        raise EngineError("bounds", "must map gain names to [lo, hi]")
    names = GAIN_NAMES[structure]
    unknown = sorted(set(mapping) - set(names))
    if unknown:
        raise EngineError(
            f"bounds.{unknown[0]}", f"unknown gain for structure {structure} (gains: {names})"
        )
    defaults = DEFAULT_BOUNDS[structure]
    rows = []
    for name in names:
        pair = mapping.get(name, defaults[name])
        if not isinstance(pair, list | tuple) or len(pair) != 2:
            raise EngineError(f"bounds.{name}", f"must be [lo, hi], got {pair!r}")
        rows.append((name, pair[0], pair[1]))
    return tuple(rows)


def _check_bounds(
    structure: int, bounds: tuple[tuple[str, Any, Any], ...]
) -> tuple[tuple[str, float, float], ...]:
    names = GAIN_NAMES[structure]
    if not bounds:
        defaults = DEFAULT_BOUNDS[structure]
        return tuple((name, float(defaults[name][0]), float(defaults[name][1])) for name in names)
    if tuple(row[0] for row in bounds) != names:
        raise EngineError("bounds", f"must list the gains {names} in order")
    checked = []
    for name, lo, hi in bounds:
        lo = check_finite(f"bounds.{name}", lo)
        hi = check_finite(f"bounds.{name}", hi)
        if not lo < hi:
            raise EngineError(
                f"bounds.{name}", f"lower bound must be below upper bound, got [{lo}, {hi}]"
            )
        limit_lo, limit_hi = GAIN_LIMITS[name]
        if lo < limit_lo or hi > limit_hi:
            raise EngineError(
                f"bounds.{name}", f"must lie inside [{limit_lo}, {limit_hi}], got [{lo}, {hi}]"
            )
        checked.append((name, lo, hi))
    return tuple(checked)
