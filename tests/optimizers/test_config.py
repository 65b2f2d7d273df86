"""Bad configuration, budgets, bounds and generators fail with a ValueError naming the field."""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np
import pydantic
import pytest

from drivetune.optimizers import (
    MAX_POPULATION,
    REGISTRY,
    Budget,
    OptimizerError,
    bioa,
    de,
    get_optimizer,
    minimize,
    parse_config_overrides,
    pso,
)

from .helpers import BOX, wall_objective

NAMES = sorted(REGISTRY)


def run(name: str, *, config=None, bounds=BOX, budget=None, rng=None):
    return minimize(
        name,
        wall_objective,
        bounds,
        budget=Budget(600) if budget is None else budget,
        rng=np.random.default_rng(0) if rng is None else rng,
        config=config,
    )


def test_the_error_root_is_a_value_error() -> None:
    assert issubclass(OptimizerError, ValueError)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("size", [-5, 0])
def test_non_positive_population_names_the_field(name: str, size: int) -> None:
    field = REGISTRY[name].config_class.population_field
    with pytest.raises(OptimizerError, match=rf"^{field}: must be >= \d+, got {size}"):
        run(name, config={field: size})


@pytest.mark.parametrize("name", NAMES)
def test_population_above_the_maximum_names_the_field_and_the_schema_states_it(
    name: str,
) -> None:
    config_class = REGISTRY[name].config_class
    field = config_class.population_field
    assert config_class.json_schema()["properties"][field]["maximum"] == MAX_POPULATION
    config_class.parse({field: MAX_POPULATION})  # the maximum itself is admissible
    with pytest.raises(OptimizerError, match=rf"^{field}: must be <= 10000, got 10001$"):
        run(name, config={field: MAX_POPULATION + 1})


@pytest.mark.parametrize("name", NAMES)
def test_unknown_key_is_named(name: str) -> None:
    with pytest.raises(OptimizerError, match="unknown key.*popsize"):
        run(name, config={"popsize": 30})


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("value", ["30", 30.0, True, None, [30]])
def test_wrong_type_of_population_is_named(name: str, value: object) -> None:
    field = REGISTRY[name].config_class.population_field
    with pytest.raises(OptimizerError, match=rf"^{field}: "):
        run(name, config={field: value})


@pytest.mark.parametrize(
    ("name", "config", "field"),
    [
        ("pso", {"variant": "ring"}, "variant"),
        ("pso", {"variant": 1}, "variant"),
        ("pso", {"velocity_clamp": 0.0}, "velocity_clamp"),
        ("pso", {"w_start": float("nan")}, "w_start"),
        ("pso", {"c1": 1.0, "c2": 2.0}, "c1"),  # constriction needs c1 + c2 > 4
        ("pso", {"c1": -1.0, "variant": "inertia"}, "c1"),
        ("gwo", {"population": 2}, "population"),  # three leaders
        ("gwo", {"a_start": "2"}, "a_start"),
        ("de", {"population": 4}, "population"),  # scipy needs 5
        ("de", {"recombination": 1.5}, "recombination"),
        ("de", {"strategy": "best3bin"}, "strategy"),
        ("de", {"mutation_min": 0.9, "mutation_max": 0.5}, "mutation_max"),
        ("bioa", {"levy_beta": 2.0}, "levy_beta"),
        ("bioa", {"seed_rate_min": 0.0}, "seed_rate_min"),
        ("bioa", {"seed_rate_min": 0.5, "seed_rate_max": 0.2}, "seed_rate_max"),
        ("bioa", {"growth_factor_min": 1.5, "growth_factor_max": 1.0}, "growth_factor_max"),
        ("bioa", {"growth_rule": "absolute"}, "growth_rule"),
        ("bioa", {"growth_factor_min": 1e308, "growth_factor_max": 1e308}, "growth_factor_min"),
        ("bioa", {"growth_factor_max": 1e308}, "growth_factor_max"),
        ("bioa", {"weather_max": 1e308}, "weather_max"),
        ("bioa", {"seed_weight": -0.1}, "seed_weight"),
        ("random", {"batch_size": 2.5}, "batch_size"),
    ],
)
def test_bad_values_name_their_field(name: str, config: dict, field: str) -> None:
    with pytest.raises(OptimizerError, match=rf"^{field}: "):
        run(name, config=config)


