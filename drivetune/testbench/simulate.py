"""One closed-loop experiment on the simulated bench: the drive in continuous time.

Per sample ``k`` (``t_k = k·Ts``), as a drive's speed-loop interrupt runs:

1. the encoders give the measured speeds: with ``N`` pulses per revolution, counts
   ``⌊θ(t_k)/q⌋`` of the positions ``θ = ∫ω dt`` and ``ω_meas[k] = (count[k] − count[k−1])·q/Ts``
   (MODEL.md section 13; the true speeds without encoders), plus Gaussian noise;
2. the controller steps on the measured motor speed and the reference, giving the torque
   reference ``me,cmd[k]``;
3. the current loop receives ``me,cmd[k − d]`` (a computation delay of ``d`` samples; 0 before
   the first) clamped to the inverter's limit, held until ``t_(k+1)``;
4. the mechanics, the current-loop lag and the positions are integrated from ``t_k`` to
   ``t_(k+1)`` by ``solve_ivp`` (DOP853, rtol 1e-10, atol 1e-12), split at the load step's
   instant when it falls inside the sample; each interval's first step tried is the previous
   one's step size (the error control then accepts or shrinks it).

What a bench records is what its sensors and its controller give — the measured speeds and the
torque reference — and those are :class:`Recording`'s traces. The true states, which a real
bench does not know (the shaft torque above all), are kept beside them in ``truth`` so that a
test can judge what the service could only estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from drivetune.testbench.controller import Controller
from drivetune.testbench.drive import BenchDrive, TestbenchError
from drivetune.testbench.experiment import Experiment

RTOL = 1e-10
ATOL = 1e-12


@dataclass(frozen=True)
class Recording:
    """The traces of one experiment, one value per sample (p.u.; ``t`` in s).

    ``w1`` and ``w2`` are the measured motor and load speeds, ``me`` the controller's torque
    reference; ``truth`` holds the true ``w1``, ``w2``, ``ms``, applied torque ``me`` and
    positions ``theta1``, ``theta2`` (p.u.·s) at the same instants.
    """

    t: np.ndarray
    w1: np.ndarray
    w2: np.ndarray
    me: np.ndarray
    truth: dict[str, np.ndarray]

    def traces(self) -> dict[str, list[float]]:
        """The recorded traces as a bench study's result body takes them."""
        return {name: getattr(self, name).tolist() for name in ("t", "w1", "w2", "me")}

    @property
    def true_torque_peak(self) -> float:
        """The largest applied torque |me| (p.u.)."""
        return float(np.max(np.abs(self.truth["me"])))

    @property
    def true_shaft_torque_peak(self) -> float:
        """The largest true shaft torque |ms| (p.u.), which a real bench can only estimate."""
        return float(np.max(np.abs(self.truth["ms"])))


