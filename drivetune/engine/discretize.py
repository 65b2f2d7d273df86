"""Exact zero-order-hold discretisation of the plant (eq. 1) and of the observer (eqs. 17-22).

Between two samples the torque ``me`` and the load ``mL`` are constant, so the linear plant is
stepped exactly with the matrix exponential of the augmented matrix ``[[A, B], [0, 0]]·Ts``
(MODEL.md section 4).

The exponential is :func:`drivetune.engine.matrix_exponential.expm`, not ``scipy.linalg.expm``:
scipy's goes through BLAS and LAPACK, whose kernels OpenBLAS picks per CPU, and the last bits of
every score then depended on the machine (an AVX-512 Xeon and an AVX2 EPYC disagreed at 1e-15,
enough to fail a committed baseline's fingerprint). Plain IEEE arithmetic in a fixed order
gives the same bits on every machine.
"""

from __future__ import annotations

import numpy as np

from drivetune.engine.matrix_exponential import expm
from drivetune.engine.parameters import Observer


def plant_matrices(T1: float, T2: float, Tc: float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous plant of eq. (1): state ``[w1, w2, ms]``, inputs ``[me, mL]``.

    ``T1·dw1/dt = me − ms``, ``T2·dw2/dt = ms − mL``, ``Tc·dms/dt = w1 − w2``.
    """
    A = np.array(
        [[0.0, 0.0, -1.0 / T1], [0.0, 0.0, 1.0 / T2], [1.0 / Tc, -1.0 / Tc, 0.0]], dtype=np.float64
    )
    B = np.array([[1.0 / T1, 0.0], [0.0, -1.0 / T2], [0.0, 0.0]], dtype=np.float64)
    return A, B


#: Number of states of the bench plant (:func:`bench_plant_matrices`).
BENCH_STATES = 5


def bench_plant_matrices(
    T1: float, T2: float, Tc: float, Dc: float, b1: float, b2: float, Ti: float
) -> tuple[np.ndarray, np.ndarray]:
    """The linear part of the bench plant (MODEL.md section 13), Coulomb friction left out.

    State ``[w1, w2, ms, me_applied, θ1]``, inputs ``[me_cmd, mL]``::

        T1·dw1/dt = me_applied − ms − Dc·(w1 − w2) − b1·w1
        T2·dw2/dt = ms + Dc·(w1 − w2) − mL − b2·w2
        Tc·dms/dt = w1 − w2
        Ti·dme_applied/dt = me_cmd − me_applied        (Ti > 0)
        dθ1/dt = w1                                    (the motor encoder's angle, p.u.·s)

    With ``Ti = 0`` the applied torque is the command: ``me_cmd`` drives ``w1`` directly and the
    ``me_applied`` state stays zero. With every effect zero the first three rows are eq. (1).
    """
    A = np.zeros((BENCH_STATES, BENCH_STATES))
    B = np.zeros((BENCH_STATES, 2))
    A[0, 0], A[0, 1], A[0, 2] = -(Dc + b1) / T1, Dc / T1, -1.0 / T1
    A[1, 0], A[1, 1], A[1, 2] = Dc / T2, -(Dc + b2) / T2, 1.0 / T2
    A[2, 0], A[2, 1] = 1.0 / Tc, -1.0 / Tc
    A[4, 0] = 1.0
    B[1, 1] = -1.0 / T2
    if Ti > 0.0:
        A[0, 3] = 1.0 / T1
        A[3, 3], B[3, 0] = -1.0 / Ti, 1.0 / Ti
    else:
        B[0, 0] = 1.0 / T1
    return A, B


def observer_matrices(T1: float, observer: Observer) -> tuple[np.ndarray, np.ndarray]:
    """Continuous observer: state ``[ŵ1, m̂s, m̂s′, m̂s″]``, inputs ``[me, w1 measured]``.

    With ``e = w1 − ŵ1`` (MODEL.md section 3):
    ``dŵ1 = (me − m̂s + q1·e)/T1``, ``dm̂s = m̂s′ − q2·e``, ``dm̂s′ = m̂s″ − q3·e``,
    ``dm̂s″ = −q4·e``.
    """
    q1, q2, q3, q4 = observer.gains(T1)
    A = np.array(
        [
            [-q1 / T1, -1.0 / T1, 0.0, 0.0],
            [q2, 0.0, 1.0, 0.0],
            [q3, 0.0, 0.0, 1.0],
            [q4, 0.0, 0.0, 0.0],
        ],
        dtype=np.float64,
    )
    B = np.array([[1.0 / T1, q1 / T1], [0.0, -q2], [0.0, -q3], [0.0, -q4]], dtype=np.float64)
    return A, B


def zoh(A: np.ndarray, B: np.ndarray, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation with inputs held over ``Ts``: ``x⁺ = Φ·x + Γ·u``."""
    n, m = B.shape
    augmented = np.zeros((n + m, n + m))
    augmented[:n, :n] = A
    augmented[:n, n:] = B
    exponential = expm(augmented * Ts)
    return np.ascontiguousarray(exponential[:n, :n]), np.ascontiguousarray(exponential[:n, n:])


def euler(A: np.ndarray, B: np.ndarray, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Forward-Euler discretisation: ``x⁺ = (I + A·Ts)·x + B·Ts·u``."""
    return np.eye(A.shape[0]) + A * Ts, B * Ts


def discrete_observer(T1: float, observer: Observer, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """The observer as run by the controller, by its configured discretisation."""
    A, B = observer_matrices(T1, observer)
    return (zoh if observer.discretisation == "zoh" else euler)(A, B, Ts)
