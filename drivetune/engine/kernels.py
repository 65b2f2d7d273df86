"""The compiled sampled-data loop: plant, observer and controller for a batch of candidates.

Private: call it through :mod:`drivetune.engine.simulation`, which validates everything, cuts a
large batch into cache-sized blocks and runs the blocks on threads. The kernel takes only arrays
and scalars, draws nothing (noise arrives as an array) and releases the GIL (``nogil``), so
calls on different blocks run in parallel. A candidate's arithmetic does not depend on the other
candidates of its call, so results are bitwise the same for every block size and thread count.

Layout: every state is an ``(M, n)`` array — ``M`` inertias (lanes of the plant) by ``n``
candidates — and the innermost loop runs over candidates, contiguous and branch-light, so that
LLVM vectorises it. Per sample ``k`` (``t_k = k·Ts``, MODEL.md section 4):

1. measure ``w1m = w1(t_k) + noise``;
2. take the torsional-torque derivatives from the observer (or the true plant in ideal mode);
3. controller increment, velocity form (eqs. 2-3; the integrator state is the torque):
   ``me ← sat(me + Ts·(ki·(wr − y) − k1·ṁs − k4·m̈s) − kp·(y − y_prev))`` with
   ``y = w1m + k7·F(ṁs)`` (Structure 1: k7 = 0; Structure 2: F = 1; Structure 3: F a first-order
   lag ``z ← a·z + (1 − a)·ṁs``, ``a = exp(−Ts/td)``, or a transport delay of ``d`` samples);
4. record the samples and accumulate the six terms of eq. (23);
5. step the observer (inputs ``me``, ``w1m``) and the plant (inputs ``me``, ``mL``) exactly over
   one sample with ``me`` held.

Speed: the loops are split (fission) so each touches few arrays and keeps its states in L1;
every view is made once, outside the sample loop (a view made inside it costs a reference-count
call); the outputs accumulate in the kernel's own arrays, which numba aligns, and are copied out
once; the observer and plant rows are summed column by column (fewer sums live, fewer
coefficients spilled from the vector registers). None of this changes an operation or its order:
with FMA contraction on, each expression keeps its arithmetic, so results are bitwise those of
the simpler loop. Why the kernel is shaped so, with the machine each reason was measured on:
``docs/how-it-works/engine.md`` ("The kernel's shape"); the latest counts and rates, with their
machine: ``bench/results/engine.txt`` (``bench/engine.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from drivetune.engine import target

#: Index of each recorded signal in the ``record`` array.
REC_W1, REC_W2, REC_ME, REC_MS, REC_MS_HAT = 0, 1, 2, 3, 4
N_RECORDED = 5
#: Number of accumulated objective terms (eq. 23, in ObjectiveWeights order).
N_TERMS = 6
#: Per-lane accumulated terms (``lane_sums`` rows, a scenario set's score): |ωr − ω2|,
#: |ω1 − ω2|, |me − mL| (or their squares).
N_LANE_TERMS = 3
#: Per-lane statistics (``lane_stats`` rows) of the limits: peak |me|, peak |ms|, max ω2 before
#: the load step, the index after the last sample before it outside the settling band, and the
#: number of samples with the torque at its limit.
STAT_TORQUE, STAT_SHAFT, STAT_MAX_W2, STAT_SETTLED, STAT_AT_LIMIT = 0, 1, 2, 3, 4
N_LANE_STATS = 5
#: The speeds are checked against the divergence limit every this many samples (a diverging run
#: grows over many samples; checking each one would cost a pass over all lanes per sample).
PEAK_STRIDE = 8


#: FMA contraction only: keeps IEEE NaN/inf semantics (never the whole fast-math set).
FLOAT_FLAGS = {"contract"}


# numba fixes its target at the first @njit decoration, which is at import: set it before.
target.prefer_512_bit_vectors()


@njit(cache=True, nogil=True, fastmath=FLOAT_FLAGS)
def closed_loop(
    ctrl,  # (6, n): kp, ki, k1, k4, k7, lag coefficient a
    delay_steps,  # (n,) int64: transport delay in samples (used when transport)
    phi,  # (M, 3, 3) plant transition per inertia
    gam,  # (M, 3, 2) plant input matrix per inertia (me, mL)
    inv_t2,  # (M,) 1/T2 per inertia (ideal-feedback mode)
    obs_a,  # (4, 4) observer transition
    obs_b,  # (4, 2) observer input matrix (me, w1 measured)
    wref,  # (N,) reference speed per sample
    load,  # (N,) load torque per sample
    noise,  # (M, N) measurement noise on w1 per inertia and sample
    Ts,
    T1,
    Tc,
    torque_limit,
    ideal,  # bool: feed the true ṁs, m̈s instead of the observer's
    transport,  # bool: Structure 3 with a transport delay instead of the lag
    filtered,  # bool: y feeds back k7·F(ṁs) (Structures 2, 3); False: k7 = 0, F is skipped
    squared,  # bool: squared instead of absolute errors in the objective terms
    tail_start,  # first sample of the tail window watched for a saturated torque
    sums,  # out (6, n): accumulated objective terms (inertia 0 nominal, 1 robust)
    peak_speed,  # out (M, n): max |w1| + |w2| over every PEAK_STRIDE-th sample
    tail_torque,  # out (M, n): max |me| over the tail window
    record,  # out (5, M, n, N) when do_record, else any 4-D array
    do_record,
    per_lane,  # bool: accumulate lane_sums (scenario sets, limits)
    settle_end,  # the load step's sample: overshoot and settling are measured before it
    band,  # half-width of the settling band (p.u.)
    lane_sums,  # out (3, M, n) when per_lane
    lane_stats,  # out (5, M, n) when per_lane and with_stats
    with_stats=True,  # with per_lane, also accumulate lane_stats (limits, robustness maps)
):
    # one function: its steps as inline njit helpers ran 0.86x as fast (measured: see below)
    n = ctrl.shape[1]
    M = phi.shape[0]
    N = wref.shape[0]
    L = M * n  # lanes: lane m*n + i is candidate i at inertia m

    # Controller gains per lane (every inertia runs the same candidates).
    gains = np.empty((6, M, n))
    for m in range(M):
        gains[:, m, :] = ctrl
    kp = gains[0].reshape(L)
    ki = gains[1].reshape(L)
    k1 = gains[2].reshape(L)
    k4 = gains[3].reshape(L)
    k7 = gains[4].reshape(L)
    lag = gains[5].reshape(L)

    # States, (M, n) for per-inertia work and flat (L,) views for lane-wide loops. Every view
    # is made here, once: a view made inside the sample loop costs a reference-count update.
    x1 = np.zeros((M, n))
    x2 = np.zeros((M, n))
    x3 = np.zeros((M, n))
    o1 = np.zeros(L)
    o2 = np.zeros(L)
    o3 = np.zeros(L)
    o4 = np.zeros(L)
    me_state = np.zeros((M, n))
    y_prev = np.zeros(L)
    lag_state = np.zeros(L)
    measured = np.zeros((M, n))  # w1 + noise
    dms_ideal = np.zeros((M, n))
    ddms_ideal = np.zeros((M, n))
    X1, X2, X3, ME = x1.reshape(L), x2.reshape(L), x3.reshape(L), me_state.reshape(L)
    noisy = np.any(noise != 0.0)
    W1M = measured.reshape(L) if noisy else X1  # without noise the measurement is w1 itself
    if ideal:
        DMS, DDMS = dms_ideal.reshape(L), ddms_ideal.reshape(L)
    else:
        DMS, DDMS = o3, o4
    buffer_len = 1
    if transport:
        buffer_len = int(delay_steps.max()) + 1
    delay_buffer = np.zeros((M, n, buffer_len))
    # The outputs accumulate in the kernel's own arrays and are copied out at the end: numba
    # allocates on a 32-byte boundary, while a caller's array may start 16 bytes off one, and
    # then every 256-bit load and store of it splits across two cache lines.
    terms = np.zeros((N_TERMS, n))
    peak = np.zeros((M, n))
    tail = np.zeros((M, n))
    PEAK, TAIL = peak.reshape(L), tail.reshape(L)
    robust = 1 if M > 1 else 0  # the robust inertia's rows (unused with one inertia)
    S0, S1, S2, S3, S4, S5 = terms[0], terms[1], terms[2], terms[3], terms[4], terms[5]
    W1, W2, MN, V1, V2, MR = x1[0], x2[0], me_state[0], x1[robust], x2[robust], me_state[robust]
    lanes = np.zeros((N_LANE_TERMS, L) if per_lane else (N_LANE_TERMS, 1))
    stats = np.zeros((N_LANE_STATS, L) if per_lane else (N_LANE_STATS, 1))
    rows = lane_rows(lanes, stats)
    saturated = torque_limit * (1.0 - 1e-12)

    a00, a01, a02, a03 = obs_a[0, 0], obs_a[0, 1], obs_a[0, 2], obs_a[0, 3]
    a10, a11, a12, a13 = obs_a[1, 0], obs_a[1, 1], obs_a[1, 2], obs_a[1, 3]
    a20, a21, a22, a23 = obs_a[2, 0], obs_a[2, 1], obs_a[2, 2], obs_a[2, 3]
    a30, a31, a32, a33 = obs_a[3, 0], obs_a[3, 1], obs_a[3, 2], obs_a[3, 3]
    b00, b01, b10, b11 = obs_b[0, 0], obs_b[0, 1], obs_b[1, 0], obs_b[1, 1]
    b20, b21, b30, b31 = obs_b[2, 0], obs_b[2, 1], obs_b[3, 0], obs_b[3, 1]
    inv_tc = 1.0 / Tc
    inv_t1 = 1.0 / T1

    # Loops are split (fission) so that each touches few arrays: LLVM then vectorises them.
    # One body (the first line's argument), its steps numbered as in the module docstring: as
    # inline njit helpers they were bitwise equal but 0.86x as fast (their array arguments add 32
    # reference-count calls to the IR; bench/kernel_ab.py --rev main --rounds 5, 2026-12-20).
    for k in range(N):
        wr = wref[k]
        ml = load[k]
        ml_before = load[k - 1] if k > 0 else 0.0
        # 1. measurement (and, in ideal mode, the true derivatives ṁs, m̈s from eq. 1)
        for m in range(M):
            if noisy:
                nz = noise[m, k]
                for i in range(n):
                    measured[m, i] = x1[m, i] + nz
            if ideal:
                it2 = inv_t2[m]
                for i in range(n):
                    dms_ideal[m, i] = (x1[m, i] - x2[m, i]) * inv_tc
                    ddms_ideal[m, i] = (
                        (me_state[m, i] - x3[m, i]) * inv_t1 - (x3[m, i] - ml_before) * it2
                    ) * inv_tc
        # 2. Structure 3's F(s): first-order lag (a = 0 passes through), or transport delay
        if transport:
            slot = k % buffer_len
            for m in range(M):
                for i in range(n):
                    delay_buffer[m, i, slot] = DMS[m * n + i]
                    lag_state[m * n + i] = delay_buffer[m, i, (k - delay_steps[i]) % buffer_len]
        elif filtered:  # Structure 1 has k7 = 0: its F(ṁs) stays 0 and never reaches y
            for j in range(L):
                lag_state[j] = lag[j] * lag_state[j] + (1.0 - lag[j]) * DMS[j]
        # 3. velocity-form PI with derivative feedback (eqs. 2-3), torque clamped
        if filtered:
            for j in range(L):
                y = W1M[j] + k7[j] * lag_state[j]
                ME[j] = _torque(ME[j], y, y_prev[j], DMS[j], DDMS[j], kp[j], ki[j], k1[j], k4[j],
                                wr, Ts, torque_limit)  # fmt: skip
                y_prev[j] = y
        else:  # Structure 1: k7 = +0 and z = +0, so k7·z + w1 is w1 + 0.0, exactly
            for j in range(L):
                y = W1M[j] + 0.0
                ME[j] = _torque(ME[j], y, y_prev[j], DMS[j], DDMS[j], kp[j], ki[j], k1[j], k4[j],
                                wr, Ts, torque_limit)  # fmt: skip
                y_prev[j] = y
        # The peak and the tail never hold −0.0 or NaN, so `x + 0.0` is x; it keeps LLVM from
        # turning "store back the old value" into a masked store (slow on AMD cores).
        if k % PEAK_STRIDE == 0:
            for j in range(L):
                PEAK[j] = _larger(PEAK[j] + 0.0, abs(X1[j]) + abs(X2[j]))
        if k >= tail_start:
            for j in range(L):
                TAIL[j] = _larger(TAIL[j] + 0.0, abs(ME[j]))
        if do_record:
            for m in range(M):
                for i in range(n):
                    record[0, m, i, k] = x1[m, i]
                    record[1, m, i, k] = x2[m, i]
                    record[2, m, i, k] = me_state[m, i]
                    record[3, m, i, k] = x3[m, i]
                    record[4, m, i, k] = o2[m * n + i]
        # 4. the six terms of eq. (23) at this sample (inertia 0 nominal, inertia 1 robust)
        if squared:
            _add_squares(S0, S1, S2, S3, S4, S5, W1, W2, MN, V1, V2, MR, wr, ml, M > 1)
        elif M > 1:
            for i in range(n):  # every input read before the first sum is written
                w1, w2, me, v1, v2, mf = W1[i], W2[i], MN[i], V1[i], V2[i], MR[i]
                S0[i] += abs(wr - w2)
                S1[i] += abs(w1 - w2)
                S4[i] += abs(me - ml)
                S2[i] += abs(w1 - v1)
                S3[i] += abs(w2 - v2)
                S5[i] += abs(mf - ml)
        else:
            for i in range(n):
                w1, w2, me = W1[i], W2[i], MN[i]
                S0[i] += abs(wr - w2)
                S1[i] += abs(w1 - w2)
                S4[i] += abs(me - ml)
        if per_lane:
            _lane_step(rows, X1, X2, X3, ME, wr, ml, k < settle_end, band, k + 1.0, saturated,
                       squared, with_stats)  # fmt: skip
        # 5. observer (eq. 17) and plant (eq. 1) over one held sample
        for j in range(L):  # column by column: four sums live, one input at a time
            e1 = o1[j]
            r0, r1, r2, r3 = a00 * e1, a10 * e1, a20 * e1, a30 * e1
            e2 = o2[j]
            r0, r1, r2, r3 = r0 + a01 * e2, r1 + a11 * e2, r2 + a21 * e2, r3 + a31 * e2
            e3 = o3[j]
            r0, r1, r2, r3 = r0 + a02 * e3, r1 + a12 * e3, r2 + a22 * e3, r3 + a32 * e3
            e4 = o4[j]
            r0, r1, r2, r3 = r0 + a03 * e4, r1 + a13 * e4, r2 + a23 * e4, r3 + a33 * e4
            me = ME[j]
            r0, r1, r2, r3 = r0 + b00 * me, r1 + b10 * me, r2 + b20 * me, r3 + b30 * me
            w1m = W1M[j]
            o1[j] = r0 + b01 * w1m
            o2[j] = r1 + b11 * w1m
            o3[j] = r2 + b21 * w1m
            o4[j] = r3 + b31 * w1m
        for m in range(M):
            p00, p01, p02 = phi[m, 0, 0], phi[m, 0, 1], phi[m, 0, 2]
            p10, p11, p12 = phi[m, 1, 0], phi[m, 1, 1], phi[m, 1, 2]
            p20, p21, p22 = phi[m, 2, 0], phi[m, 2, 1], phi[m, 2, 2]
            g00, g01 = gam[m, 0, 0], gam[m, 0, 1]
            g10, g11 = gam[m, 1, 0], gam[m, 1, 1]
            g20, g21 = gam[m, 2, 0], gam[m, 2, 1]
            for i in range(n):  # column by column, as the observer
                w1 = x1[m, i]
                r0, r1, r2 = p00 * w1, p10 * w1, p20 * w1
                w2 = x2[m, i]
                r0, r1, r2 = r0 + p01 * w2, r1 + p11 * w2, r2 + p21 * w2
                ms = x3[m, i]
                r0, r1, r2 = r0 + p02 * ms, r1 + p12 * ms, r2 + p22 * ms
                me = me_state[m, i]
                r0, r1, r2 = r0 + g00 * me, r1 + g10 * me, r2 + g20 * me
                x1[m, i] = r0 + g01 * ml
                x2[m, i] = r1 + g11 * ml
                x3[m, i] = r2 + g21 * ml
    sums[:, :] = terms
    peak_speed[:, :] = peak
    tail_torque[:, :] = tail
    if per_lane:
        lane_sums[:, :, :] = lanes.reshape((N_LANE_TERMS, M, n))
        lane_stats[:, :, :] = stats.reshape((N_LANE_STATS, M, n))


@njit(cache=True, inline="always", fastmath=FLOAT_FLAGS)
def _lane_step(
    rows, X1, X2, X3, ME, wr, ml, before_step, band, after, saturated, squared, with_stats
):
    """One sample's per-lane terms and, ``with_stats``, limit statistics (every lane ``j`` of
    the flat views; a scenario set without limits needs only the terms).

    ``rows`` holds the 1-D views (made once, outside the sample loop) of the three terms and
    the five statistics (``STAT_*`` order); ``ME`` is the torque applied over the sample. The
    statistics are those of :func:`drivetune.engine.metrics.response_metrics`, accumulated
    instead of recorded (``after`` = k + 1, the settling index while ``before_step``). One
    branch-free loop per group, so that each vectorises (``x + 0.0`` as in the main loop).
    """
    T0, T1, T2, TORQUE, SHAFT, MAXW, SETTLED, AT = rows
    if squared:
        for j in range(X1.shape[0]):
            T0[j] += (wr - X2[j]) * (wr - X2[j])
            T1[j] += (X1[j] - X2[j]) * (X1[j] - X2[j])
            T2[j] += (ME[j] - ml) * (ME[j] - ml)
    else:
        for j in range(X1.shape[0]):
            T0[j] += abs(wr - X2[j])
            T1[j] += abs(X1[j] - X2[j])
            T2[j] += abs(ME[j] - ml)
    if not with_stats:
        return
    for j in range(X1.shape[0]):
        TORQUE[j] = _larger(TORQUE[j] + 0.0, abs(ME[j]))
        SHAFT[j] = _larger(SHAFT[j] + 0.0, abs(X3[j]))
        AT[j] += 1.0 if abs(ME[j]) >= saturated else 0.0
    if before_step:
        for j in range(X1.shape[0]):
            w2 = X2[j]
            MAXW[j] = _larger(MAXW[j] + 0.0, w2)
            SETTLED[j] = after if abs(wr - w2) > band else SETTLED[j] + 0.0


@njit(cache=True)
def lane_rows(lanes, stats):
    """The 1-D views :func:`_lane_step` takes; the max-ω2 row starts at −inf."""
    stats[STAT_MAX_W2, :] = -np.inf
    return (lanes[0], lanes[1], lanes[2], stats[STAT_TORQUE], stats[STAT_SHAFT],
            stats[STAT_MAX_W2], stats[STAT_SETTLED], stats[STAT_AT_LIMIT])  # fmt: skip


@njit(cache=True, inline="always", fastmath=FLOAT_FLAGS)
def _error(value, squared):
    """One sample's error term: ``value²`` or ``|value|``."""
    return value * value if squared else abs(value)


