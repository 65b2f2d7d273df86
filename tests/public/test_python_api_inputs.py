"""The Python API refuses bad arguments as the CLI does — one line naming the argument, a
``ValueError`` of drivetune's (:class:`drivetune.errors.FieldError`) — and its FMU export is the
CLI's. Found by an outside user: ``tune(runs=0)`` raised pydantic's multi-line
``ValidationError``, ``tune(5)`` a ``TypeError`` from inside the error class, ``export(...,
format="fmu").write(d)`` a ``FileNotFoundError``, and ``real`` was ignored outside C."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest

import drivetune
from drivetune.errors import FieldError
from drivetune.public.problem import as_problem
from tests.helpers.cli import run_cli

S1_GAINS = {"kp": 30.0, "ki": 155.1082, "k1": 0.1748, "k4": 0.00057}


def assert_one_line_naming(exc: BaseException, argument: str) -> None:
    assert isinstance(exc, FieldError), type(exc)
    assert exc.field == argument, (exc.field, str(exc))
    text = str(exc)
    assert "\n" not in text and "pydantic" not in text, text
    assert text.startswith(f"{argument}: "), text


@pytest.mark.parametrize("problem", [3, 2.5, None, [1]])
def test_a_problem_of_another_type_is_refused_naming_it(problem: Any) -> None:
    with pytest.raises(FieldError) as refused:
        as_problem(problem)
    assert_one_line_naming(refused.value, "problem")
    assert type(problem).__name__ in str(refused.value)
    with pytest.raises(FieldError) as refused:
        drivetune.tune(problem, runs=1, budget=60, progress=False)
    assert_one_line_naming(refused.value, "problem")


@pytest.mark.parametrize(
    ("arguments", "argument"),
    [
        ({"runs": 0}, "runs"),
        ({"runs": -1}, "runs"),
        ({"runs": 1.5}, "runs"),
        ({"runs": "2"}, "runs"),
        ({"runs": True}, "runs"),
        ({"budget": 0}, "budget"),
        ({"budget": math.nan}, "budget"),
        ({"budget": 1.5}, "budget"),
        ({"budget": 10**12}, "budget"),
        ({"budget": 5}, "budget"),  # below one population: the optimiser's own rule
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"seed": 2**70}, "seed"),
        ({"seed": None}, "seed"),
        ({"optimizer": None}, "optimizer"),
        ({"optimizer": "AUTO"}, "optimizer"),
        ({"optimizer": "nope"}, "optimizer"),
        ({"config": {"population": 0}}, "config.population"),
        ({"runs": 40, "budget": 1_000_000}, "runs"),  # runs × budget over the service's limit
    ],
)
def test_a_bad_tune_argument_is_refused_naming_it(arguments: dict[str, Any], argument: str) -> None:
    call = {"runs": 1, "budget": 60, "progress": False, **arguments}
    with pytest.raises(FieldError) as refused:
        drivetune.tune({"structure": 1}, **call)
    assert_one_line_naming(refused.value, argument)


def test_a_fmu_export_writes_the_clis_archive(capsys, tmp_path: Path) -> None:
    exported = drivetune.export(S1_GAINS, problem={"structure": 1}, format="fmu")
    written = exported.write(tmp_path / "python")
    assert written == [tmp_path / "python" / "drivetune_ctrl.fmu"]
    gains = ",".join(f"{name}={value!r}" for name, value in S1_GAINS.items())
    cli = tmp_path / "cli"
    code, _, err = run_cli(
        capsys, "export", "--structure", "1", "--gains", gains, "--format", "fmu",
        "--out", str(cli),
    )  # fmt: skip
    assert code == 0, err
    assert written[0].read_bytes() == (cli / "drivetune_ctrl.fmu").read_bytes()


@pytest.mark.slow
def test_a_fmu_export_verifies_its_fmu() -> None:
    exported = drivetune.export(S1_GAINS, problem={"structure": 1}, format="fmu")
    result = exported.verify()
    assert {a.implementation for a in result.agreements} == {"fmu"}
    assert result.passed, result.lines()


@pytest.mark.parametrize(
    ("arguments", "words"),
    [
        ({"format": "json", "real": "float"}, "only with format 'c'"),
        ({"format": "python", "real": "double"}, "only with format 'c'"),
        ({"format": "fmu", "real": "float"}, "only with format 'c'"),
        ({"format": "c", "real": "single"}, "must be 'float' or 'double'"),
        ({"format": "c", "real": ""}, "must be 'float' or 'double'"),  # it exported in double
    ],
)
def test_real_is_refused_where_it_does_nothing(arguments: dict[str, Any], words: str) -> None:
    with pytest.raises(FieldError) as refused:
        drivetune.export(S1_GAINS, problem={"structure": 1}, **arguments)
    assert_one_line_naming(refused.value, "real")
    assert words in str(refused.value)


def test_an_unknown_format_is_named_before_real() -> None:
    with pytest.raises(FieldError) as refused:
        drivetune.export(S1_GAINS, problem={"structure": 1}, format="xml", real="float")
    assert_one_line_naming(refused.value, "format")


def test_real_where_it_acts_still_exports() -> None:
    single = drivetune.export(S1_GAINS, problem={"structure": 1}, format="c", real="float")
    assert single.real == "float" and "float" in single.files["drivetune_ctrl.h"]
    assert drivetune.export(S1_GAINS, problem={"structure": 1}, format="json").real == "double"


def test_simulate_takes_a_horizon_that_cuts_off_the_default_load_step() -> None:
    # as drivetune simulate --t-end 0.5 and POST /simulate do: a response of the reference step
    # alone (it was refused naming scenario.load_time, a field the user never gave)
    response = drivetune.simulate({"structure": 1}, S1_GAINS, scenario={"horizon": 0.5})
    assert response.t.size == 1000 and not response.load.any()
    with pytest.raises(FieldError) as refused:  # a load time given past the horizon
        drivetune.simulate({"structure": 1}, S1_GAINS, scenario={"horizon": 0.5, "load_time": 0.7})
    assert refused.value.field == "scenario.load_time" and "never act" in str(refused.value)
    with pytest.raises(FieldError) as refused:
        drivetune.simulate({"structure": 1}, S1_GAINS, scenario={"horizon": 0.5, "foo": 1})
    assert refused.value.field == "scenario.foo" and "unknown field" in str(refused.value)
    with pytest.raises(FieldError) as refused:
        drivetune.simulate({"structure": 1}, S1_GAINS, scenario={"horizon": -1})
    assert refused.value.field == "scenario.horizon"
    same = drivetune.simulate({"structure": 1}, S1_GAINS, scenario={"wref": 0.5, "horizon": 3.0})
    problem = {"structure": 1, "scenario": {"wref": 0.5, "horizon": 3.0}}
    assert (same.omega_load == drivetune.simulate(problem, S1_GAINS).omega_load).all()


@pytest.mark.parametrize(
    ("arguments", "argument"),
    [
        ({"gains": None}, "gains"),
        ({"gains": [30.0, 155.0, 0.17, 0.0005]}, "gains"),
        ({"t2_scales": 2.0}, "t2_scale"),
        ({"t2_scales": "1"}, "t2_scale"),
        ({"scenario": [1]}, "scenario"),
    ],
)
def test_simulate_names_an_argument_of_the_wrong_type(
    arguments: dict[str, Any], argument: str
) -> None:
    call = {"gains": S1_GAINS, **arguments}
    gains = call.pop("gains")
    with pytest.raises(FieldError) as refused:
        drivetune.simulate({"structure": 1}, gains, **call)
    assert_one_line_naming(refused.value, argument)


def test_export_and_compare_name_an_argument_of_the_wrong_type() -> None:
    with pytest.raises(FieldError) as refused:
        drivetune.export(None, problem={"structure": 1})  # type: ignore[arg-type]
    assert_one_line_naming(refused.value, "source")
    result = drivetune.tune({"structure": 1}, runs=2, budget=60, progress=False)
    with pytest.raises(FieldError) as refused:
        drivetune.compare(result, 5)  # type: ignore[arg-type]
    assert_one_line_naming(refused.value, "results")
    with pytest.raises(FieldError) as refused:
        drivetune.compare(result, result, tolerance="a")  # type: ignore[arg-type]
    assert_one_line_naming(refused.value, "tolerance")
