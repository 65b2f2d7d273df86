"""The compiled sampled-data loop with the bench's imperfections (MODEL.md section 13).

Private, like :mod:`.kernels`: call it through :mod:`drivetune.engine.simulation`, which runs
it instead of :func:`.kernels.closed_loop` only when an effect is on, so the default objective
keeps its kernel, its bits and its speed. Same layout (``(M, n)`` lanes: ``M`` plants by ``n``
candidates), same controller (:func:`.kernels._torque`) and observer, plus:

- plant state ``[w1, w2, ms, me_applied, θ1]`` (:func:`.discretize.bench_plant_matrices`):
  shaft damping, viscous friction and the current loop are linear and stepped exactly (ZOH)
  like eq. (1); with Coulomb friction ``c·tanh(ω/ε)`` the plant is stepped by Lawson's
  integrating-factor RK4 (:func:`_lawson_step`) in ``substeps`` equal steps per sample: the
  linear flow exact, the friction torque by the four classical stages, the torque command and
  the load held (scheme and step count chosen by measurement against ``solve_ivp``:
  ``bench/realism.py``; a plain RK4 on the whole state is not accurate enough with a fast
  current loop, whose ``h/Ti`` enters its error);
- the motor speed the controller sees: ``(⌊θ1[k]/q⌋ − ⌊θ1[k−1]/q⌋)·q/Ts`` with the encoder's
  position step ``q`` (``q = 0``: ``w1`` itself), then the measurement noise;
- the torque computed at sample ``k`` reaches the plant at ``k + d`` (zero before), the
  observer is fed the command at ``k`` (what the controller knows), so the delay and the current
  loop are what the observer does not model;
- the recorded and scored torque ``me`` is the torque applied to the motor at ``t_k``
  (``me_applied``, or the delayed command without a current loop); the tail test for a
  saturated loop watches the command, which is what saturates;
- besides eq. (23)'s six terms over lanes 0 and 1, every lane accumulates the three terms a
  single plant measures, ``|ωr − ω2|``, ``|ω1 − ω2|``, ``|me − mL|`` (``lane_sums``), and the
  limits' statistics (``lane_stats``), always (the default kernel only when asked).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from drivetune.engine import target
from drivetune.engine.kernels import (
    FLOAT_FLAGS,
    N_LANE_STATS,
    N_LANE_TERMS,
    PEAK_STRIDE,
    _error,
    _lane_step,
    _larger,
    _torque,
    lane_rows,
)

# numba fixes its target at the first @njit decoration, which is at import: set it before.
target.prefer_512_bit_vectors()


@njit(cache=True, nogil=True, fastmath=FLOAT_FLAGS)
def bench_loop(
    ctrl,  # (6, n): kp, ki, k1, k4, k7, lag coefficient a
    delay_steps,  # (n,) int64: Structure 3's transport delay in samples (when transport)
    phi,  # (M, 5, 5) exact ZOH transition of the linear bench plant over Ts, per lane
    gam,  # (M, 5, 2) its input matrix (me_cmd, mL)
    sub_phi,  # (M, 5, 5) the same over one substep h = Ts/substeps (Coulomb friction)
    sub_gam,  # (M, 5, 2)
    half_phi,  # (M, 5, 5) the same over h/2
    half_gam,  # (M, 5, 2)
    coulomb_motor,  # (M,) c1/T1 per lane
    coulomb_load,  # (M,) c2/T2 per lane
    inv_width,  # 1/ε of the smooth sign
    obs_a,  # (4, 4) observer transition
    obs_b,  # (4, 2) observer input matrix (me, w1 measured)
    wref,  # (N,)
    load,  # (N,)
    noise,  # (M, N)
    Ts,
    quantum,  # encoder position step q (p.u.·s); 0: the controller sees w1
    command_delay,  # d: samples from computing a torque to applying it
    torque_limit,
    transport,  # bool: Structure 3's transport delay instead of the lag
    filtered,  # bool: y feeds back k7·F(ṁs) (Structures 2, 3)
    current_loop,  # bool: Ti > 0 (me_applied is a state)
    coulomb,  # bool: Coulomb friction on (Lawson's RK4 instead of the exact step)
    substeps,  # Lawson RK4 steps per sample
    squared,  # bool: squared instead of absolute errors
    tail_start,
    settle_end,  # the load step's sample: overshoot and settling are measured before it
    band,  # half-width of the settling band (p.u.)
    sums,  # out (6, n): eq. (23)'s terms over lanes 0 (nominal) and 1 (robust)
    lane_sums,  # out (3, M, n): |wr − w2|, |w1 − w2|, |me − mL| per lane
    lane_stats,  # out (5, M, n): the limits' statistics per lane (kernels.STAT_*)
    peak_speed,  # out (M, n)
    tail_torque,  # out (M, n): max |me_cmd| over the tail window
    record,  # out (5, M, n, N) when do_record
    do_record,
):
    # one function: a numba kernel, one body as closed_loop is (helpers there: 0.86x)
    n = ctrl.shape[1]
    M = phi.shape[0]
    N = wref.shape[0]
    S = phi.shape[1]
    state = np.zeros((M, n, S))
    obs = np.zeros((M, n, 4))
    command = np.zeros((M, n))
    applied = np.zeros((M, n))  # torque on the motor at t_k
    y_prev = np.zeros((M, n))
    lag_state = np.zeros((M, n))
    count_prev = np.zeros((M, n))  # encoder count at the previous sample
    dms_history = np.zeros((M, n, int(delay_steps.max()) + 1 if transport else 1))
    commands = np.zeros((M, n, command_delay + 1))
    L = M * n
    sampled = np.zeros((4, M, n))  # w1, w2, ms, me_applied at t_k
    SW1, SW2 = sampled[0].reshape(L), sampled[1].reshape(L)
    SMS, SME = sampled[2].reshape(L), sampled[3].reshape(L)
    cross = np.zeros((2, n))
    lanes = np.zeros((N_LANE_TERMS, L))
    stats = np.zeros((N_LANE_STATS, L))
    rows = lane_rows(lanes, stats)
    saturated = torque_limit * (1.0 - 1e-12)
    peak = np.zeros((M, n))
    tail = np.zeros((M, n))
    x = np.zeros(S)
    tmp = np.zeros(S)
    stages = np.zeros((4, 2))
    flows = np.zeros((2, S))
    h = Ts / substeps
    inv_ts = 1.0 / Ts
    for k in range(N):
        wr = wref[k]
        ml = load[k]
        for m in range(M):
            for i in range(n):
                w1 = state[m, i, 0]
                # 1. what the controller measures: quantised-position speed, then noise
                if quantum > 0.0:
                    count = math.floor(state[m, i, 4] / quantum)
                    w1m = (count - count_prev[m, i]) * quantum * inv_ts
                    count_prev[m, i] = count
                else:
                    w1m = w1
                w1m = w1m + noise[m, k]
                dms = obs[m, i, 2]
                ddms = obs[m, i, 3]
                # 2. Structure 3's F(s)
                if transport:
                    length = dms_history.shape[2]
                    dms_history[m, i, k % length] = dms
                    lag_state[m, i] = dms_history[m, i, (k - delay_steps[i]) % length]
                elif filtered:
                    a = ctrl[5, i]
                    lag_state[m, i] = a * lag_state[m, i] + (1.0 - a) * dms
                y = w1m + ctrl[4, i] * lag_state[m, i] if filtered else w1m + 0.0
                # 3. the controller (eqs. 2-3), its command delayed by d samples
                me = _torque(command[m, i], y, y_prev[m, i], dms, ddms, ctrl[0, i], ctrl[1, i],
                             ctrl[2, i], ctrl[3, i], wr, Ts, torque_limit)  # fmt: skip
                command[m, i] = me
                y_prev[m, i] = y
                commands[m, i, k % (command_delay + 1)] = me
                u = commands[m, i, (k - command_delay) % (command_delay + 1)]
                if k < command_delay:
                    u = 0.0
                applied[m, i] = state[m, i, 3] if current_loop else u
                sampled[0, m, i] = w1
                sampled[1, m, i] = state[m, i, 1]
                sampled[2, m, i] = state[m, i, 2]
                sampled[3, m, i] = applied[m, i]
                if k % PEAK_STRIDE == 0:
                    peak[m, i] = _larger(peak[m, i], abs(w1) + abs(state[m, i, 1]))
                if k >= tail_start:
                    tail[m, i] = _larger(tail[m, i], abs(me))
                if do_record:
                    record[0, m, i, k] = w1
                    record[1, m, i, k] = state[m, i, 1]
                    record[2, m, i, k] = applied[m, i]
                    record[3, m, i, k] = state[m, i, 2]
                    record[4, m, i, k] = obs[m, i, 1]
                # 4. observer (eq. 17), inputs held: the command and the measured speed
                o0, o1, o2, o3 = obs[m, i, 0], obs[m, i, 1], obs[m, i, 2], obs[m, i, 3]
                for r in range(4):
                    obs[m, i, r] = (
                        obs_a[r, 0] * o0 + obs_a[r, 1] * o1 + obs_a[r, 2] * o2 + obs_a[r, 3] * o3
                    ) + (obs_b[r, 0] * me + obs_b[r, 1] * w1m)
                # 5. plant over one sample, u and mL held
                for r in range(S):
                    x[r] = state[m, i, r]
                if coulomb:
                    for _ in range(substeps):
                        _lawson_step(
                            x, (sub_phi[m], sub_gam[m]), (half_phi[m], half_gam[m]), u, ml,
                            coulomb_motor[m], coulomb_load[m], inv_width, h, stages, flows, tmp,
                        )  # fmt: skip
                    for r in range(S):
                        state[m, i, r] = x[r]
                else:
                    _affine(phi[m], gam[m], x, u, ml, tmp)
                    for r in range(S):
                        state[m, i, r] = tmp[r]
        # every lane's terms and statistics, and eq. (23)'s cross terms (lane 0 nominal
        # against lane 1 robust), from the samples at t_k
        _lane_step(rows, SW1, SW2, SMS, SME, wr, ml, k < settle_end, band, k + 1.0, saturated,
                   squared, True)  # fmt: skip
        if M > 1:
            for i in range(n):
                cross[0, i] += _error(sampled[0, 0, i] - sampled[0, 1, i], squared)
                cross[1, i] += _error(sampled[1, 0, i] - sampled[1, 1, i], squared)
    per_lane = lanes.reshape((N_LANE_TERMS, M, n))
    # in ObjectiveWeights order: tracking, torsion, robust motor, robust load, the two efforts
    sums[0, :] = per_lane[0, 0]
    sums[1, :] = per_lane[1, 0]
    sums[2, :] = cross[0]
    sums[3, :] = cross[1]
    sums[4, :] = per_lane[2, 0]
    if M > 1:
        sums[5, :] = per_lane[2, 1]
    lane_sums[:, :, :] = per_lane
    lane_stats[:, :, :] = stats.reshape((N_LANE_STATS, M, n))
    peak_speed[:, :] = peak
    tail_torque[:, :] = tail


@njit(cache=True, inline="always", fastmath=FLOAT_FLAGS)
def _affine(phi, gam, x, u, ml, out):
    """``out = Φ·x + Γ·[u, mL]``: the exact linear flow over one (sub)step."""
    S = x.shape[0]
    for r in range(S):
        value = gam[r, 0] * u + gam[r, 1] * ml
        for c in range(S):
            value += phi[r, c] * x[c]
        out[r] = value


@njit(cache=True, inline="always", fastmath=FLOAT_FLAGS)
def _friction(x, coulomb_motor, coulomb_load, inv_width, out):
    """The Coulomb torques' rates ``−c·tanh(ω/ε)/T`` on ``w1`` and ``w2`` (MODEL.md §13)."""
    out[0] = -coulomb_motor * math.tanh(x[0] * inv_width)
    out[1] = -coulomb_load * math.tanh(x[1] * inv_width)