@njit(cache=True, inline="always", fastmath=FLOAT_FLAGS)
def _torque(me, y, y_prev, dms, ddms, kp, ki, k1, k4, wr, Ts, limit):
    """One lane's controller step: the clamped torque after ``me`` (velocity form, eqs. 2-3)."""
    increment = Ts * (ki * (wr - y) - k1 * dms - k4 * ddms) - kp * (y - y_prev)
    return _clamp(me + increment, limit)


# Python's min/max compile to a branchy switch that keeps a loop scalar; these selects
# vectorise and keep the same NaN behaviour.
@njit(cache=True, inline="always", fastmath=FLOAT_FLAGS)
def _clamp(value, limit):
    """``min(max(value, −limit), limit)``: ±inf clamp to ±limit, NaN passes through."""
    value = -limit if value < -limit else value
    return limit if value > limit else value


@njit(cache=True, inline="always", fastmath=FLOAT_FLAGS)
def _larger(current, value):
    """``max(current, value)`` as Python has it: ``value`` only when it is greater."""
    return value if value > current else current


@njit(cache=True, nogil=True, fastmath=False)  # no contraction: numpy's arithmetic, in its order
def score_terms(sums, weights, steps, tail, watch, saturated, peak, divergence_limit, raw, ok):
    """Eq. (23) from the accumulated terms, and which runs the simulation passed.

    ``raw[i] = (Σ_c weights[c]·sums[c, i]) / steps``, term by term from 0.0 as numpy's
    ``raw += w·column`` does; ``ok[i]``: ``raw`` finite, every ``peak ≤ divergence_limit`` (NaN
    fails) and, when ``watch``-ing the tail, no ``tail ≥ saturated``.
    """
    M, n = peak.shape
    for i in range(n):
        value = 0.0
        for c in range(sums.shape[0]):
            value += weights[c] * sums[c, i]
        value /= steps
        raw[i] = value
        good = math.isfinite(value)
        for m in range(M):
            if not (peak[m, i] <= divergence_limit) or (watch and tail[m, i] >= saturated):
                good = False
        ok[i] = good


# Explicitly without fast-math flags: a callee left unset inherits its caller's FMA contraction,
# and each square is rounded before it is added (as it was when both kinds shared one loop).
@njit(cache=True, fastmath=False)
def _add_squares(S0, S1, S2, S3, S4, S5, W1, W2, MN, V1, V2, MR, wr, ml, robust):
    """Add one sample's six squared terms of eq. (23) (only the three nominal ones without a
    ``robust`` inertia)."""
    for i in range(S0.shape[0]):
        S0[i] += _square(wr - W2[i])
        S1[i] += _square(W1[i] - W2[i])
        S4[i] += _square(MN[i] - ml)
    if robust:
        for i in range(S0.shape[0]):
            S2[i] += _square(W1[i] - V1[i])
            S3[i] += _square(W2[i] - V2[i])
            S5[i] += _square(MR[i] - ml)


@njit(cache=True, inline="always", fastmath=False)
def _square(value):
    return value * value
