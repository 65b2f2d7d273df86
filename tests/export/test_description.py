"""The controller description takes every coefficient from the engine and refuses what a drive
cannot run."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from drivetune.engine import Observer, Problem
from drivetune.engine.discretize import discrete_observer, euler, observer_matrices
from drivetune.export import ExportError, describe_controller
from testsupport.export_cases import RUN5


def test_structure_1_coefficients_are_the_gains_and_the_engines_zoh_observer() -> None:
    d = describe_controller(1, RUN5[1])
    assert (d.kp, d.ki, d.k1, d.k4, d.k7) == (30.0, 155.1082, 0.1748, 0.00057, 0.0)
    assert d.feedback == "none" and d.lag_coefficient is None and d.delay_steps is None
    phi, gamma = discrete_observer(0.203, Observer(), 0.5e-3)
    assert np.array_equal(np.array(d.observer.phi), phi)
    assert np.array_equal(np.array(d.observer.gamma), gamma)
    assert d.observer.discretisation == "zoh"
    assert d.observer.q == pytest.approx((73.08, 9865.8, 591948.0, 13318830.0))
    assert d.torque_limit == 3.0 and d.Ts == d.tuned_Ts == 0.5e-3
    assert d.problem_hash == Problem(structure=1).problem_hash()
    assert d.problem == Problem(structure=1)


def test_structure_3_lag_coefficient_and_transport_delay_length() -> None:
    lag = describe_controller(3, RUN5[3])
    assert lag.feedback == "lag" and lag.k4 == 0.0 and lag.k7 == 0.0015
    assert lag.lag_coefficient == math.exp(-0.5e-3 / 0.203)
    transport = describe_controller(
        3, {**RUN5[3], "td": 0.08}, problem=Problem(structure=3, delay="transport")
    )
    assert transport.feedback == "transport" and transport.lag_coefficient is None
    assert transport.delay_steps == 160 and transport.delay_length == 161
    names = [s.name for s in transport.state]
    assert names == ["observer", "torque", "y_prev", "delay_line", "delay_head"]
    assert transport.state[3].size == 161
    assert "mod 161" in transport.operations[2]


def test_structure_2_feeds_dms_directly() -> None:
    d = describe_controller(2, {"kp": 11.0, "ki": 120.0, "k1": -0.3, "k7": 0.0013})
    assert d.feedback == "direct" and d.k7 == 0.0013 and d.k4 == 0.0
    assert [s.name for s in d.state] == ["observer", "torque", "y_prev"]


def test_another_sample_time_rederives_every_coefficient() -> None:
    d = describe_controller(3, RUN5[3], Ts=1e-4)
    assert d.Ts == 1e-4 and d.tuned_Ts == 0.5e-3
    assert d.lag_coefficient == math.exp(-1e-4 / 0.203)
    phi, _ = discrete_observer(0.203, Observer(), 1e-4)
    assert np.array_equal(np.array(d.observer.phi), phi)


def test_euler_observer_when_asked_and_when_the_problem_says_so() -> None:
    A, B = observer_matrices(0.203, Observer())
    phi, gamma = euler(A, B, 0.5e-3)
    asked = describe_controller(1, RUN5[1], observer="euler")
    assert asked.observer.discretisation == "euler"
    assert np.array_equal(np.array(asked.observer.phi), phi)
    assert np.array_equal(np.array(asked.observer.gamma), gamma)
    problem = Problem(structure=1, observer=Observer(discretisation="euler"))
    assert describe_controller(1, RUN5[1], problem=problem).observer.discretisation == "euler"


def test_state_starts_at_zero_and_operations_follow_model_section_4() -> None:
    d = describe_controller(3, RUN5[3])
    assert all(s.initial == 0.0 for s in d.state)
    ops = d.operations
    assert ops[0].startswith("read w1m")
    assert "lag = a*lag + (1 - a)*dms" in ops[2]
    assert ops[3].startswith("torque = clamp(torque + Ts*(ki*(wr - y) - k1*dms)")
    assert ops[-1].startswith("observer = phi*observer + gamma*[torque, w1m]")
    assert all(op.isascii() for op in ops)


def test_source_is_recorded_and_the_problem_json_is_canonical() -> None:
    d = describe_controller(1, RUN5[1], source={"study": 4, "run": 5})
    assert dict(d.source) == {"study": "4", "run": "5"}
    assert json.loads(d.problem_json) == Problem(structure=1).to_dict()


@pytest.mark.parametrize(
    ("structure", "gains", "kwargs", "message"),
    [
        (1, {"kp": 30.0}, {}, "ki: missing gain"),
        (1, {**RUN5[1], "k7": 0.1}, {}, "k7: unknown gain"),
        (1, {**RUN5[1], "kp": -1.0}, {}, "kp: must lie in"),
        (1, RUN5[1], {"problem": Problem(structure=3)}, "structure: the gains are for Structure 1"),
        (1, RUN5[1], {"problem": Problem(structure=1, ideal_feedback=True)}, "ideal_feedback"),
        (1, RUN5[1], {"Ts": 0.0}, "ts: must lie in [1e-06, 0.1], got 0.0 (the engine's"),
        (1, RUN5[1], {"Ts": float("nan")}, "ts: must be finite"),
        (1, RUN5[1], {"Ts": 0.5}, "ts: must lie in [1e-06, 0.1], got 0.5 (the engine's"),
        (1, RUN5[1], {"Ts": 5e-324}, "ts: must lie in [1e-06, 0.1], got 5e-324 (the engine's"),
        (1, RUN5[1], {"observer": "tustin"}, "observer: must be 'zoh' or 'euler'"),
        (
            3,
            {**RUN5[3], "td": 10.0},
            {"problem": Problem(structure=3, delay="transport"), "Ts": 1e-6},
            "td: a transport delay of 10000000 samples",
        ),
    ],
)
def test_bad_requests_raise_naming_the_field(structure, gains, kwargs, message) -> None:
    with pytest.raises(ExportError, match=re.escape(message)):
        describe_controller(structure, gains, **kwargs)
