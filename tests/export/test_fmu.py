"""The controller as an FMI 2.0 co-simulation FMU: validated by fmpy, built from its sources by
fmpy, stepped in closed loop with the engine's exact plant as an FMI master would."""

from __future__ import annotations

import ctypes
import io
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from drivetune.export import FMU_FILE, describe_controller, fmu_archive, render
from drivetune.export.fmi import CoSimulation, FmuError, build_binary, fmi_headers, validate
from drivetune.export.verify import (
    COMPILE_FLAGS,
    DOUBLE_TOLERANCE,
    REQUIRED_FLAGS,
    compile_object,
    verify,
)
from tests.helpers.cli import run_cli
from testsupport.export_cases import CASES, NOISE_SEED, NOISE_SIGMA

IDS = [case.name for case in CASES]


def _description(case):
    return describe_controller(case.structure, case.gains, problem=case.problem())


def _write(tmp_path: Path, case) -> Path:
    path = tmp_path / FMU_FILE
    path.write_bytes(fmu_archive(_description(case)))
    return path


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_model_description_validates_and_documents_the_parameters(case, tmp_path: Path) -> None:
    d = _description(case)
    path = _write(tmp_path, case)
    assert validate(path) == []
    md = read_model_description(str(path))
    assert md.fmiVersion == "2.0" and md.coSimulation.modelIdentifier == "drivetune_ctrl"
    assert md.modelExchange is None and float(md.defaultExperiment.stepSize) == d.Ts
    variables = {v.name: v for v in md.modelVariables}
    assert [(v.name, v.causality) for v in md.modelVariables[:3]] == [
        ("w1_measured", "input"),
        ("w_ref", "input"),
        ("torque", "output"),
    ]
    assert [u.variable.name for u in md.outputs] == ["torque"]
    assert {v.name for v in md.outputs[0].dependencies} == {"w1_measured", "w_ref"}
    expected = {"Ts": d.Ts, "Tn": d.kp / d.ki, "torque_limit": d.torque_limit, **d.gain_dict}
    expected |= {"observer_xi": d.observer.xi, "observer_omega": d.observer.omega}
    expected |= {"observer_T1": d.observer.T1}
    expected |= {f"observer_q{i}": q for i, q in enumerate(d.observer.q, start=1)}
    for name, value in expected.items():
        variable = variables[name]
        assert variable.causality == "calculatedParameter" and variable.description
        assert float(variable.start) == value, name  # the exact double
    assert variables["pi_discretisation"].start == "backward_euler_velocity_form"
    assert variables["observer_discretisation"].start == d.observer.discretisation
    if d.feedback == "lag":
        assert float(variables["lag_a"].start) == d.lag_coefficient
    if d.feedback == "transport":
        assert int(variables["delay_steps"].start) == d.delay_steps
    assert variables["Ts"].unit == "s" and variables["observer_omega"].unit == "1/s"


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_fmu_in_closed_loop_agrees_with_the_engine_and_the_c_export(case) -> None:
    d = _description(case)
    for noise in (0.0, NOISE_SIGMA):
        result = verify(
            d,
            implementations=(("fmu", "double"), ("c", "double")),
            noise_sigma=noise,
            noise_seed=NOISE_SEED,
        )
        fmu = [a for a in result.agreements if a.implementation == "fmu"]
        c = [a for a in result.agreements if a.implementation == "c"]
        assert len(fmu) == len(d.problem.inertia) == 2
        assert all(a.passed and a.worst <= DOUBLE_TOLERANCE for a in fmu), result.lines()
        # the FMU wraps the C export unchanged: the same arithmetic, the same numbers
        assert [a.max_abs for a in fmu] == [a.max_abs for a in c]


def test_sources_compile_with_the_strict_flags(tmp_path: Path) -> None:
    files = render(_description(CASES[4]), "fmu")  # the transport delay: the largest state
    for name, text in files.items():
        (tmp_path / Path(name).name).write_text(text)
    for flags in (REQUIRED_FLAGS, COMPILE_FLAGS):
        for source in ("drivetune_ctrl.c", "drivetune_ctrl_fmi2.c"):
            compile_object(
                tmp_path / source,
                tmp_path / "out.o",
                flags=(*flags, f"-I{tmp_path}", f"-I{fmi_headers()}"),
            )


