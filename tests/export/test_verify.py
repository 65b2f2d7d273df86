"""The exports in closed loop with the engine's exact plant agree with the engine's own loop.

Every C test compiles with the machine's ``cc`` (gcc 12 in CI) and the strict flags of
:data:`drivetune.export.verify.COMPILE_FLAGS`; a missing compiler fails them — the C export's
correctness is the point of the feature.
"""

from __future__ import annotations

import ctypes
import shutil
from dataclasses import replace

import numpy as np
import pytest

from drivetune.engine import Problem
from drivetune.engine.paper import TABLE1
from drivetune.engine.simulation import scenario_signals
from drivetune.export import describe_controller, render
from drivetune.export.verify import (
    DOUBLE_TOLERANCE,
    FLOAT_TOLERANCE,
    REQUIRED_FLAGS,
    CController,
    VerificationError,
    build_shared_library,
    closed_loop,
    compile_object,
    load_python,
    plant_step_matrices,
    verify,
)
from testsupport.export_cases import CASES, NOISE_SEED, NOISE_SIGMA, RUN5

TABLE_RUN10 = TABLE1[3][9]
ALL = (("c", "double"), ("c", "float"), ("python", "double"))


@pytest.fixture(autouse=True)
def _require_cc() -> None:
    if shutil.which("cc") is None:
        pytest.fail("cc is required: the C export is compiled and run by these tests")


@pytest.mark.parametrize("sigma", [0.0, NOISE_SIGMA], ids=["no noise", "noise"])
@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_exports_agree_with_the_engine_at_both_inertias(case, sigma) -> None:
    d = describe_controller(case.structure, case.gains, problem=case.problem())
    result = verify(d, implementations=ALL, noise_sigma=sigma, noise_seed=NOISE_SEED)
    assert {(a.implementation, a.real, a.t2_scale) for a in result.agreements} == {
        (kind, real, scale) for kind, real in ALL for scale in (1.0, 3.6)
    }
    for a in result.agreements:
        bound = FLOAT_TOLERANCE if a.real == "float" else DOUBLE_TOLERANCE
        assert a.worst <= bound, (a.implementation, a.real, a.t2_scale, a.max_abs)
        assert set(a.max_abs) == {"w1", "w2", "me", "ms"}
    assert result.passed


def test_double_c_and_python_exports_are_bitwise_identical(tmp_path) -> None:
    d = describe_controller(3, TABLE_RUN10, problem=Problem(structure=3, delay="transport"))
    scenario = replace(d.problem.scenario, noise_sigma=NOISE_SIGMA, noise_seed=1)
    wref, load, noise = scenario_signals(scenario, 1)
    phi, gam = plant_step_matrices(d, 1.0)
    c = CController(ctypes.CDLL(str(build_shared_library(render(d, "c"), tmp_path))), "double")
    py = load_python(render(d, "python")["drivetune_ctrl.py"])
    from_c = closed_loop(c.step, c.new_state(), phi, gam, wref, load, noise[0])
    from_py = closed_loop(py.step, py.init(), phi, gam, wref, load, noise[0])
    for name in ("w1", "w2", "me", "ms"):
        assert np.array_equal(from_c[name], from_py[name]), name


def test_the_loop_is_not_trivially_quiet() -> None:
    """The compared signals move: speeds reach the reference, the load step shows in ms, and at
    3.6·T2n the torque rides the clamp."""
    d = describe_controller(1, RUN5[1])
    scenario = d.problem.scenario
    wref, load, noise = scenario_signals(scenario, 1)
    py = load_python(render(d, "python")["drivetune_ctrl.py"])
    out = closed_loop(py.step, py.init(), *plant_step_matrices(d, 1.0), wref, load, noise[0])
    assert out["w2"][-1] == pytest.approx(1.0, abs=0.01)
    assert out["ms"][-1] == pytest.approx(1.0, abs=0.01)
    assert out["me"].max() > 1.0
    robust = closed_loop(py.step, py.init(), *plant_step_matrices(d, 3.6), wref, load, noise[0])
    assert (robust["me"] == 3.0).sum() > 100  # the clamp is part of what is compared


@pytest.mark.parametrize("change", [{"kp": 30.0 * 1.001}, {"delay_steps": 161}])
def test_verification_catches_a_wrong_controller(change) -> None:
    d = describe_controller(3, TABLE_RUN10, problem=Problem(structure=3, delay="transport"))
    d = replace(d, **change)
    result = verify(d, implementations=(("c", "double"), ("python", "double")))
    assert not result.passed
    assert all(a.worst > 1e-6 for a in result.agreements)


def test_another_sample_time_still_agrees() -> None:
    d = describe_controller(3, RUN5[3], Ts=0.25e-3)
    result = verify(d, implementations=(("c", "double"), ("c", "float")))
    assert result.passed, result.lines()


def test_the_c_export_compiles_with_exactly_the_required_flags(tmp_path) -> None:
    for case in CASES:
        d = describe_controller(case.structure, case.gains, problem=case.problem())
        for real in ("double", "float"):
            folder = tmp_path / f"{case.name.replace(' ', '_')}-{real}"
            folder.mkdir()
            for name, text in render(d, "c", real).items():
                (folder / name).write_text(text)
            obj = compile_object(folder / "drivetune_ctrl.c", folder / "drivetune_ctrl.o",
                                 flags=REQUIRED_FLAGS)  # fmt: skip
            assert obj.stat().st_size > 0


def test_a_compile_error_is_reported_with_the_compiler_output(tmp_path) -> None:
    source = tmp_path / "broken.c"
    source.write_text("int f(void) { return 1.5; }\n")
    with pytest.raises(VerificationError, match="broken.c: does not compile"):
        compile_object(source, tmp_path / "broken.o")


def test_a_missing_compiler_is_one_clear_error() -> None:
    d = describe_controller(1, RUN5[1])
    with pytest.raises(VerificationError, match="cc: no C compiler 'no-such-cc-here'"):
        verify(d, implementations=(("c", "double"),), cc="no-such-cc-here")
