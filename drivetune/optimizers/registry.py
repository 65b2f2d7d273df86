"""The registry of optimisers — the built-ins, then the plugins of the ``drivetune.optimizers``
entry-point group (:mod:`.plugins`) — and the one entry point, :func:`minimize`."""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from drivetune.optimizers import auto, bioa, cmaes, de, gwo, nsga2, pso, random_search
from drivetune.optimizers.config import OptimizerConfig
from drivetune.optimizers.driver import (
    BoundsLike,
    Budget,
    Callback,
    Objective,
    OptimizationResult,
    RunState,
    Search,
)
from drivetune.optimizers.errors import OptimizerError
from drivetune.optimizers.plugins import Optimizer, discover

__all__ = [
    "BUILTINS",
    "RegisteredOptimizer",
    "REGISTRY",
    "get_optimizer",
    "load_plugins",
    "minimize",
    "parse_config_overrides",
]


@dataclasses.dataclass(frozen=True)
class RegisteredOptimizer:
    """A registry entry: what the rest of drivetune knows about one optimiser.

    (The request for an optimiser in a study is ``drivetune.jobs.spec.OptimizerSpec``.)

    Attributes
    ----------
    name : str
        Registry key (``bioa``, ``pso``, ``gwo``, ``de``, ``random``, ``cmaes``).
    description : str
        One line for listings.
    citation : str
        The reference the implementation follows.
    config_class : type[OptimizerConfig]
        Its frozen ``Config`` dataclass.
    search : Search
        The algorithm's update loop, run inside the shared driver by :meth:`run`.
    origin : str
        ``"built-in"``, or the entry point a plugin came from (``module:attribute``).
    multi_objective : bool
        Whether it searches several objectives (a module's ``MULTI_OBJECTIVE``): it then runs
        only problems with ``objectives``, and the single-objective ones only problems without.
    """

    name: str
    description: str
    citation: str
    config_class: type[OptimizerConfig]
    search: Search
    origin: str = "built-in"
    multi_objective: bool = False

    def run(
        self,
        objective: Objective,
        bounds: BoundsLike,
        *,
        budget: Budget,
        rng: np.random.Generator,
        config: Mapping[str, Any] | OptimizerConfig | None = None,
        callback: Callback | None = None,
    ) -> OptimizationResult:
        """Minimise ``objective`` over ``bounds`` with this optimiser (see :func:`minimize`)."""
        parsed = self.config_class.parse(config)
        run = RunState(objective, bounds, budget=budget, rng=rng, config=parsed, callback=callback)
        self.search(run, parsed)
        return run.result()

    def config_schema(self) -> dict[str, Any]:
        """JSON schema of the ``Config``: types, defaults, limits and descriptions."""
        return self.config_class.json_schema()


def _spec(name: str, module: Optimizer, origin: str = "built-in") -> RegisteredOptimizer:
    return RegisteredOptimizer(
        name,
        module.DESCRIPTION,
        module.CITATION,
        module.Config,
        module.search,
        origin,
        bool(getattr(module, "MULTI_OBJECTIVE", False)),
    )


BUILTINS: dict[str, RegisteredOptimizer] = {
    "bioa": _spec("bioa", bioa),
    "pso": _spec("pso", pso),
    "gwo": _spec("gwo", gwo),
    "de": _spec("de", de),
    "random": _spec("random", random_search),
    "cmaes": _spec("cmaes", cmaes),
    "auto": _spec("auto", auto),
    "nsga2": _spec("nsga2", nsga2),
}
"""The optimisers drivetune ships, by name."""


class _Registry(Mapping[str, RegisteredOptimizer]):
    """The built-ins, then the plugins, discovered once on first use (or by
    :func:`load_plugins`, which the service and the CLI call at start-up)."""

    def __init__(self, builtins: Mapping[str, RegisteredOptimizer]) -> None:
        self._builtins = dict(builtins)
        self._entries: dict[str, RegisteredOptimizer] | None = None
        self._problems: list[str] = []
        self._lock = threading.Lock()

    def _loaded(self) -> dict[str, RegisteredOptimizer]:
        entries = self._entries
        if entries is None:
            with self._lock:
                if self._entries is None:
                    found = dict(self._builtins)

                    def register(name: str, optimizer: Optimizer, origin: str) -> None:
                        found[name] = _spec(name, optimizer, origin)

                    self._problems = discover(self._builtins, register)
                    self._entries = found
                entries = self._entries
        return entries

    def reload(self) -> list[str]:
        """Discover the plugins again (after installing one); the skipped plugins' lines."""
        with self._lock:
            self._entries = None
        self._loaded()
        return list(self._problems)

    @property
    def problems(self) -> list[str]:
        """One line per plugin skipped at discovery (each was logged as a warning)."""
        self._loaded()
        return list(self._problems)

    def __getitem__(self, name: str) -> RegisteredOptimizer:
        return self._loaded()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._loaded())

    def __len__(self) -> int:
        return len(self._loaded())