def test_config_instances_are_validated_and_must_match_the_optimiser() -> None:
    with pytest.raises(OptimizerError, match="^population: "):
        pso.Config(population=-1)
    with pytest.raises(OptimizerError, match="^config: expected drivetune.optimizers.pso.Config"):
        run("pso", config=bioa.Config())
    with pytest.raises(OptimizerError, match="^config: expected a dict"):
        run("pso", config="population=3")
    result = run("pso", config=pso.Config(population=10, variant="inertia"))
    assert result.config["population"] == 10 and result.config["variant"] == "inertia"


def test_ints_are_accepted_for_float_fields_and_stored_as_float() -> None:
    config = de.Config(recombination=1)
    assert config.recombination == 1.0 and isinstance(config.recombination, float)
    assert isinstance(bioa.Config(population=np.int64(12)).population, int)
    assert isinstance(de.Config(recombination=np.float32(0.5)).recombination, float)
    with pytest.raises(OptimizerError, match="^recombination: expected number, got bool"):
        de.Config(recombination=np.True_)


@pytest.mark.parametrize("annotation", [tuple[int, ...], Literal[1, 2], dict[str, float]])
def test_a_field_that_is_not_a_json_scalar_or_a_string_literal_is_refused(
    annotation: object,
) -> None:
    from drivetune.optimizers.config import OptimizerConfig, option

    fields = [
        ("population", int, option(3, "size", minimum=1)),
        ("odd", annotation, option(1, "x")),
    ]
    odd = dataclasses.make_dataclass("Odd", fields, bases=(OptimizerConfig,), frozen=True)
    with pytest.raises(TypeError, match="^unsupported config annotation"):
        odd()


def test_the_fields_are_validated_by_one_pydantic_model_whose_schema_is_the_configs() -> None:
    model = pso.Config.fields_model()
    assert issubclass(model, pydantic.BaseModel) and model is pso.Config.fields_model()
    properties = pso.Config.json_schema()["properties"]
    assert list(properties) == list(model.model_json_schema()["properties"])
    assert properties["population"] == {
        "type": "integer",
        "default": 30,
        "minimum": 2,
        "maximum": MAX_POPULATION,
        "description": "Swarm size (particles evaluated per iteration).",
    }
    with pytest.raises(OptimizerError) as caught:
        pso.Config(velocity_clamp=0.0)
    assert (caught.value.field, caught.value.detail) == ("velocity_clamp", "must be > 0.0, got 0.0")


@pytest.mark.parametrize("name", NAMES)
def test_budget_smaller_than_one_population_names_both(name: str) -> None:
    field = REGISTRY[name].config_class.population_field
    size = REGISTRY[name].config_class().initial_evaluations
    with pytest.raises(OptimizerError, match=rf"^max_evals: .*\({field}={size}\)"):
        run(name, budget=Budget(size - 1))


@pytest.mark.parametrize("value", [0, -3, 1.5, "100", True])
def test_bad_budgets_name_max_evals(value: object) -> None:
    with pytest.raises(OptimizerError, match="^max_evals: "):
        Budget(value)  # type: ignore[arg-type]


def test_budget_must_be_a_budget() -> None:
    with pytest.raises(OptimizerError, match="^budget: "):
        run("pso", budget=600)


@pytest.mark.parametrize(
    "bounds",
    [
        [(0.0, 1.0), (2.0, 2.0)],  # lo == hi
        [(1.0, 0.0)],  # lo > hi
        [(0.0, float("inf"))],
        [(float("nan"), 1.0)],
        [],
        [(0.0, 1.0, 2.0)],
        [[(0.0, 1.0)]],
        "box",
        [(0.0, 1.0), (0.0,)],
    ],
)
def test_bad_bounds_are_named(bounds: object) -> None:
    with pytest.raises(OptimizerError, match="^bounds: "):
        run("pso", bounds=bounds)


def test_bounds_as_array_and_as_pairs_are_equivalent() -> None:
    a = run("gwo", bounds=BOX)
    b = run("gwo", bounds=[tuple(row) for row in BOX.tolist()])
    assert a.history == b.history


def test_rng_must_be_a_generator() -> None:
    with pytest.raises(OptimizerError, match="^rng: "):
        run("pso", rng=np.random.RandomState(0))
    with pytest.raises(OptimizerError, match="^rng: "):
        run("pso", rng=0)


def test_unknown_optimiser_lists_the_known_ones() -> None:
    with pytest.raises(OptimizerError, match="optimizer: unknown optimiser 'nsga3'; known: bioa"):
        get_optimizer("nsga3")
    with pytest.raises(OptimizerError, match="^optimizer: "):
        minimize("nsga3", wall_objective, BOX, budget=Budget(10), rng=np.random.default_rng(0))


