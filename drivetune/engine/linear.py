"""The complete sampled-data loop without the torque limit, as a matrix, and a fast stability test.

State ``v = [w1, w2, ms, ŵ1, m̂s, m̂s′, m̂s″, me, y_prev, z | delay line…]``; one sample maps
``v⁺ = F·v + G·[ωr, mL]`` — the kernel's loop (:mod:`.kernels`) with the saturation removed.
One compiled builder serves both the analysis (:mod:`.stability`) and the objective's per-candidate
stability flag, so the two cannot disagree about the loop.

The stability test squares ``F`` sixteen times: ``‖F^N‖ ≥ ρ(F)^N`` with ``N = 65,536`` samples
(33 s), so ``‖F^N‖ ≤ 1`` proves nothing grows over that span and ``ρ(F) ≤ 1``; a loop whose
spectral radius exceeds 1 is always caught. Loops within about ``ln(C)/N`` of the unit circle
(``C`` their transient gain) count as unstable: a time constant of tens of seconds is not a
stable speed loop for this drive.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from drivetune.engine import target

BASE_STATES = 10
#: Largest loop the dense analysis takes: 10 states plus a transport delay of up to 2038 samples
#: (1.02 s at Ts = 0.5 ms). Its eigenvalues cost O(size³) — about 1.2 s at 2010 states on this
#: project's 2-core machine — and a sparse Arnoldi solver does not converge on the delay's
#: eigenvalues, which crowd a circle of nearly equal modulus (bench/results/delay_eigenvalues.txt).
MAX_LOOP_STATES = 2048
W1, W2, MS, O1, O2, O3, O4, ME, YP, Z = range(BASE_STATES)
SQUARINGS = 16


# numba fixes its target at the first @njit decoration, which is at import: set it before.
target.prefer_512_bit_vectors()


@njit(cache=True)
def fill_loop_matrix(
    kp, ki, k1, k4, k7, a, delay, phi, gam, obs_a, obs_b, Ts, T1, Tc, inv_t2, ideal, out, scratch
):
    """Write ``[F | G]`` into ``out`` (``size × (size + 2)``, ``size = 10 + max(delay, 0)``).

    ``delay < 0``: Structure 3's lag (or none, ``a = 0``); ``delay = d ≥ 0``: a transport delay of
    ``d`` samples held in a shift register after the base states. ``scratch`` is any
    ``(5, size + 2)`` array (no allocation here: this runs for every candidate).
    """
    size = out.shape[0]
    cols = out.shape[1]
    out[:, :] = 0.0
    scratch[:, :] = 0.0
    dms, ddms, z, y, me = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4]
    if ideal:
        dms[W1] = 1.0 / Tc
        dms[W2] = -1.0 / Tc
        ddms[ME] = 1.0 / (T1 * Tc)
        ddms[MS] = -(1.0 / T1 + inv_t2) / Tc
    else:
        dms[O3] = 1.0
        ddms[O4] = 1.0
    if delay > 0:
        z[BASE_STATES + delay - 1] = 1.0  # ṁs from `delay` samples ago
        for c in range(cols):
            out[BASE_STATES, c] = dms[c]
        for r in range(1, delay):
            out[BASE_STATES + r, BASE_STATES + r - 1] = 1.0
    elif delay == 0:
        for c in range(cols):
            z[c] = dms[c]
    else:
        for c in range(cols):
            z[c] = (1.0 - a) * dms[c]
        z[Z] += a
    for c in range(cols):
        y[c] = k7 * z[c]
    y[W1] += 1.0
    for c in range(cols):
        me[c] = -Ts * ki * y[c] - Ts * k1 * dms[c] - Ts * k4 * ddms[c] - kp * y[c]
    me[ME] += 1.0
    me[YP] += kp
    me[size] += Ts * ki  # the reference ωr
    for c in range(cols):
        out[Z, c] = z[c]
        out[ME, c] = me[c]
        out[YP, c] = y[c]
    for r in range(4):
        for c in range(cols):
            out[O1 + r, c] = obs_b[r, 0] * me[c]
        out[O1 + r, W1] += obs_b[r, 1]
        for c in range(4):
            out[O1 + r, O1 + c] += obs_a[r, c]
    for r in range(3):
        for c in range(cols):
            out[W1 + r, c] = gam[r, 0] * me[c]
        out[W1 + r, size + 1] += gam[r, 1]  # the load mL
        for c in range(3):
            out[W1 + r, W1 + c] += phi[r, c]


#: Lanes (candidates × inertias) squared together, innermost, so the squaring vectorises (16:
#: two 512-bit vectors; measured as fast as 32 and ahead of 64 and 128, with least padding).
LANES = 16
_E = BASE_STATES * BASE_STATES


@njit(cache=True, nogil=True, fastmath={"contract"})  # FMA only; LANES is fixed: no remainder
def linearly_stable(ctrl, phi, gam, obs_a, obs_b, Ts, T1, Tc, inv_t2, ideal, stable):
    """``stable[m, i]``: the unsaturated loop of candidate ``i`` at inertia ``m`` does not grow.

    Each lane's ``F`` is squared ``SQUARINGS`` times with rescaling (no overflow); the lane is
    stable when ``‖F^N‖_max ≤ 1`` or ``F^N`` vanishes, unstable when it grows or turns non-finite.
    """
    M = phi.shape[0]
    n = ctrl.shape[1]
    total = M * n
    matrix = np.zeros((BASE_STATES, BASE_STATES + 2))
    scratch = np.zeros((5, BASE_STATES + 2))
    P = np.zeros((_E, LANES))  # P[r·10 + c, lane]
    S = np.zeros((_E, LANES))
    log_scale = np.zeros(LANES)
    largest = np.zeros(LANES)
    vanished = np.zeros(LANES, dtype=np.bool_)
    bad = np.zeros(LANES, dtype=np.bool_)
    for start in range(0, total, LANES):
        count = min(LANES, total - start)
        P[:, :] = 0.0
        for lane in range(count):
            m, i = divmod(start + lane, n)
            fill_loop_matrix(
                ctrl[0, i], ctrl[1, i], ctrl[2, i], ctrl[3, i], ctrl[4, i], ctrl[5, i], -1,
                phi[m], gam[m], obs_a, obs_b, Ts, T1, Tc, inv_t2[m], ideal, matrix, scratch,
            )  # fmt: skip
            for r in range(BASE_STATES):
                for c in range(BASE_STATES):
                    P[r * BASE_STATES + c, lane] = matrix[r, c]
        log_scale[:] = 0.0
        vanished[:] = False
        bad[:] = False
        for _ in range(SQUARINGS):
            largest[:] = 0.0
            for r in range(BASE_STATES):
                _square_row(P, S, largest, r)
            for lane in range(LANES):
                value = largest[lane]
                if value == 0.0:
                    vanished[lane] = True
                    largest[lane] = 0.0
                elif math.isfinite(value):
                    log_scale[lane] = 2.0 * log_scale[lane] + math.log(value)
                    largest[lane] = 1.0 / value
                else:  # inf or NaN
                    bad[lane] = True
                    largest[lane] = 0.0
            for e in range(_E):
                for lane in range(LANES):
                    P[e, lane] = S[e, lane] * largest[lane]
        for lane in range(count):
            m, i = divmod(start + lane, n)
            stable[m, i] = vanished[lane] or (not bad[lane] and log_scale[lane] <= 0.0)


@njit(cache=True, inline="always", fastmath={"contract"})
def _square_row(P, S, largest, r):
    """Row ``r`` of ``S = P·P`` for every lane, and each lane's largest ``|S|`` so far.

    Ten accumulators per lane stay in registers over the ten products of the row; the largest
    entry propagates NaN (``not (a <= m)`` selects ``a``), so a NaN lane is caught as non-finite.
    """
    top = r * BASE_STATES
    for lane in range(LANES):
        s0 = s1 = s2 = s3 = s4 = s5 = s6 = s7 = s8 = s9 = 0.0
        for k in range(BASE_STATES):
            a = P[top + k, lane]
            row = k * BASE_STATES
            s0 += a * P[row, lane]
            s1 += a * P[row + 1, lane]
            s2 += a * P[row + 2, lane]
            s3 += a * P[row + 3, lane]
            s4 += a * P[row + 4, lane]
            s5 += a * P[row + 5, lane]
            s6 += a * P[row + 6, lane]
            s7 += a * P[row + 7, lane]
            s8 += a * P[row + 8, lane]
            s9 += a * P[row + 9, lane]
        S[top, lane] = s0
        S[top + 1, lane] = s1
        S[top + 2, lane] = s2
        S[top + 3, lane] = s3
        S[top + 4, lane] = s4
        S[top + 5, lane] = s5
        S[top + 6, lane] = s6
        S[top + 7, lane] = s7
        S[top + 8, lane] = s8
        S[top + 9, lane] = s9
        big = largest[lane]
        for value in (s0, s1, s2, s3, s4, s5, s6, s7, s8, s9):
            size = abs(value)
            big = size if not (size <= big) else big
        largest[lane] = big
