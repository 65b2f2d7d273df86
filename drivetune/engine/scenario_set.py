"""Scenario sets: scoring gains over a set of plants instead of eq. (23)'s fixed pair.

A set is a grid (every combination of the listed values) or a seeded Latin-hypercube sample of
``[low, high]`` ranges, over the axes of :data:`AXES`. Every candidate sees the same scenarios
(the same plants and the same noise: common random numbers). One scenario's score is the part of
eq. (23) one configuration measures,

    s = 0.8·(mean|ωr − ω2| + mean|ω1 − ω2|) + 0.2·mean|me − mL|

(weights ``weights.tracking``, ``weights.torsion``, ``weights.effort_nominal``), and the set's
score aggregates them: ``"mean"``, ``"worst"`` (the largest), ``"cvar"`` (the conditional value at
risk at ``cvar_level`` α: the mean of the worst (1 − α) fraction, Rockafellar-Uryasev, the
boundary scenario weighted fractionally), or ``"paper"``: eq. (23) itself over the set's inertia
pair (then the set holds exactly that pair and nothing else).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from drivetune.engine.errors import EngineError
from drivetune.engine.parameters import FIELD_RANGES, MAX_NOISE_SEED, check_finite

Aggregate = Literal["paper", "mean", "worst", "cvar"]
Sampling = Literal["grid", "latin-hypercube"]

AGGREGATES: tuple[str, ...] = ("paper", "mean", "worst", "cvar")
SAMPLINGS: tuple[str, ...] = ("grid", "latin-hypercube")
#: The axes a set may vary: the load inertia (multiples of T2n, as ``inertia``), plant fields,
#: and the measurement noise's seed (one stream per scenario).
AXES: tuple[str, ...] = (
    "inertia",
    "plant.Tc",
    "plant.Dc",
    "plant.b1",
    "plant.b2",
    "plant.c1",
    "plant.c2",
    "scenario.noise_seed",
)
#: Admissible inertia scales (multiples of T2n).
INERTIA_RANGE = (1e-3, 1e3)
#: At most this many scenarios in a set (each is a simulation per candidate).
MAX_SCENARIOS = 1024
#: At most this many samples per candidate over a set's scenarios: the per-lane signals
#: (noise, one row per scenario) stay within 160 MB.
MAX_SET_SAMPLES = 2 * 10**7
_OPTIONS = ("aggregate", "sampling", "count", "seed", "cvar_level")


@dataclass(frozen=True)
class ScenarioSet:
    """A validated scenario set (see the module docstring).

    Parameters
    ----------
    axes : tuple of (name, values)
        In :data:`AXES` order. Grid: the values of each axis; Latin hypercube: ``(low, high)``.
    aggregate : "paper", "mean", "worst" or "cvar"
    sampling : "grid" or "latin-hypercube"
    count : int
        Latin hypercube: the number of scenarios (0 for a grid).
    seed : int
        Latin hypercube: the seed of its sample.
    cvar_level : float
        α of ``"cvar"``, in (0, 1): the mean of the worst (1 − α) of the scenarios.
    """

    axes: tuple[tuple[str, tuple[float, ...]], ...]
    aggregate: Aggregate = "mean"
    sampling: Sampling = "grid"
    count: int = 0
    seed: int = 0
    cvar_level: float = 0.9

    @classmethod
    def from_dict(cls, data: Any) -> ScenarioSet:
        """Validate ``problem.scenarios``; every error names its field under ``scenarios.``."""
        if not isinstance(data, dict):
            raise EngineError("scenarios", f"must be an object, got {data!r}")
        unknown = sorted(set(data) - set(AXES) - set(_OPTIONS))
        if unknown:
            raise EngineError(
                f"scenarios.{unknown[0]}",
                f"unknown axis or option (axes: {list(AXES)}; options: {list(_OPTIONS)})",
            )
        aggregate = data.get("aggregate", "mean")
        if aggregate not in AGGREGATES:
            raise EngineError("scenarios.aggregate", f"must be one of {list(AGGREGATES)}, got "
                              f"{aggregate!r}")  # fmt: skip
        sampling = data.get("sampling", "grid")
        if sampling not in SAMPLINGS:
            raise EngineError("scenarios.sampling", f"must be one of {list(SAMPLINGS)}, got "
                              f"{sampling!r}")  # fmt: skip
        level = check_finite("scenarios.cvar_level", data.get("cvar_level", 0.9))
        if not 0.0 < level < 1.0:
            raise EngineError("scenarios.cvar_level", f"must lie in (0, 1), got {level!r}")
        count = _integer("scenarios.count", data.get("count", 0), 0, MAX_SCENARIOS)
        seed = _integer("scenarios.seed", data.get("seed", 0), 0, MAX_NOISE_SEED)
        axes = tuple(
            (name, _axis_values(name, data[name], sampling)) for name in AXES if name in data
        )
        if not axes:
            raise EngineError("scenarios", f"needs at least one axis of {list(AXES)}")
        if sampling == "grid":
            if "count" in data:
                raise EngineError("scenarios.count", "only for sampling 'latin-hypercube'")
            size = math.prod(len(values) for _, values in axes)
            if size > MAX_SCENARIOS:
                raise EngineError(
                    "scenarios", f"a grid of {size} scenarios; at most {MAX_SCENARIOS}"
                )
        else:
            if count < 1:
                raise EngineError("scenarios.count", "a Latin-hypercube sample needs count >= 1")
            if "scenario.noise_seed" in data:
                raise EngineError(
                    "scenarios.scenario.noise_seed", "list noise seeds in a grid, not a range"
                )
        if aggregate == "paper":
            names = [name for name, _ in axes]
            if sampling != "grid" or names != ["inertia"] or len(axes[0][1]) != 2:
                raise EngineError(
                    "scenarios.aggregate",
                    "'paper' is eq. (23) over an inertia pair: the set "
                    'must be a grid of exactly {"inertia": [nominal, robust]}',
                )
        return cls(axes, aggregate, sampling, count, seed, level)

    def to_dict(self) -> dict[str, Any]:
        """The canonical JSON form (what the problem's hash covers)."""
        out: dict[str, Any] = {name: list(values) for name, values in self.axes}
        out["aggregate"] = self.aggregate
        out["sampling"] = self.sampling
        if self.sampling == "latin-hypercube":
            out["count"] = self.count
            out["seed"] = self.seed
        if self.aggregate == "cvar":
            out["cvar_level"] = self.cvar_level
        return out

    @property
    def size(self) -> int:
        """The number of scenarios."""
        if self.sampling == "grid":
            return math.prod(len(values) for _, values in self.axes)
        return self.count

    def points(self) -> tuple[dict[str, float], ...]:
        """Every scenario as ``{axis: value}``: the grid in row-major order of :data:`AXES`
        (the last axis fastest), or the Latin-hypercube sample drawn from ``seed``."""
        names = [name for name, _ in self.axes]
        if self.sampling == "grid":
            return tuple(
                dict(zip(names, row, strict=True))
                for row in itertools.product(*(values for _, values in self.axes))
            )
        else:
            rng = np.random.default_rng(self.seed)
            unit = np.empty((self.count, len(names)))
            for column in range(len(names)):  # one stratum per scenario, shuffled per axis
                unit[:, column] = (rng.permutation(self.count) + rng.random(self.count)) / (
                    self.count
                )
            low = np.array([values[0] for _, values in self.axes])
            high = np.array([values[1] for _, values in self.axes])
            rows = low + unit * (high - low)
        return tuple(
            {name: float(value) for name, value in zip(names, row, strict=True)} for row in rows
        )

    def aggregate_scores(self, scores: np.ndarray) -> np.ndarray:
        """The set's score of each candidate from per-scenario scores ``(K, n)``.

        Elementwise over candidates, in scenario order, so a candidate's score does not depend on
        its batch.
        """
        K = scores.shape[0]
        if self.aggregate == "worst":
            worst: np.ndarray = np.max(scores, axis=0)
            return worst
        if self.aggregate == "mean":
            total = np.zeros(scores.shape[1])
            for row in scores:
                total = total + row
            mean: np.ndarray = total / K
            return mean
        # CVaR_α = VaR + E[(s − VaR)⁺]/(1 − α), the α-quantile VaR the ⌈αK⌉-th smallest
        ordered = np.sort(scores, axis=0)
        index = max(math.ceil(self.cvar_level * K), 1) - 1
        var = ordered[index]
        excess = np.zeros(scores.shape[1])
        for row in ordered[index + 1 :]:
            excess = excess + (row - var)
        result: np.ndarray = var + excess / ((1.0 - self.cvar_level) * K)
        return result


def _integer(name: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise EngineError(name, f"must be an integer in [{low}, {high}], got {value!r}")
    return value


def _axis_values(name: str, values: Any, sampling: str) -> tuple[float, ...]:
    where = f"scenarios.{name}"
    if not isinstance(values, list | tuple) or not values:
        raise EngineError(where, "must be a non-empty list of values")
    if len(values) > MAX_SCENARIOS:
        raise EngineError(where, f"{len(values)} values; at most {MAX_SCENARIOS}")
    if name == "scenario.noise_seed":
        return tuple(_integer(where, v, 0, MAX_NOISE_SEED) for v in values)
    low, high = INERTIA_RANGE if name == "inertia" else FIELD_RANGES[name]
    checked = []
    for value in values:
        number = check_finite(where, value)
        if not low <= number <= high or (name in ("inertia", "plant.Tc") and number <= 0.0):
            raise EngineError(
                f"{where}", f"every value must lie in [{low:g}, {high:g}], got {value!r}"
            )
        checked.append(number)
    if sampling == "latin-hypercube" and (len(checked) != 2 or not checked[0] < checked[1]):
        raise EngineError(where, "a Latin-hypercube axis is a range [low, high], low < high")
    return tuple(checked)