@njit(cache=True, inline="always", fastmath=FLOAT_FLAGS)
def _lawson_step(x, step, half, u, ml, coulomb_motor, coulomb_load, inv_width, h, k, base, tmp):
    """One integrating-factor Runge-Kutta step (Lawson's RK4) of the bench plant, in place.

    The linear flow (``step`` = ``(Φ, Γ)`` over ``h``, ``half`` over ``h/2``) is exact; only the
    Coulomb torques ``N(x)`` are integrated by the classical four stages::

        k1 = N(x)
        k2 = N(E½x + h/2·E½·k1)        E½x: the exact flow over h/2 from x
        k3 = N(E½x + h/2·k2)
        k4 = N(Ex + h·E½·k3)
        x⁺ = Ex + h/6·(E·k1 + 2·E½·(k2 + k3) + k4)

    ``N`` acts on ``w1`` and ``w2`` only, so a matrix times a stage uses two columns. ``k`` is a
    (4, 2) scratch array of the stages, ``base`` (2, S) of the flows ``E½x`` and ``Ex``.
    """
    phi, gam = step
    phi_h, gam_h = half
    S = x.shape[0]
    _affine(phi_h, gam_h, x, u, ml, base[0])
    _affine(phi, gam, x, u, ml, base[1])
    _friction(x, coulomb_motor, coulomb_load, inv_width, k[0])
    for r in range(S):
        tmp[r] = base[0, r] + 0.5 * h * (phi_h[r, 0] * k[0, 0] + phi_h[r, 1] * k[0, 1])
    _friction(tmp, coulomb_motor, coulomb_load, inv_width, k[1])
    for r in range(S):
        tmp[r] = base[0, r]
    tmp[0] += 0.5 * h * k[1, 0]
    tmp[1] += 0.5 * h * k[1, 1]
    _friction(tmp, coulomb_motor, coulomb_load, inv_width, k[2])
    for r in range(S):
        tmp[r] = base[1, r] + h * (phi_h[r, 0] * k[2, 0] + phi_h[r, 1] * k[2, 1])
    _friction(tmp, coulomb_motor, coulomb_load, inv_width, k[3])
    for r in range(S):
        stages = (
            phi[r, 0] * k[0, 0]
            + phi[r, 1] * k[0, 1]
            + 2.0 * (phi_h[r, 0] * (k[1, 0] + k[2, 0]) + phi_h[r, 1] * (k[1, 1] + k[2, 1]))
        )
        x[r] = base[1, r] + h / 6.0 * stages
    x[0] += h / 6.0 * k[3, 0]
    x[1] += h / 6.0 * k[3, 1]
