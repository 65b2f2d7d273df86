"""The exported controller with a plant FMU (``drivetune verify --plant-fmu``): a two-mass plant
FMU built from C reproduces the engine's loop; one with shaft backlash shows what it does."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from drivetune.export import describe_controller
from drivetune.export.errors import ExportError
from drivetune.export.fmi import validate
from drivetune.export.plant_fmu import PlantVariables, verify_plant_fmu
from drivetune.export.verify import DOUBLE_TOLERANCE, VerificationError
from tests.helpers.cli import run_cli
from testsupport.export_cases import CASES, NOISE_SIGMA
from testsupport.plant_fmus import plant_fmu, with_binary

S1_RUN5 = CASES[0]
GAINS = ",".join(f"{k}={v!r}" for k, v in S1_RUN5.gains.items())


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("plants")
    sources = {
        "exact": plant_fmu(root / "exact-src.fmu", "exact"),
        "backlash": plant_fmu(root / "backlash-src.fmu", "backlash"),
        "exact_heavy": plant_fmu(root / "heavy-src.fmu", "exact", t2_scale=3.6),
    }
    # built once, as modelling tools ship them; "exact_source" stays source-only
    built = {kind: with_binary(path, root / f"{kind}.fmu") for kind, path in sources.items()}
    return built | {"exact_source": sources["exact"]}


def _description(case=S1_RUN5):
    return describe_controller(case.structure, case.gains, problem=case.problem())


def test_the_test_plants_validate(fmus: dict[str, Path]) -> None:
    assert all(validate(path) == [] for path in fmus.values())


@pytest.mark.parametrize(
    ("controller", "plant"),
    [
        ("python", "exact"),
        ("python", "exact_source"),  # built by fmpy from its sources first
        pytest.param("fmu", "exact", marks=pytest.mark.slow),  # two FMUs co-simulated
    ],
)
@pytest.mark.parametrize("case", [CASES[0], CASES[3], CASES[4]], ids=lambda c: c.name)
def test_a_plant_fmu_of_the_engines_plant_reproduces_the_engine(
    fmus: dict[str, Path], controller: str, plant: str, case
) -> None:
    result = verify_plant_fmu(
        _description(case), fmus[plant], controller=controller, noise_sigma=NOISE_SIGMA
    )
    assert max(result.max_abs.values()) <= DOUBLE_TOLERANCE, result.lines()
    assert result.metrics_fmu.keys() == result.metrics_engine.keys()
    for name, engine in result.metrics_engine.items():
        got = result.metrics_fmu[name]
        assert (got is None) == (engine is None), name
        if engine is not None:
            assert got == pytest.approx(engine, rel=1e-9, abs=1e-12), name
    assert result.t.shape == result.fmu["w1"].shape == (4000,)


def test_the_engine_prediction_follows_the_inertia_asked_for(fmus: dict[str, Path]) -> None:
    heavy = verify_plant_fmu(_description(), fmus["exact_heavy"], t2_scale=3.6)
    assert max(heavy.max_abs.values()) <= DOUBLE_TOLERANCE
    mismatched = verify_plant_fmu(_description(), fmus["exact_heavy"], t2_scale=1.0)
    assert mismatched.max_abs["w2"] > 1e-3  # the FMU is the heavy drive, the engine is not


def test_backlash_changes_the_response_and_the_metrics(fmus: dict[str, Path]) -> None:
    d = _description()
    none = verify_plant_fmu(d, fmus["backlash"], parameters={"backlash": 0.0})
    assert max(none.max_abs.values()) < 1e-9  # RK4 of the same plant without backlash
    play = verify_plant_fmu(d, fmus["backlash"], parameters={"backlash": 0.002})
    assert play.max_abs["ms"] > 0.1 and play.max_abs["w2"] > 1e-2
    fmu, engine = play.metrics_fmu, play.metrics_engine
    assert fmu["rmse_tors"] > 1.2 * engine["rmse_tors"]
    assert fmu["peak_torque_shaft"] > engine["peak_torque_shaft"]
    assert fmu["peak_torque_motor"] <= play.torque_limit
    assert engine == none.metrics_engine  # the prediction does not depend on the FMU
    text = "\n".join(play.lines())
    assert "rmse_tors" in text and "torque limit +-3 p.u." in text
    assert "max |plant FMU - engine|" in text


@pytest.mark.slow
def test_cli_verify_prints_both_writes_the_responses_and_gates(
    capsys, tmp_path: Path, fmus: dict[str, Path]
) -> None:
    out_csv = tmp_path / "responses.csv"
    argv = ["verify", "--plant-fmu", str(fmus["backlash"]), "--structure", "1", "--gains", GAINS]
    code, out, _ = run_cli(capsys, *argv, "--plant-param", "backlash=0.002", "--csv", str(out_csv))
    assert code == 0, out
    assert out.splitlines()[1].split() == ["metric", "plant", "FMU", "engine"]
    with out_csv.open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 4000 and float(rows[0]["wref"]) == 1.0
    assert max(abs(float(r["ms_fmu"]) - float(r["ms_engine"])) for r in rows) > 0.1
    code, out, _ = run_cli(capsys, *argv, "--plant-param", "backlash=0.002", "--tolerance", "1e-6")
    assert code == 1 and "OUTSIDE the tolerance 1e-06 p.u." in out
    exact = ["verify", "--plant-fmu", str(fmus["exact"]), "--structure", "1", "--gains", GAINS]
    code, out, _ = run_cli(capsys, *exact, "--tolerance", "1e-12", "--controller", "c")
    assert code == 0 and "within the tolerance 1e-12 p.u." in out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--plant-vars", "torque=me"], "plant_vars: unknown role 'torque'"),
        (["--plant-vars", "w1=speed"], "plant_vars: the FMU has no Real variable 'speed'"),
        (["--plant-param", "stiffness=2"], "parameter: the FMU has no Real variable 'stiffness'"),
        (["--plant-param", "backlash"], "--plant-param"),
        (["--t2-scale", "0"], "--t2-scale"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(
    capsys, fmus: dict[str, Path], extra: list[str], message: str
) -> None:
    argv = ["verify", "--plant-fmu", str(fmus["backlash"]), "--structure", "1", "--gains", GAINS]
    code, _, err = run_cli(capsys, *argv, *extra)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err


def test_not_an_fmu_is_one_line(capsys, tmp_path: Path) -> None:
    junk = tmp_path / "plant.fmu"
    junk.write_text("not a zip")
    argv = ["verify", "--plant-fmu", str(junk), "--structure", "1", "--gains", GAINS]
    code, _, err = run_cli(capsys, *argv)
    assert code == 2 and "plant.fmu: not a readable FMU" in err
    code, _, err = run_cli(capsys, *argv[:2], str(tmp_path / "missing.fmu"), *argv[3:])
    assert code == 2 and "plant_fmu: no such file" in err


def test_api_errors_name_the_field(fmus: dict[str, Path]) -> None:
    with pytest.raises(ExportError, match="controller: must be one of"):
        verify_plant_fmu(_description(), fmus["exact"], controller="matlab")
    with pytest.raises(ExportError, match="plant_vars: expected role=name"):
        PlantVariables.parse("me")
    with pytest.raises(VerificationError, match="no Real variable 'torque'"):
        verify_plant_fmu(_description(), fmus["exact"], variables=PlantVariables(me="torque"))
    assert np.isfinite(verify_plant_fmu(_description(), fmus["exact"]).metrics_fmu["rmse_track"])
