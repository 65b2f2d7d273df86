"""A slow, obvious reference implementation of the sampled-data loop and of eq. (23).

Written from ``shared/MODEL.md`` sections 1-6, not from the compiled kernel: one candidate at a
time, one inertia at a time, a Python loop over samples. Between two samples the continuous plant
(eq. 1) and the continuous observer (MODEL.md section 3) are integrated *together* with
``scipy.integrate.solve_ivp`` at tight tolerance, with the torque ``me``, the load ``mL`` and the
measured speed held constant over the sample (zero-order hold). This checks the engine's exact
(matrix-exponential) stepping of both.

The discrete choices (the engine's spec, mirrored here on purpose):

- sample ``k`` at ``t_k = k·Ts``; ``N = round(horizon/Ts)``; every state starts at zero;
- ``ωr`` constant from ``k = 0``; ``mL[k] = load`` from the first sample at or after
  ``load_time``, else 0; measured speed ``w1m[k] = w1(t_k) + noise[k]``;
- derivative feedback at sample ``k``: the observer's current states ``m̂s′``, ``m̂s″``; or, in
  ideal mode, the true ``ṁs = (w1 − w2)/Tc`` and
  ``m̈s = ((me_prev − ms)/T1 − (ms − mL[k−1])/T2)/Tc`` with the torque and load of the previous
  sample (0 before ``k = 0``);
- Structure 3's F(s): lag ``z[k] = a·z[k−1] + (1 − a)·ṁs[k]``, ``a = exp(−Ts/td)``, or a transport
  delay ``z[k] = ṁs[k − round(td/Ts)]`` (0 before ``t = 0``); Structure 2: ``z = ṁs``;
- ``y = w1m + k7·z``; ``me[k] = clip(me[k−1] + Ts·(ki·(ωr − y) − k1·ṁs − k4·m̈s) − kp·(y[k] −
  y[k−1]), ±limit)`` with ``y[−1] = me[−1] = 0``;
- recorded at ``t_k`` (before the step): ``w1, w2, me[k], ms, m̂s``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from scipy.integrate import solve_ivp

# Table 2 of the paper (MODEL.md section 1) and the observer defaults (section 3).
T1_NOMINAL = 0.203
T2_NOMINAL = 0.285
TC_NOMINAL = 0.0026
TORQUE_LIMIT = 3.0
TS = 0.5e-3

RTOL = 1e-12
ATOL = 1e-13


def observer_gains(T1: float, xi: float = 1.0, omega: float = 90.0) -> tuple[float, ...]:
    """q1..q4 of MODEL.md section 3 (eq. 18)."""
    return (
        4.0 * T1 * xi * omega,
        T1 * (4.0 * xi**2 + 2.0) * omega**2,
        4.0 * T1 * xi * omega**3,
        T1 * omega**4,
    )


def pole_placement(structure: int, omega: float, xi: float, t2_scale: float = 1.0) -> dict:
    """Eqs. (9)-(16) as restated in MODEL.md section 2 (written out again here, independently)."""
    T1, T2, Tc = T1_NOMINAL, t2_scale * T2_NOMINAL, TC_NOMINAL
    kp = 4.0 * xi * omega**3 * T1 * T2 * Tc
    ki = omega**4 * T1 * T2 * Tc
    if structure == 1:
        return {
            "kp": kp,
            "ki": ki,
            "k1": (2.0 + 4.0 * xi**2) * omega**2 * T1 * Tc - ki * Tc - T1 / T2 - 1.0,
            "k4": 4.0 * xi * omega * T1 * Tc - kp * Tc,
        }
    gains = {
        "kp": kp,
        "ki": ki,
        "k1": (1.0 + 4.0 * xi**2) * omega**2 * T1 * Tc - T1 / T2 - 1.0,
        "k7": 1.0 / (omega**2 * T2) - Tc,
    }
    return gains  # Structure 3: the caller adds td (the reduced model ignores the delay)


def _load_index(load_time: float, Ts: float) -> int:
    """First sample k with k·Ts >= load_time (a hair of slack for 0.15/0.0005 and the like)."""
    return int(math.ceil(load_time / Ts - 1e-9))


def reference_response(
    structure: int,
    gains: Mapping[str, float],
    t2_scale: float = 1.0,
    scenario=None,
    noise: Sequence[float] | np.ndarray | None = None,
    delay: str = "lag",
    ideal: bool = False,
    *,
    observer_xi: float = 1.0,
    observer_omega: float = 90.0,
    observer_euler: bool = False,
    T1: float = T1_NOMINAL,
    T2n: float = T2_NOMINAL,
    Tc: float = TC_NOMINAL,
    torque_limit: float = TORQUE_LIMIT,
) -> dict[str, np.ndarray]:
    """Closed-loop response of one gain set at one inertia ``T2 = t2_scale·T2n``.

    ``scenario`` is anything with ``horizon, Ts, wref, load, load_time`` attributes (e.g. the
    engine's ``Scenario``); ``noise`` is the measurement noise per sample (length N) or None.
    ``observer_euler`` steps the observer by forward Euler instead of integrating it.
    Returns arrays ``t, w1, w2, me, ms, ms_hat, load`` of length N.
    """
    horizon = scenario.horizon
    Ts = scenario.Ts
    wr = scenario.wref
    N = int(round(horizon / Ts))
    k_load = _load_index(scenario.load_time, Ts)
    mL = np.array([scenario.load if k >= k_load else 0.0 for k in range(N)])
    nz = np.zeros(N) if noise is None else np.asarray(noise, dtype=float)
    assert nz.shape == (N,)

    T2 = t2_scale * T2n
    q1, q2, q3, q4 = observer_gains(T1, observer_xi, observer_omega)
    kp = gains["kp"]
    ki = gains["ki"]
    k1 = gains["k1"]
    k4 = gains["k4"] if structure == 1 else 0.0
    k7 = gains["k7"] if structure in (2, 3) else 0.0
    td = gains["td"] if structure == 3 else None
    a = math.exp(-Ts / td) if structure == 3 and delay == "lag" else 0.0
    d_steps = int(round(td / Ts)) if structure == 3 and delay == "transport" else 0

    def observer_rhs(obs, me, w1m):
        w1h, msh, dmsh, ddmsh = obs
        e = w1m - w1h
        return [(me - msh + q1 * e) / T1, dmsh - q2 * e, ddmsh - q3 * e, -q4 * e]

    # Plant state (eq. 1) and observer state (section 3), all zero at t = 0.
    w1 = w2 = ms = 0.0
    obs = [0.0, 0.0, 0.0, 0.0]
    me_prev = 0.0
    y_prev = 0.0
    z = 0.0
    dms_history: list[float] = []
    out = {name: np.zeros(N) for name in ("w1", "w2", "me", "ms", "ms_hat")}

    for k in range(N):
        w1m = w1 + nz[k]
        if ideal:
            mL_before = mL[k - 1] if k > 0 else 0.0
            dms = (w1 - w2) / Tc
            ddms = ((me_prev - ms) / T1 - (ms - mL_before) / T2) / Tc
        else:
            dms = obs[2]
            ddms = obs[3]
        dms_history.append(dms)
        if structure == 2:
            z = dms
        elif structure == 3 and delay == "lag":
            z = a * z + (1.0 - a) * dms
        elif structure == 3:
            z = dms_history[k - d_steps] if k - d_steps >= 0 else 0.0
        y = w1m + k7 * z
        me = me_prev + Ts * (ki * (wr - y) - k1 * dms - k4 * ddms) - kp * (y - y_prev)
        me = min(max(me, -torque_limit), torque_limit)

        out["w1"][k], out["w2"][k], out["me"][k], out["ms"][k] = w1, w2, me, ms
        out["ms_hat"][k] = obs[1]

        load_k = mL[k]

        def rhs(_t, s, me=me, load_k=load_k, w1m=w1m):
            x1, x2, x3 = s[0], s[1], s[2]
            plant = [(me - x3) / T1, (x3 - load_k) / T2, (x1 - x2) / Tc]
            if observer_euler:
                return plant
            return plant + observer_rhs(s[3:], me, w1m)

        state0 = [w1, w2, ms] if observer_euler else [w1, w2, ms, *obs]
        sol = solve_ivp(rhs, (k * Ts, (k + 1) * Ts), state0, method="DOP853", rtol=RTOL, atol=ATOL)
        assert sol.success, sol.message
        final = sol.y[:, -1]
        w1, w2, ms = float(final[0]), float(final[1]), float(final[2])
        if observer_euler:
            rate = observer_rhs(obs, me, w1m)
            obs = [o + Ts * r for o, r in zip(obs, rate, strict=True)]
        else:
            obs = [float(v) for v in final[3:]]
        me_prev = me
        y_prev = y

    out["t"] = np.arange(N) * Ts
    out["load"] = mL
    return out


def reference_objective(
    structure: int,
    gains: Mapping[str, float],
    scenario=None,
    noise: np.ndarray | None = None,
    delay: str = "lag",
    ideal: bool = False,
    inertia: tuple[float, float] = (1.0, 3.6),
    weights: Sequence[float] = (0.8, 0.8, 0.8, 0.8, 0.2, 0.2),
    squared: bool = False,
) -> float:
    """Eq. (23) (MODEL.md section 6) from two reference runs at ``inertia``.

    ``noise`` is ``(2, N)`` (one row per inertia) or None.
    """
    runs = [
        reference_response(
            structure,
            gains,
            scale,
            scenario,
            None if noise is None else noise[lane],
            delay=delay,
            ideal=ideal,
        )
        for lane, scale in enumerate(inertia)
    ]
    nominal, robust = runs
    wr = scenario.wref
    mL = nominal["load"]

    def err(v: np.ndarray) -> float:
        return float(np.mean(v * v if squared else np.abs(v)))

    terms = (
        err(wr - nominal["w2"]),
        err(nominal["w1"] - nominal["w2"]),
        err(nominal["w1"] - robust["w1"]),
        err(nominal["w2"] - robust["w2"]),
        err(nominal["me"] - mL),
        err(robust["me"] - mL),
    )
    return float(sum(w * t for w, t in zip(weights, terms, strict=True)))


def reference_loop_matrix(
    structure: int,
    gains: Mapping[str, float],
    t2_scale: float = 1.0,
    ideal: bool = False,
    Ts: float = TS,
) -> np.ndarray:
    """The unsaturated sampled-data loop as one linear map ``x[k+1] = F·x[k]`` (zero inputs).

    State ``[w1, w2, ms, ŵ1, m̂s, m̂s′, m̂s″, me, y_prev, z]``; the per-sample operations are the
    ones of :func:`reference_response` (lag delay only), the continuous part stepped with the
    matrix exponential of the joint plant + observer equations. The loop (without the torque
    limit) is asymptotically stable iff every eigenvalue of ``F`` lies inside the unit circle.
    """
    from scipy.linalg import expm

    T1, T2, Tc = T1_NOMINAL, t2_scale * T2_NOMINAL, TC_NOMINAL
    q1, q2, q3, q4 = observer_gains(T1)
    kp, ki, k1 = gains["kp"], gains["ki"], gains["k1"]
    k4 = gains["k4"] if structure == 1 else 0.0
    k7 = gains["k7"] if structure in (2, 3) else 0.0
    a = math.exp(-Ts / gains["td"]) if structure == 3 else 0.0

    def continuous(s, me, w1m):
        w1, w2, ms, w1h, msh, dmsh, ddmsh = s
        e = w1m - w1h
        return np.array(
            [
                (me - ms) / T1,
                ms / T2,
                (w1 - w2) / Tc,
                (me - msh + q1 * e) / T1,
                dmsh - q2 * e,
                ddmsh - q3 * e,
                -q4 * e,
            ]
        )

    # Joint continuous system with held inputs [me, w1m], augmented for the exact ZOH step.
    aug = np.zeros((9, 9))
    for j in range(9):
        unit = np.zeros(9)
        unit[j] = 1.0
        aug[:7, j] = continuous(unit[:7], unit[7], unit[8])
    step = expm(aug * Ts)

    def one_sample(x):
        w1, w2, ms, _, _, dmsh, ddmsh, me, y_prev, z = x
        if ideal:
            dms, ddms = (w1 - w2) / Tc, ((me - ms) / T1 - ms / T2) / Tc
        else:
            dms, ddms = dmsh, ddmsh
        z_new = a * z + (1.0 - a) * dms if structure != 1 else 0.0
        y = w1 + k7 * z_new
        me_new = me + Ts * (-ki * y - k1 * dms - k4 * ddms) - kp * (y - y_prev)
        continuous_next = step[:7] @ np.concatenate([x[:7], [me_new, w1]])
        return np.concatenate([continuous_next, [me_new, y, z_new]])

    return np.column_stack([one_sample(col) for col in np.eye(10)])


def spectral_radius(
    structure: int, gains: Mapping[str, float], t2_scale: float = 1.0, **kw
) -> float:
    """Largest |eigenvalue| of :func:`reference_loop_matrix`."""
    return float(
        np.abs(np.linalg.eigvals(reference_loop_matrix(structure, gains, t2_scale, **kw))).max()
    )