REGISTRY = _Registry(BUILTINS)
"""Every optimiser by name, built-in and plugin; the names are the public identifiers (API, CLI,
database). Plugins register through the entry-point group ``drivetune.optimizers``
(:mod:`drivetune.optimizers.plugins`)."""


def load_plugins() -> list[str]:
    """Discover the plugins now (idempotent); one line per plugin that was skipped.

    The service and the CLI call this at start-up, so a broken or clashing plugin is reported
    (one warning line each) when the process starts, not at the first request.
    """
    return REGISTRY.problems


def get_optimizer(name: str) -> RegisteredOptimizer:
    """Return the registered optimiser ``name``.

    Raises
    ------
    OptimizerError
        Naming ``optimizer`` and the known names when ``name`` is not registered.
    """
    try:
        return REGISTRY[name]
    except (KeyError, TypeError):
        raise OptimizerError(
            "optimizer", f"unknown optimiser {name!r}; known: {', '.join(REGISTRY)}"
        ) from None


def minimize(
    name: str,
    objective: Objective,
    bounds: BoundsLike,
    *,
    budget: Budget,
    rng: np.random.Generator,
    config: Mapping[str, Any] | OptimizerConfig | None = None,
    callback: Callback | None = None,
) -> OptimizationResult:
    """Minimise a batch objective over a box with the registered optimiser ``name``.

    Parameters
    ----------
    name
        A key of :data:`REGISTRY`.
    objective
        ``objective(X: (n, d) float64) -> (n,) float64``, minimised; only ever called with whole
        populations (the last one possibly truncated to the remaining budget). It must return
        finite values.
    bounds
        ``(lo, hi)`` per dimension, finite, ``lo < hi``; a sequence of pairs or a ``(d, 2)``
        array.
    budget
        The evaluation budget; ``nfev`` never exceeds ``budget.max_evals``.
    rng
        The only source of randomness: the same seed gives bit-identical results and history.
    config
        ``None`` (defaults), a dict of overrides (unknown keys rejected) or the optimiser's
        ``Config``.
    callback
        ``callback(progress) -> bool | None`` after every iteration (iteration 0 is the
        initial population); returning ``True`` stops the run after that iteration.

    Returns
    -------
    OptimizationResult
        The best point, its value, evaluations and iterations spent, why the run ended, the
        best-so-far history, the generator's seed when known and the configuration used.

    Raises
    ------
    OptimizerError
        A ``ValueError`` naming the bad field: unknown optimiser, bad configuration, budget
        below one population, bad bounds, a generator that is not a ``numpy.random.Generator``
        or an objective returning a wrong shape or non-finite values.
    """
    return get_optimizer(name).run(
        objective, bounds, budget=budget, rng=rng, config=config, callback=callback
    )


def parse_config_overrides(text: str, optimizer: str | None = None) -> dict[str, Any]:
    """Parse ``"population=30,w_start=0.5"`` (the CLI's ``--config``) into a dict.

    Parameters
    ----------
    text
        Comma-separated ``key=value`` pairs; empty or blank text gives ``{}``.
    optimizer
        When given, keys are checked against that optimiser's ``Config`` (unknown keys
        rejected) and values converted by the field's type (``int``, ``float``, ``bool`` —
        ``true``/``false`` —, a choice, ``none`` for optional fields). Without it, values are
        read as ``int``, then ``float``, then ``true``/``false``, else kept as strings, and
        checked when the dict reaches :func:`minimize`.

    Returns
    -------
    dict
        The overrides, ready for ``minimize(..., config=...)``.

    Raises
    ------
    OptimizerError
        Naming ``config`` for a malformed or repeated pair, or the field for an unknown key
        or a value that cannot be converted.
    """
    config_class = get_optimizer(optimizer).config_class if optimizer is not None else None
    overrides: dict[str, Any] = {}
    for item in (part.strip() for part in text.split(",")):
        if not item:
            continue
        key, sep, value = (s.strip() for s in item.partition("="))
        if not sep or not key:
            raise OptimizerError("config", f"expected key=value, got {item!r}")
        if key in overrides:
            raise OptimizerError("config", f"key {key} given twice")
        if config_class is not None:
            overrides[key] = config_class.convert_text(key, value)
        else:
            overrides[key] = _guess_scalar(value)
    return overrides


def _guess_scalar(text: str) -> int | float | bool | str:
    for convert in (int, float):
        try:
            return convert(text)
        except ValueError:
            pass
    lowered = text.lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    return text
