"""The twin's plant in open loop: eq. (1) driven by the recorded torque, stepped exactly.

The bench's torque reference ``me`` reaches the shaft through a computation delay of ``d``
samples and a first-order current loop (MODEL.md section 13)::

    Ti·dme,applied/dt = me(t − d·Ts) − me,applied        (Ti = 0: applied = delayed reference)

so the twin's state is ``[w1, w2, ms]`` (plus ``me,applied`` when ``Ti > 0``), its inputs the
delayed reference and the load torque, both held over a sample, and it is stepped with the
engine's exact zero-order-hold discretisation (:func:`drivetune.engine.discretize.zoh`).

Friction and shaft damping are not in the twin yet: they come with the engine's model of them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numba import njit

from drivetune.engine.discretize import plant_matrices, zoh

#: The parameters :func:`~drivetune.identify.fit.identify` can fit, in this order.
FITTABLE = ("T1", "T2", "Tc", "Ti")


@dataclass(frozen=True)
class TwinParameters:
    """The twin's plant: time constants (s), current-loop lag (s) and delay (samples).

    ``T2`` is the bench's load time constant as one machine has it (no inertia scale).
    """

    T1: float = 0.203
    T2: float = 0.285
    Tc: float = 0.0026
    Ti: float = 0.0
    delay_samples: int = 0

    def with_values(self, **values: Any) -> TwinParameters:
        return TwinParameters(**{**asdict(self), **values})

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def discrete_twin(params: TwinParameters, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """``Φ, Γ`` of the twin over one sample: state ``[w1, w2, ms(, me_applied)]``, inputs
    ``[me delayed, mL]``."""
    A, B = plant_matrices(params.T1, params.T2, params.Tc)
    if params.Ti > 0.0:
        lagged_A = np.zeros((4, 4))
        lagged_A[:3, :3] = A
        lagged_A[0, 3] = 1.0 / params.T1  # the applied torque drives the motor
        lagged_A[3, 3] = -1.0 / params.Ti
        lagged_B = np.zeros((4, 2))
        lagged_B[1, 1] = B[1, 1]  # the load torque on the load
        lagged_B[3, 0] = 1.0 / params.Ti
        A, B = lagged_A, lagged_B
    return zoh(A, B, Ts)


def open_loop_response(
    params: TwinParameters, torque: np.ndarray, load: np.ndarray, Ts: float
) -> tuple[np.ndarray, np.ndarray]:
    """The twin's speeds ``w1, w2`` at every sample ``t_k = k·Ts`` from rest.

    ``torque[k]`` is the torque reference recorded at sample ``k`` and ``load[k]`` the load
    torque over sample ``k``.
    """
    phi, gamma = discrete_twin(params, Ts)
    steps = torque.size
    delayed = np.zeros(steps)
    d = params.delay_samples
    delayed[d:] = torque[: steps - d] if d else torque
    inputs = np.ascontiguousarray((gamma @ np.vstack((delayed, load))).T)  # (N, states)
    speeds = np.empty((steps, 2))
    _recur(np.ascontiguousarray(phi), inputs, speeds)
    return speeds[:, 0], speeds[:, 1]


@njit(cache=True, nogil=True)
def _recur(phi, inputs, speeds):  # type: ignore[no-untyped-def]
    """``x[k+1] = Φ·x[k] + inputs[k]`` from ``x[0] = 0``, recording ``x[k][0:2]``."""
    n = phi.shape[0]
    x = np.zeros(n)
    nxt = np.zeros(n)
    for k in range(inputs.shape[0]):
        speeds[k, 0] = x[0]
        speeds[k, 1] = x[1]
        for i in range(n):
            total = inputs[k, i]
            for j in range(n):
                total += phi[i, j] * x[j]
            nxt[i] = total
        x, nxt = nxt, x