def test_registry_is_the_documented_set() -> None:
    assert set(REGISTRY) == {"bioa", "pso", "gwo", "de", "random", "cmaes", "auto", "nsga2"}
    for name, spec in REGISTRY.items():
        assert spec.name == name
        assert dataclasses.is_dataclass(spec.config_class)
        with pytest.raises(dataclasses.FrozenInstanceError):
            spec.config_class().population = 3  # type: ignore[misc]


class TestConfigOverrides:
    def test_values_take_the_fields_types(self) -> None:
        parsed = parse_config_overrides("population=12, variant=inertia,w_start=0.8,c1=none", "pso")
        assert parsed == {"population": 12, "variant": "inertia", "w_start": 0.8, "c1": None}
        assert isinstance(parsed["w_start"], float) and isinstance(parsed["population"], int)
        assert parse_config_overrides("w_start=1", "pso") == {"w_start": 1.0}
        assert run("pso", config=parsed).config["population"] == 12

    def test_without_an_optimiser_values_are_guessed(self) -> None:
        assert parse_config_overrides("population=30,w=0.5,x=true,rule=step") == {
            "population": 30,
            "w": 0.5,
            "x": True,
            "rule": "step",
        }
        assert parse_config_overrides("") == {} == parse_config_overrides(" , ")

    def test_booleans_are_read_strictly(self) -> None:
        from drivetune.optimizers.config import OptimizerConfig, option

        @dataclasses.dataclass(frozen=True)
        class Flagged(OptimizerConfig):
            population: int = option(3, "size", minimum=1)
            flag: bool = option(False, "a switch")
            mode: Literal["a", "b"] | None = option(None, "a mode")

        assert Flagged.convert_text("flag", "yes") is True
        assert Flagged.convert_text("flag", "0") is False
        assert Flagged.convert_text("flag", "on") is True  # pydantic's reading of a boolean
        with pytest.raises(OptimizerError, match="^flag: cannot read 'maybe'"):
            Flagged.convert_text("flag", "maybe")
        properties = Flagged.json_schema()["properties"]
        assert properties["flag"]["type"] == "boolean"
        assert properties["mode"] == {
            "type": ["string", "null"],
            "enum": ["a", "b", None],
            "default": None,
            "description": "a mode",
        }
        assert Flagged.convert_text("mode", "null") is None
        with pytest.raises(OptimizerError, match="^mode: expected one of a, b, got 'c'$"):
            Flagged.parse({"mode": "c"})
        with pytest.raises(OptimizerError, match="^flag: expected boolean, got int 1$"):
            Flagged.parse({"flag": 1})

    @pytest.mark.parametrize(
        ("text", "message"),
        [
            ("population=ten", "^population: cannot read 'ten' as integer"),
            ("population=3.5", "^population: cannot read"),
            ("popsize=3", "^config: unknown key popsize"),
            ("population", "^config: expected key=value"),
            ("=3", "^config: expected key=value"),
            ("population=3,population=4", "^config: key population given twice"),
        ],
    )
    def test_bad_text_is_named(self, text: str, message: str) -> None:
        with pytest.raises(OptimizerError, match=message):
            parse_config_overrides(text, "pso")

    def test_an_out_of_range_value_is_caught_when_used(self) -> None:
        overrides = parse_config_overrides("population=-4", "gwo")
        with pytest.raises(OptimizerError, match="^population: must be >= 3"):
            run("gwo", config=overrides)


def test_a_candidate_that_is_not_finite_is_refused_before_the_objective_sees_it() -> None:
    """An optimiser whose arithmetic overflows (a configuration beyond its range) hands the
    driver NaN: refused naming the candidates, not scored into the engine's 'kp: must be
    finite' after the run's work."""
    from drivetune.optimizers.driver import RunState

    seen: list[np.ndarray] = []

    def objective(X: np.ndarray) -> np.ndarray:
        seen.append(X)
        return np.zeros(len(X))

    state = RunState(
        objective, [(0.0, 1.0)] * 2, budget=Budget(64), rng=np.random.default_rng(0),
        config=REGISTRY["random"].config_class(),
    )  # fmt: skip
    with pytest.raises(OptimizerError, match="^candidates: .*not a finite number"):
        state.evaluate(np.array([[0.5, np.nan], [0.1, 0.2]]))
    assert seen == []
