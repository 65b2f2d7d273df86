"""A slow, obvious reference of the sampled-data loop with the bench's imperfections.

Written from ``shared/MODEL.md`` section 13 (the sibling of :mod:`testsupport.reference`, which
holds the ideal loop), not from the compiled kernel: one gain set at one inertia, a Python loop
over samples, and between samples the nonlinear continuous plant and the continuous observer
integrated together by ``scipy.integrate.solve_ivp`` (DOP853, tight tolerances) with the inputs
held:

    T1·dω1/dt = me_applied − ms − Dc·(ω1 − ω2) − b1·ω1 − c1·tanh(ω1/ε)
    T2·dω2/dt = ms + Dc·(ω1 − ω2) − mL − b2·ω2 − c2·tanh(ω2/ε)
    Tc·dms/dt = ω1 − ω2
    Ti·dme_applied/dt = u − me_applied       (Ti = 0: me_applied = u)
    dθ1/dt = ω1

The discrete choices (the engine's spec, mirrored here on purpose):

- ``u[k]``, the torque reaching the current loop, is the command of sample ``k − d`` (0 before);
- the speed the controller sees: ``(⌊θ1[k]/q⌋ − ⌊θ1[k−1]/q⌋)·q/Ts`` (``⌊θ1[−1]/q⌋ = 0``),
  ``q = 2π/(N·ωN)``, then the noise; without an encoder, ``ω1(t_k)`` plus the noise;
- the observer integrates with the command of sample ``k`` and the measured speed held;
- recorded ``me`` is the applied torque at ``t_k``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from testsupport.reference import (
    ATOL,
    RTOL,
    T1_NOMINAL,
    T2_NOMINAL,
    TC_NOMINAL,
    TORQUE_LIMIT,
    _load_index,
    observer_gains,
)


def bench_reference_response(
    structure: int,
    gains: Mapping[str, float],
    t2_scale: float,
    scenario,
    noise: Sequence[float] | np.ndarray | None = None,
    *,
    Dc: float = 0.0,
    b1: float = 0.0,
    b2: float = 0.0,
    c1: float = 0.0,
    c2: float = 0.0,
    width: float = 1e-3,
    Ti: float = 0.0,
    pulses: int = 0,
    rated_speed: float = 0.0,
    delay_samples: int = 0,
    T1: float = T1_NOMINAL,
    T2n: float = T2_NOMINAL,
    Tc: float = TC_NOMINAL,
    torque_limit: float = TORQUE_LIMIT,
) -> dict[str, np.ndarray]:
    """Closed-loop response of one gain set at ``T2 = t2_scale·T2n`` on the simulated bench.

    ``scenario`` has ``horizon, Ts, wref, load, load_time``; Structure 3 uses the lag F(s).
    Returns arrays ``t, w1, w2, me, ms, ms_hat, load`` of length N.
    """
    Ts = scenario.Ts
    N = int(round(scenario.horizon / Ts))
    k_load = _load_index(scenario.load_time, Ts)
    mL = np.array([scenario.load if k >= k_load else 0.0 for k in range(N)])
    nz = np.zeros(N) if noise is None else np.asarray(noise, dtype=float)
    T2 = t2_scale * T2n
    q1, q2, q3, q4 = observer_gains(T1)
    kp, ki, k1 = gains["kp"], gains["ki"], gains["k1"]
    k4 = gains["k4"] if structure == 1 else 0.0
    k7 = gains["k7"] if structure in (2, 3) else 0.0
    a = math.exp(-Ts / gains["td"]) if structure == 3 else 0.0
    q = 2.0 * math.pi / (pulses * rated_speed) if pulses else 0.0

    def rhs(_t, s, u, load_k, me_cmd, w1m):
        w1, w2, ms, ma, _theta, w1h, msh, dmsh, ddmsh = s
        torque = ma if Ti > 0.0 else u
        e = w1m - w1h
        return [
            (torque - ms - Dc * (w1 - w2) - b1 * w1 - c1 * math.tanh(w1 / width)) / T1,
            (ms + Dc * (w1 - w2) - load_k - b2 * w2 - c2 * math.tanh(w2 / width)) / T2,
            (w1 - w2) / Tc,
            (u - ma) / Ti if Ti > 0.0 else 0.0,
            w1,
            (me_cmd - msh + q1 * e) / T1,
            dmsh - q2 * e,
            ddmsh - q3 * e,
            -q4 * e,
        ]

    s = [0.0] * 9
    commands: list[float] = []
    me_prev = y_prev = z = 0.0
    count_prev = 0
    out = {name: np.zeros(N) for name in ("w1", "w2", "me", "ms", "ms_hat")}
    for k in range(N):
        if q:
            count = math.floor(s[4] / q)
            measured = (count - count_prev) * q / Ts
            count_prev = count
        else:
            measured = s[0]
        w1m = measured + nz[k]
        dms, ddms = s[7], s[8]
        if structure == 2:
            z = dms
        elif structure == 3:
            z = a * z + (1.0 - a) * dms
        y = w1m + k7 * z
        me = me_prev + Ts * (ki * (scenario.wref - y) - k1 * dms - k4 * ddms) - kp * (y - y_prev)
        me = min(max(me, -torque_limit), torque_limit)
        commands.append(me)
        u = commands[k - delay_samples] if k >= delay_samples else 0.0
        out["w1"][k], out["w2"][k], out["ms"][k] = s[0], s[1], s[2]
        out["me"][k] = s[3] if Ti > 0.0 else u
        out["ms_hat"][k] = s[6]
        sol = solve_ivp(
            rhs,
            (k * Ts, (k + 1) * Ts),
            s,
            method="DOP853",
            rtol=RTOL,
            atol=ATOL,
            args=(u, mL[k], me, w1m),
        )
        assert sol.success, sol.message
        s = [float(v) for v in sol.y[:, -1]]
        me_prev, y_prev = me, y
    out["t"] = np.arange(N) * Ts
    out["load"] = mL
    return out


def bench_reference_of(structure: int, gains, t2_scale: float, plant, scenario, noise=None):
    """:func:`bench_reference_response` with the effects read from an engine ``Plant`` and
    ``Scenario`` (their MODEL.md section 13 fields)."""
    return bench_reference_response(
        structure, gains, t2_scale, scenario, noise, Dc=plant.Dc, b1=plant.b1, b2=plant.b2,
        c1=plant.c1, c2=plant.c2, width=plant.friction_width, Ti=plant.Ti,
        pulses=scenario.encoder_pulses, rated_speed=scenario.rated_speed,
        delay_samples=scenario.delay_samples,
    )  # fmt: skip