def run_experiment(
    drive: BenchDrive,
    controller: Controller,
    experiment: Experiment,
    *,
    rng: np.random.Generator | None = None,
) -> Recording:
    """Run ``controller`` on ``drive`` through ``experiment`` from rest.

    ``rng`` draws the measurement noise (two values per sample, motor then load); it is required
    when the drive has noise, so that the same generator state gives the same traces.
    """
    if drive.noise_sigma > 0.0 and rng is None:
        raise TestbenchError("rng", "a drive with noise_sigma > 0 needs a numpy Generator")
    N, Ts = experiment.steps, experiment.Ts
    reference = experiment.reference()
    noise = (
        drive.noise_sigma * rng.standard_normal((N, 2))
        if rng is not None and drive.noise_sigma > 0.0
        else np.zeros((N, 2))
    )
    lagged = drive.Ti > 0.0
    q = drive.encoder_step
    state = controller.init()
    # y = [w1, w2, ms, theta1, theta2] (+ me_applied with a current-loop lag), at rest
    y = np.zeros(6 if lagged else 5)
    previous_counts = (0.0, 0.0)
    commands = np.zeros(N)
    names = ("w1", "w2", "me", "tw1", "tw2", "tms", "tme", "tth1", "tth2")
    out = {name: np.zeros(N) for name in names}
    step: float | None = None  # the integrator's step size, carried from sample to sample

    for k in range(N):
        t0 = k * Ts
        w1_true, w2_true = float(y[0]), float(y[1])
        if q is None:
            w1m, w2m = w1_true, w2_true
        else:
            counts = (math.floor(y[3] / q), math.floor(y[4] / q))
            w1m = (counts[0] - previous_counts[0]) * q / Ts
            w2m = (counts[1] - previous_counts[1]) * q / Ts
            previous_counts = counts
        w1m += float(noise[k, 0])
        w2m += float(noise[k, 1])
        command = float(controller.step(state, w1m, float(reference[k])))
        if not math.isfinite(command):
            raise TestbenchError("controller", f"returned {command!r} at sample {k}")
        commands[k] = command
        delayed = commands[k - drive.delay_samples] if k >= drive.delay_samples else 0.0
        current_input = min(max(delayed, -drive.torque_limit), drive.torque_limit)
        applied = float(y[5]) if lagged else current_input
        for name, value in (
            ("w1", w1m),
            ("w2", w2m),
            ("me", command),
            ("tw1", w1_true),
            ("tw2", w2_true),
            ("tms", float(y[2])),
            ("tme", applied),
            ("tth1", float(y[3])),
            ("tth2", float(y[4])),
        ):
            out[name][k] = value
        y, step = _advance(drive, experiment, y, t0, t0 + Ts, current_input, step)

    truth = {
        "w1": out["tw1"],
        "w2": out["tw2"],
        "ms": out["tms"],
        "me": out["tme"],
        "theta1": out["tth1"],
        "theta2": out["tth2"],
    }
    return Recording(t=np.arange(N) * Ts, w1=out["w1"], w2=out["w2"], me=out["me"], truth=truth)


def _advance(
    drive: BenchDrive,
    experiment: Experiment,
    y: np.ndarray,
    t0: float,
    t1: float,
    u: float,
    step: float | None,
) -> tuple[np.ndarray, float | None]:
    """Integrate the drive from ``t0`` to ``t1`` with the current loop's input ``u`` held;
    return the state at ``t1`` and the integrator's largest step in the interval.

    ``step`` (the previous interval's) is the first step tried: the error control accepts or
    shrinks it as usual, so the tolerances are those of a fresh start, but the integrator does
    not have to find its step size again at every sample (solve_ivp's initial-step heuristic
    and the rejected steps after it were a third of the simulator's time).
    """
    pieces = [t0, t1]
    if t0 < experiment.load_time < t1:
        pieces.insert(1, experiment.load_time)
    for start, end in zip(pieces[:-1], pieces[1:], strict=True):
        load = experiment.load if start >= experiment.load_time else 0.0
        solution = solve_ivp(
            _rates,
            (start, end),
            y,
            method="DOP853",
            rtol=RTOL,
            atol=ATOL,
            args=(drive, u, load),
            first_step=None if step is None else min(step, end - start),
        )
        if not solution.success:
            raise TestbenchError("bench", f"the integration failed at t = {start:g}: "
                                 f"{solution.message}")  # fmt: skip
        y = solution.y[:, -1]
        if solution.t.size > 2:  # the last step ends on the boundary: not a free choice
            step = float(np.max(np.diff(solution.t[:-1])))
        elif step is None:
            step = float(solution.t[-1] - solution.t[0])
    return y, step


def _rates(_t: float, y: np.ndarray, drive: BenchDrive, u: float, load: float) -> Any:
    """The drive's equations (module docstring of :mod:`.drive`)."""
    w1, w2, ms = y[0], y[1], y[2]
    applied = y[5] if drive.Ti > 0.0 else u
    eps = drive.friction_width
    coupling = drive.Dc * (w1 - w2)
    motor = applied - ms - coupling - drive.b1 * w1 - drive.c1 * math.tanh(w1 / eps)
    load_side = ms + coupling - load - drive.b2 * w2 - drive.c2 * math.tanh(w2 / eps)
    rates = [motor / drive.T1, load_side / drive.T2, (w1 - w2) / drive.Tc, w1, w2]
    if drive.Ti > 0.0:
        rates.append((u - applied) / drive.Ti)
    return rates