def test_same_controller_same_bytes_and_guid(tmp_path: Path) -> None:
    first = fmu_archive(_description(CASES[0]))
    assert first == fmu_archive(_description(CASES[0]))
    with zipfile.ZipFile(io.BytesIO(first)) as archive:
        assert archive.namelist() == [
            "modelDescription.xml",
            "sources/drivetune_ctrl.h",
            "sources/drivetune_ctrl.c",
            "sources/drivetune_ctrl_fmi2.c",
        ]
    guids = []
    for i, case in enumerate(CASES[:2]):
        path = tmp_path / f"{i}.fmu"
        path.write_bytes(fmu_archive(_description(case)))
        guids.append(read_model_description(str(path)).guid)
    assert guids[0] != guids[1] and guids[0].startswith("{")


def test_the_fmu_refuses_a_wrong_step_a_parameter_write_and_a_wrong_guid(tmp_path: Path) -> None:
    d = _description(CASES[0])
    unzipdir = build_binary(_write(tmp_path, CASES[0]), tmp_path)
    instance = CoSimulation(unzipdir, "refusals")
    try:
        kp = instance.reference("kp", "test")
        assert instance.get([kp]) == [d.kp]
        with pytest.raises(Exception, match="fmi2SetReal"):
            instance.set([kp], [1.0])
        with pytest.raises(Exception, match="fmi2DoStep"):
            instance.do_step(0.0, 2 * d.Ts)
        instance.set([0, 1], [0.0, 1.0])
        (first,) = instance.get([2])
        assert instance.get([2]) == [first]  # reading again does not step the controller
        instance.do_step(0.0, d.Ts)
        (second,) = instance.get([2])
        assert first > 0.0 and second > first  # the integrator moved on by one sample
        with pytest.raises(FmuError, match="no Real variable 'nope'"):
            instance.reference("nope", "test")
    finally:
        instance.close()
    library = ctypes.CDLL(str(unzipdir / "binaries" / "linux64" / "drivetune_ctrl.so"))
    library.fmi2Instantiate.restype = ctypes.c_void_p
    callbacks = (ctypes.c_void_p * 5)()  # no allocator: instantiation must refuse, not crash
    assert library.fmi2Instantiate(b"x", 1, b"{wrong}", b"", callbacks, 0, 0) is None


@pytest.mark.slow
def test_cli_exports_and_verifies_an_fmu(capsys, tmp_path: Path) -> None:
    gains = ",".join(f"{k}={v!r}" for k, v in CASES[3].gains.items())
    code, out, _ = run_cli(
        capsys, "export", "--structure", "3", "--gains", gains, "--format", "fmu", "--verify",
        "--out", str(tmp_path),
    )  # fmt: skip
    assert code == 0, out
    assert (tmp_path / FMU_FILE).is_file() and "verification passed" in out
    assert out.count("fmu double at T2") == 4  # two inertias, without and with noise
    assert validate(tmp_path / FMU_FILE) == []
    code, _, err = run_cli(
        capsys, "export", "--structure", "3", "--gains", gains, "--format", "fmu", "--float",
        "float", "--out", str(tmp_path),
    )  # fmt: skip
    assert code == 2 and "double" in err and len(err.strip().splitlines()) == 1


def test_every_export_carries_ts_tn_and_the_discretisation() -> None:
    d = _description(CASES[0])
    tn = d.kp / d.ki
    doc = __import__("json").loads(render(d, "json")["drivetune_ctrl.json"])
    assert doc["integral_time"]["value"] == tn and doc["sample_time"]["value"] == d.Ts
    assert doc["discretisation"] == {
        "pi": "backward_euler_velocity_form",
        "pi_meaning": doc["discretisation"]["pi_meaning"],
        "observer": "zoh",
    }
    header = render(d, "c")["drivetune_ctrl.h"]
    assert f"#define DRIVETUNE_CTRL_TN {tn!r}" in header
    assert '#define DRIVETUNE_CTRL_PI_DISCRETISATION "backward_euler_velocity_form"' in header
    assert '#define DRIVETUNE_CTRL_OBSERVER_DISCRETISATION "zoh"' in header
    namespace: dict = {}
    exec(render(d, "python")["drivetune_ctrl.py"], namespace)  # generated code
    assert (namespace["TS"], namespace["TN"]) == (d.Ts, tn)
    assert namespace["PI_DISCRETISATION"] == "backward_euler_velocity_form"
    for text in (header, render(d, "python")["drivetune_ctrl.py"]):
        assert f"Tn = kp/ki = {tn!r} s" in text
    no_integral = describe_controller(1, {**CASES[0].gains, "ki": 0.0})
    assert no_integral.integral_time is None
    assert "DRIVETUNE_CTRL_TN" not in render(no_integral, "c")["drivetune_ctrl.h"]
