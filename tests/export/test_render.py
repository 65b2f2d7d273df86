"""The JSON, C and Python renderings: complete, exact, self-contained."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from drivetune.engine import Problem
from drivetune.engine.paper import TABLE1
from drivetune.export import CITATION, ExportError, describe_controller, render
from drivetune.export.numbers import c_literal
from drivetune.export.verify import load_python
from testsupport.export_cases import CASES, RUN5


def _transport():
    return describe_controller(3, TABLE1[3][9], problem=Problem(structure=3, delay="transport"))


def test_json_names_every_coefficient_with_its_unit_and_round_trips_exactly() -> None:
    d = describe_controller(3, RUN5[3], source={"study": 2, "run": 5})
    doc = json.loads(render(d, "json")["drivetune_ctrl.json"])
    assert doc["format"] == "drivetune-controller" and doc["structure"] == 3
    assert doc["sample_time"] == {
        "value": 0.5e-3,
        "unit": "s",
        "meaning": doc["sample_time"]["meaning"],
    }
    assert doc["gains"]["td"]["unit"] == "s" and doc["gains"]["ki"]["unit"] == "1/s"
    controller = doc["controller"]
    assert controller["lag_coefficient"]["value"] == d.lag_coefficient  # exact double
    assert controller["torque_limit"]["value"] == 3.0
    assert {k: v["value"] for k, v in controller["coefficients"].items()} == {
        "kp": d.kp, "ki": d.ki, "k1": d.k1, "k4": d.k4, "k7": d.k7
    }  # fmt: skip
    observer = doc["observer"]
    assert np.array_equal(np.array(observer["phi"]), np.array(d.observer.phi))
    assert np.array_equal(np.array(observer["gamma"]), np.array(d.observer.gamma))
    assert observer["discretisation"] == "zoh" and observer["omega"]["unit"] == "1/s"
    assert [s["name"] for s in doc["state"]] == ["observer", "torque", "y_prev", "lag"]
    assert all(s["initial"] == 0.0 and s["unit"] for s in doc["state"])
    assert doc["order_of_operations"] == list(d.operations)
    assert doc["problem"] == Problem(structure=3).to_dict()
    assert doc["problem_hash"] == Problem(structure=3).problem_hash()
    assert doc["source"] == {"study": "2", "run": "5"}
    assert doc["citation"] == CITATION


def test_json_of_a_transport_delay_gives_its_length() -> None:
    doc = json.loads(render(_transport(), "json")["drivetune_ctrl.json"])
    assert doc["controller"]["delay_steps"] == {
        "value": 160, "unit": "samples", "meaning": "d = round(td/Ts)"
    }  # fmt: skip
    assert "lag_coefficient" not in doc["controller"]


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_c_is_ascii_allocation_free_and_has_no_libm(case, real) -> None:
    d = describe_controller(case.structure, case.gains, problem=case.problem())
    files = render(d, "c", real)
    assert set(files) == {"drivetune_ctrl.h", "drivetune_ctrl.c"}
    header, source = files["drivetune_ctrl.h"], files["drivetune_ctrl.c"]
    for text in (header, source):
        assert text.isascii()
        assert not re.search(r"\b(malloc|calloc|realloc|free|alloca)\b", text)
        assert "#include <" not in text  # no libm, no libc
        assert "How to cite" in text and "10.3390/en19010032" in text
        assert d.problem_hash in text
    assert f"typedef {real} drivetune_real;" in header
    assert "void drivetune_ctrl_init(drivetune_ctrl_state *state);" in header
    assert "drivetune_real drivetune_ctrl_step(drivetune_ctrl_state *state" in header
    assert f"static const drivetune_real KP = {c_literal(d.kp, real)};" in source
    assert "static const drivetune_real PHI[4][4]" in source
    literals = re.findall(r"static const drivetune_real \w+ = ([^;]+);", source)
    assert literals and all(lit.endswith("f") == (real == "float") for lit in literals)
    if case.delay == "transport":
        assert "delay_line[DRIVETUNE_CTRL_DELAY_LEN]" in header


def test_float_literals_parse_to_the_nearest_float32() -> None:
    for value in (0.5e-3, 155.1082, -0.0145, 6082.04534639994, 1.2487717106444888e-07):
        literal = c_literal(value, "float")
        assert literal.endswith("f")
        assert np.float32(literal[:-1]) == np.float32(value)
        assert float(c_literal(value, "double")) == value


def test_python_export_is_dependency_free_and_steps() -> None:
    d = describe_controller(1, RUN5[1])
    source = render(d, "python")["drivetune_ctrl.py"]
    imports = [line for line in source.splitlines() if line.startswith(("import ", "from "))]
    assert imports == []
    module = load_python(source)
    state = module.init()
    torque = module.step(state, 0.0, 1.0)
    assert torque == pytest.approx(0.5e-3 * 155.1082)  # ki·Ts·(wr − 0): the first increment
    assert state.torque == torque and state.y_prev == 0.0


def test_python_export_clamps_the_torque() -> None:
    module = load_python(render(describe_controller(1, RUN5[1]), "python")["drivetune_ctrl.py"])
    state = module.init()
    assert module.step(state, -1.0, 1.0) == 3.0  # kp·(0 − (−1)) = 30 p.u. asked: clamped
    assert module.step(state, 2.0, 0.0) == -3.0


def test_unknown_format_or_arithmetic_raise() -> None:
    d = describe_controller(1, RUN5[1])
    with pytest.raises(ExportError, match="format: must be one of json, c, python"):
        render(d, "rust")
    with pytest.raises(ExportError, match="float: must be 'float' or 'double'"):
        render(d, "c", "half")
