"""Response metrics computed from sampled arrays (eqs. 24-25, Fig. 8; MODEL.md section 8).

Like python-control's ``step_info``, these take arrays, not a simulator. Integrals are the
rectangle rule over the samples (``Σ · Ts``), consistent with the sampled objective. Metrics that
do not exist for a response (a settling time that is never reached) are ``None``.
"""

from __future__ import annotations

import numpy as np

from drivetune.engine.parameters import ObjectiveWeights

Metrics = dict[str, float | None]
"""Metrics of one response by name (``None`` where a metric does not exist for it)."""

#: Band of the settling and recovery times, as a fraction of the reference.
SETTLING_BAND = 0.02


def _last_outside(error: np.ndarray, band: float) -> int | None:
    """Index after the last sample outside ``±band``: 0 if always inside, None if never settles."""
    outside = np.flatnonzero(np.abs(error) > band)
    if outside.size == 0:
        return 0
    if outside[-1] == error.size - 1:
        return None
    return int(outside[-1] + 1)


def response_metrics(
    t: np.ndarray,
    wref: np.ndarray,
    omega_motor: np.ndarray,
    omega_load: np.ndarray,
    torque_motor: np.ndarray,
    torque_shaft: np.ndarray,
    *,
    load_step_index: int,
    torque_limit: float,
    Ts: float,
) -> Metrics:
    """Metrics of one response (1-D arrays over the same samples).

    Returns RMSE and ITAE of tracking (ωr − ω2) and torsion (ω1 − ω2) (eqs. 24-25); the
    overshoot of ω2 (%) and its 2 % settling time before the load step; the speed dip and the 2 %
    recovery time after it; peak |me| and |ms|; and the time spent at the torque limit.
    """
    tracking = wref - omega_load
    torsion = omega_motor - omega_load
    reference = float(wref[0]) if wref.size else 0.0
    band = SETTLING_BAND * abs(reference)
    before = slice(0, load_step_index)
    after = slice(load_step_index, None)
    metrics: Metrics = {
        "rmse_track": float(np.sqrt(np.mean(tracking**2))),
        "rmse_tors": float(np.sqrt(np.mean(torsion**2))),
        "itae_track": float(np.sum(t * np.abs(tracking)) * Ts),
        "itae_tors": float(np.sum(t * np.abs(torsion)) * Ts),
        "overshoot_pct": None,
        "settling_time": None,
        "load_dip": None,
        "recovery_time": None,
        "peak_torque_motor": float(np.max(np.abs(torque_motor))),
        "peak_torque_shaft": float(np.max(np.abs(torque_shaft))),
        "time_at_torque_limit": float(
            np.count_nonzero(np.abs(torque_motor) >= torque_limit * (1.0 - 1e-12)) * Ts
        ),
    }
    if reference != 0.0 and load_step_index > 0:
        start = omega_load[before]
        metrics["overshoot_pct"] = float(
            max(0.0, (start.max() - reference) / abs(reference)) * 100.0
        )
        settled = _last_outside(tracking[before], band)
        metrics["settling_time"] = None if settled is None else float(t[settled])
    if reference != 0.0 and load_step_index < t.size:
        loaded = omega_load[after]
        metrics["load_dip"] = float(reference - loaded.min())
        recovered = _last_outside(tracking[after], band)
        metrics["recovery_time"] = None if recovered is None else float(recovered * Ts)
    return metrics


def bench_objective(
    wref: np.ndarray,
    omega_motor: np.ndarray,
    omega_load: np.ndarray,
    torque_motor: np.ndarray,
    load: np.ndarray,
    weights: ObjectiveWeights | None = None,
) -> float:
    """The part of eq. (23) one configuration measures: nominal tracking, torsion and effort.

    ``J = w_track·mean|ωr − ω2| + w_tors·mean|ω1 − ω2| + w_effort·mean|me − mL|`` over the
    samples (MODEL.md section 6 without the two robust terms, which need a second inertia);
    0.8, 0.8 and 0.2 by default. A bench study scores measured traces and the model's
    predictions of them with this one function.
    """
    w = weights or ObjectiveWeights()
    return float(
        w.tracking * np.mean(np.abs(wref - omega_load))
        + w.torsion * np.mean(np.abs(omega_motor - omega_load))
        + w.effort_nominal * np.mean(np.abs(torque_motor - load))
    )


def expected_abs_with_noise(x: np.ndarray, sigma: float) -> np.ndarray:
    """``E|x + n|`` for ``n ~ N(0, σ²)``: ``x·erf(x/(σ√2)) + σ·√(2/π)·exp(−x²/(2σ²))`` (the
    mean of a folded normal); ``|x|`` for σ = 0."""
    if sigma <= 0.0:
        magnitude: np.ndarray = np.abs(x)
        return magnitude
    from scipy.special import erf  # loaded on first use

    z = x / (sigma * np.sqrt(2.0))
    expected: np.ndarray = x * erf(z) + sigma * np.sqrt(2.0 / np.pi) * np.exp(-(z**2))
    return expected


def expected_measured_bench_objective(
    wref: np.ndarray,
    omega_motor: np.ndarray,
    omega_load: np.ndarray,
    torque_motor: np.ndarray,
    load: np.ndarray,
    noise_sigma: float,
    weights: ObjectiveWeights | None = None,
) -> float:
    """The expectation of :func:`bench_objective` of traces whose speeds are *measured* with
    independent Gaussian noise of σ = ``noise_sigma`` on ω1 and on ω2, given the true speeds.

    A bench records noisy speeds, so its J carries the noise's ``E|x + n| > |x|`` in both speed
    terms: ``ωr − ω2 − n2`` (σ) and ``ω1 − ω2 + n1 − n2`` (σ√2). A twin's noise-free states
    scored with :func:`bench_objective` sit below every measurement by that bias (1–3 % at
    σ = 0.002); this is the like-for-like prediction. The effort term is the controller's own
    output, the same on both sides.
    """
    w = weights or ObjectiveWeights()
    return float(
        w.tracking * np.mean(expected_abs_with_noise(wref - omega_load, noise_sigma))
        + w.torsion
        * np.mean(expected_abs_with_noise(omega_motor - omega_load, noise_sigma * np.sqrt(2.0)))
        + w.effort_nominal * np.mean(np.abs(torque_motor - load))
    )
