"""The simulated bench against the engine (ideal drive) and against closed forms (each effect).

The bench integrates the drive with solve_ivp and runs the exported Python controller; the engine
steps the same ideal loop exactly with matrix exponentials. They are separate implementations, so
agreement at 1e-6 p.u. checks both. Each imperfection is checked in open loop (a controller that
returns a fixed torque sequence) against what the equations of MODEL.md section 13 give in closed
form or through scipy.signal's exact linear simulation.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from scipy import signal

from drivetune.engine.parameters import Scenario
from drivetune.engine.simulation import simulate
from drivetune.export.description import describe_controller
from drivetune.export.render_python import render_python
from drivetune.testbench import (
    BenchDrive,
    Experiment,
    TestbenchError,
    load_controller,
    run_experiment,
)

OPTIMUM_S1 = {"kp": 30.0, "ki": 146.1, "k1": 0.3229, "k4": 0.01129}


class FixedTorque:
    """An open-loop 'controller': the torque ``command(k)`` at sample k, whatever it measures."""

    def __init__(self, command: Any) -> None:
        self.command = command
        self.seen: list[float] = []

    def init(self) -> list[int]:
        return [0]

    def step(self, state: list[int], w1_measured: float, w_ref: float) -> float:
        self.seen.append(w1_measured)
        k = state[0]
        state[0] += 1
        return float(self.command(k))


def _exported(structure: int, gains: dict[str, float]) -> Any:
    description = describe_controller(structure, gains)
    return load_controller(render_python(description)["drivetune_ctrl.py"])


@pytest.mark.slow
def test_an_ideal_bench_reproduces_the_engines_loop() -> None:
    scenario = Scenario(horizon=1.5, load_time=0.75)
    engine = simulate(1, OPTIMUM_S1, scenario=scenario)
    bench = run_experiment(
        BenchDrive(),
        _exported(1, OPTIMUM_S1),
        Experiment(Ts=scenario.Ts, horizon=1.5, wref=1.0, load=1.0, load_time=0.75),
    )
    pairs = {
        "w1": (bench.w1, engine.omega_motor[0]),
        "w2": (bench.w2, engine.omega_load[0]),
        "me": (bench.me, engine.torque_motor[0]),
        "ms": (bench.truth["ms"], engine.torque_shaft[0]),
    }
    for name, (ours, theirs) in pairs.items():
        assert np.max(np.abs(ours - theirs)) < 1e-6, name
    assert np.array_equal(bench.me, bench.truth["me"])  # no lag, no delay: applied = command


def test_a_computation_delay_applies_the_command_d_samples_later() -> None:
    commands = [0.5, -0.25, 1.0, 2.0, 0.1, 0.0, 0.3, -1.0, 0.7, 0.2, 0.4, 0.9]
    controller = FixedTorque(lambda k: commands[k])
    drive = BenchDrive(delay_samples=3)
    run = run_experiment(drive, controller, Experiment(Ts=1e-3, horizon=0.012, load=0.0))
    assert run.me.tolist() == commands
    assert run.truth["me"].tolist() == [0.0, 0.0, 0.0, *commands[:-3]]


def test_the_inverter_clamps_the_applied_torque() -> None:
    run = run_experiment(
        BenchDrive(torque_limit=1.5),
        FixedTorque(lambda k: 4.0 if k % 2 else -4.0),
        Experiment(Ts=1e-3, horizon=0.01, load=0.0),
    )
    assert set(run.truth["me"].tolist()) == {-1.5, 1.5}


def test_the_current_loop_lag_is_first_order() -> None:
    Ti, Ts = 0.8e-3, 0.5e-3
    run = run_experiment(
        BenchDrive(Ti=Ti), FixedTorque(lambda k: 1.0), Experiment(Ts=Ts, horizon=0.01, load=0.0)
    )
    expected = 1.0 - np.exp(-run.t / Ti)
    assert np.max(np.abs(run.truth["me"] - expected)) < 1e-9


def test_damping_and_viscous_friction_match_the_exact_linear_model() -> None:
    drive = BenchDrive(Dc=0.05, b1=0.3, b2=0.6)
    Ts, horizon, u = 0.5e-3, 0.4, 1.0
    run = run_experiment(
        drive, FixedTorque(lambda k: u), Experiment(Ts=Ts, horizon=horizon, load=0.0)
    )
    T1, T2, Tc, Dc, b1, b2 = drive.T1, drive.T2, drive.Tc, drive.Dc, drive.b1, drive.b2
    A = np.array(
        [
            [-(Dc + b1) / T1, Dc / T1, -1.0 / T1],
            [Dc / T2, -(Dc + b2) / T2, 1.0 / T2],
            [1.0 / Tc, -1.0 / Tc, 0.0],
        ]
    )
    B = np.array([[1.0 / T1], [0.0], [0.0]])
    system = signal.StateSpace(A, B, np.eye(3), np.zeros((3, 1)))
    _, y, _ = signal.lsim(system, U=np.full(run.t.size, u), T=run.t, interp=False)
    for column, name in enumerate(("w1", "w2", "ms")):
        assert np.max(np.abs(run.truth[name] - y[:, column])) < 1e-6, name


def test_coulomb_friction_holds_a_small_torque_and_lets_a_large_one_accelerate() -> None:
    eps = 1e-3
    drive = BenchDrive(c1=0.2, c2=0.1, friction_width=eps)
    experiment = Experiment(Ts=0.5e-3, horizon=0.3, load=0.0)
    held = run_experiment(drive, FixedTorque(lambda k: 0.15), experiment)
    # below the breakaway torque 0.3 the drive creeps at about eps·atanh(0.15/0.3) = 0.55·eps
    assert np.max(np.abs(held.truth["w1"])) < 2 * eps
    u = 1.3
    moving = run_experiment(drive, FixedTorque(lambda k: u), experiment)
    # above it, the momentum T1·w1 + T2·w2 grows at u − c1·tanh(w1/ε) − c2·tanh(w2/ε), which is
    # u − c1 − c2 once both speeds exceed ε (within milliseconds), and never less
    momentum = drive.T1 * moving.truth["w1"] + drive.T2 * moving.truth["w2"]
    floor = (u - drive.c1 - drive.c2) * moving.t
    assert np.all(momentum >= floor - 1e-9)
    assert np.max(momentum - floor) < 2e-3


def test_encoders_measure_quantised_position_differences() -> None:
    drive = BenchDrive(encoder_pulses=36_000, rated_speed=314.16)
    q = drive.encoder_step
    assert q == pytest.approx(2 * math.pi / (36_000 * 314.16))
    Ts = 0.5e-3
    run = run_experiment(
        drive, FixedTorque(lambda k: 1.0), Experiment(Ts=Ts, horizon=0.2, load=0.0)
    )
    for measured, theta in ((run.w1, run.truth["theta1"]), (run.w2, run.truth["theta2"])):
        counts = np.cumsum(measured) * Ts / q
        assert np.allclose(counts, np.round(counts), rtol=0, atol=1e-6)  # whole pulses only
        assert np.all(np.abs(np.round(counts) * q - theta) < q)  # ⌊θ/q⌋·q, within one pulse
        assert np.all(np.round(counts) * q <= theta + 1e-12)
    assert run.w1.max() > 0.3  # it moved: the checks above saw many pulses


def test_noise_comes_from_the_generator_only() -> None:
    drive = BenchDrive(noise_sigma=0.002)
    experiment = Experiment(Ts=1e-3, horizon=0.05, load=0.0)
    first = run_experiment(
        drive, FixedTorque(lambda k: 0.0), experiment, rng=np.random.default_rng(7)
    )
    again = run_experiment(
        drive, FixedTorque(lambda k: 0.0), experiment, rng=np.random.default_rng(7)
    )
    assert np.array_equal(first.w1, again.w1) and np.array_equal(first.w2, again.w2)
    assert 0.001 < float(np.std(first.w1)) < 0.003
    with pytest.raises(TestbenchError, match="rng"):
        run_experiment(drive, FixedTorque(lambda k: 0.0), experiment)


def test_a_sampled_reference_reaches_the_controller() -> None:
    wref = [0.1 * k for k in range(20)]
    seen: list[float] = []

    class Echo(FixedTorque):
        def step(self, state: list[int], w1_measured: float, w_ref: float) -> float:
            seen.append(w_ref)
            return 0.0

    run_experiment(BenchDrive(), Echo(None), Experiment(Ts=1e-3, horizon=0.02, wref=wref, load=0.0))
    assert seen == pytest.approx(wref)


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"T1": -1.0}, "T1"),
        ({"c1": "0.1"}, "c1"),
        ({"T2": 10**400}, "T2"),
        ({"delay_samples": 1.5}, "delay_samples"),
        ({"encoder_pulses": 0}, "encoder_pulses"),
        ({"stiffness": 1.0}, "stiffness"),
    ],
)
def test_a_bad_bench_file_names_its_field(data: dict[str, Any], field: str) -> None:
    with pytest.raises(TestbenchError) as caught:
        BenchDrive.from_dict(data)
    assert caught.value.field == field


def test_a_bad_experiment_names_its_field() -> None:
    with pytest.raises(TestbenchError, match="wref: one value per sample needs 20 values"):
        Experiment.from_dict({"Ts": 1e-3, "horizon": 0.02, "wref": [1.0, 2.0]})
    with pytest.raises(TestbenchError) as caught:
        Experiment.from_dict({"Ts": 1e-3, "horizon": 0.02, "noise": 1})
    assert caught.value.field == "experiment.noise"
    with pytest.raises(TestbenchError, match="controller: the module has no step"):
        load_controller("def init():\n    return None\n")


@pytest.mark.parametrize("load_time", [0.1995, 0.2, 0.25, 100.0])  # 0.1995: after the last sample
def test_a_load_step_that_never_acts_is_refused_naming_load_time(load_time: float) -> None:
    """A nonzero load from a time at or past the horizon never acts: refused, as a study's
    problem refuses it (``scenario.load_time``); with no load, load_time is not used."""
    with pytest.raises(TestbenchError) as refused:
        Experiment(Ts=1e-3, horizon=0.2, load=1.0, load_time=load_time)
    assert refused.value.field == "load_time" and "horizon" in str(refused.value)
    assert Experiment(Ts=1e-3, horizon=0.2, load=0.0, load_time=load_time).load == 0.0
