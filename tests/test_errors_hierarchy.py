"""One error hierarchy: every layer's errors name their field and subclass the right builtin."""

from __future__ import annotations

import pytest

from drivetune.engine.errors import EngineError
from drivetune.engine.parameters import Plant
from drivetune.engine.problem import Problem
from drivetune.errors import MAX_DETAIL_TEXT, MAX_FIELD_TEXT, FieldError
from drivetune.jobs.errors import InvalidJobArgument, JobsError, RunNotFound
from drivetune.optimizers import OptimizerError, get_optimizer
from drivetune.service.api.errors import HANDLERS
from drivetune.service.api.simulation import SimulationTooLarge


def test_engine_errors_carry_the_field_and_the_detail() -> None:
    with pytest.raises(EngineError) as caught:
        Problem.from_dict({"structure": 1, "bounds": {"kp": [10, 5]}})
    assert caught.value.field == "bounds.kp"
    assert caught.value.detail == "lower bound must be below upper bound, got [10.0, 5.0]"
    assert str(caught.value) == f"{caught.value.field}: {caught.value.detail}"
    with pytest.raises(EngineError) as nested:
        Plant.from_dict({"T1": -1}, where="plant")
    assert nested.value.field == "plant.T1"


def test_optimizer_errors_carry_the_field() -> None:
    with pytest.raises(OptimizerError) as caught:
        get_optimizer("pso").config_class.parse({"population": 1})
    assert caught.value.field == "population"
    assert str(caught.value).startswith("population: ")
    assert OptimizerError("config", "bad").detail == "bad"


def test_jobs_errors_are_jobs_errors_and_the_builtin_callers_catch() -> None:
    assert issubclass(RunNotFound, JobsError) and issubclass(RunNotFound, LookupError)
    error = InvalidJobArgument("owner", "must be 1 to 200 characters long")
    assert isinstance(error, JobsError) and isinstance(error, FieldError)
    assert isinstance(error, ValueError) and error.field == "owner"
    assert issubclass(EngineError, FieldError) and issubclass(OptimizerError, FieldError)


def test_the_api_maps_every_domain_error_in_its_one_table() -> None:
    mapped = {exc_class for exc_class, _ in HANDLERS}
    assert {EngineError, OptimizerError, RunNotFound, SimulationTooLarge} <= mapped


def test_jobs_argument_checks_raise_the_jobs_error_naming_the_field() -> None:
    from drivetune.jobs.seeds import run_seed_sequence
    from drivetune.jobs.worker import start_worker_processes

    with pytest.raises(InvalidJobArgument) as seed:
        run_seed_sequence(-1, 2, 0)
    assert seed.value.field == "seed"
    with pytest.raises(InvalidJobArgument) as concurrency:
        start_worker_processes("sqlite://", 0)
    assert concurrency.value.field == "concurrency"


def test_a_field_error_is_built_from_its_field_and_detail() -> None:
    error = EngineError("plant.T1", "must be > 0, got -1")
    assert (error.field, error.detail, str(error)) == (
        "plant.T1",
        "must be > 0, got -1",
        "plant.T1: must be > 0, got -1",
    )
    assert str(EngineError("", "the input as a whole")) == "the input as a whole"


def test_located_returns_a_new_error_of_the_same_class_under_the_prefix() -> None:
    error = EngineError("plant.T1", "must be > 0, got -1")
    moved = error.located("problem.")
    assert type(moved) is EngineError and moved is not error
    assert (moved.field, moved.detail) == ("problem.plant.T1", error.detail)
    assert str(moved) == "problem.plant.T1: must be > 0, got -1"
    assert error.field == "plant.T1"  # the original is left as it was
    assert OptimizerError("", "bad").located("optimizer.").field == "optimizer"


def test_a_field_error_survives_pickling_with_its_data() -> None:
    import pickle

    error = InvalidJobArgument("owner", "must be 1 to 200 characters long")
    copy = pickle.loads(pickle.dumps(error))
    assert type(copy) is InvalidJobArgument
    assert (copy.field, copy.detail, str(copy)) == (error.field, error.detail, str(error))


def test_submission_and_simulation_limits_are_field_errors_of_their_layer() -> None:
    from drivetune.jobs.submission import InvalidProblem, InvalidSubmission

    assert issubclass(InvalidSubmission, JobsError) and issubclass(InvalidSubmission, FieldError)
    assert issubclass(InvalidProblem, InvalidSubmission)
    assert issubclass(SimulationTooLarge, FieldError)


def test_a_field_error_shortens_a_huge_field_or_detail() -> None:
    # a 20,000-character value was echoed whole: a 40 KB problem+json, a screenful of CLI line
    error = FieldError("problem.bounds." + "k" * 5000, "must be 'abs', got '" + "x" * 20_000 + "'")
    assert len(error.field) <= MAX_FIELD_TEXT and len(error.detail) <= MAX_DETAIL_TEXT
    assert (
        error.field.startswith("problem.bounds.kkk") and "(cut from 5015 characters)" in error.field
    )
    assert (
        error.detail.startswith("must be 'abs', got 'xxx")
        and "(cut from 20021 characters)" in error.detail
    )
    assert FieldError(error.field, error.detail).detail == error.detail  # shortened once only
    short = FieldError("plant.T1", "must lie in [0, 1], got 2")
    assert (short.field, short.detail) == ("plant.T1", "must lie in [0, 1], got 2")
