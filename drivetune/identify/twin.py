"""The twin's plant in open loop: the bench plant driven by the recorded torque.

The twin is the engine's model of the bench (MODEL.md section 13), not a second one: the linear
part — eq. (1) with shaft damping ``Dc``, viscous friction ``b1``, ``b2`` and the first-order
current loop ``Ti`` — is :func:`drivetune.engine.discretize.bench_plant_matrices`, stepped
exactly (ZOH); Coulomb friction ``c·tanh(ω/ε)`` is integrated by the engine's own Lawson RK4
(:func:`drivetune.engine.bench_kernel._lawson_step`) in
:data:`~drivetune.engine.simulation.COULOMB_SUBSTEPS` steps per sample, as the closed-loop bench
kernel does. The bench's torque reference ``me`` reaches the current loop through a computation
delay of ``d`` samples::

    Ti·dme,applied/dt = me(t − d·Ts) − me,applied        (Ti = 0: applied = delayed reference)

so the state is ``[w1, w2, ms, me_applied, θ1]`` and the inputs, held over a sample, are the
delayed reference and the load torque.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numba import njit

from drivetune.engine import target
from drivetune.engine.bench_kernel import _affine, _lawson_step
from drivetune.engine.discretize import bench_plant_matrices, zoh
from drivetune.engine.simulation import COULOMB_SUBSTEPS

# numba fixes its target at the first @njit decoration, which is at import: set it before.
target.prefer_512_bit_vectors()

#: The parameters :func:`~drivetune.identify.fit.identify` can fit, in this order: the time
#: constants (fitted in logarithms) and the damping and friction coefficients (fitted as they
#: are, ``>= 0``).
TIME_CONSTANTS = ("T1", "T2", "Tc", "Ti")
COEFFICIENTS = ("Dc", "b1", "b2", "c1", "c2")
FITTABLE = TIME_CONSTANTS + COEFFICIENTS


@dataclass(frozen=True)
class TwinParameters:
    """The twin's plant: time constants (s), current-loop lag (s), delay (samples), shaft
    damping and friction (p.u.; the engine's :class:`~drivetune.engine.parameters.Plant`
    fields of the same names).

    ``T2`` is the bench's load time constant as one machine has it (no inertia scale).
    """

    T1: float = 0.203
    T2: float = 0.285
    Tc: float = 0.0026
    Ti: float = 0.0
    delay_samples: int = 0
    Dc: float = 0.0
    b1: float = 0.0
    b2: float = 0.0
    c1: float = 0.0
    c2: float = 0.0
    friction_width: float = 0.001

    def with_values(self, **values: Any) -> TwinParameters:
        return TwinParameters(**{**asdict(self), **values})

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def discrete_twin(params: TwinParameters, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """``Φ, Γ`` of the twin's linear part over ``Ts``: state ``[w1, w2, ms, me_applied, θ1]``,
    inputs ``[me delayed, mL]``."""
    return zoh(*_continuous(params), Ts)


def _continuous(params: TwinParameters) -> tuple[np.ndarray, np.ndarray]:
    p = params
    return bench_plant_matrices(p.T1, p.T2, p.Tc, p.Dc, p.b1, p.b2, p.Ti)


def open_loop_response(
    params: TwinParameters, torque: np.ndarray, load: np.ndarray, Ts: float
) -> tuple[np.ndarray, np.ndarray]:
    """The twin's speeds ``w1, w2`` at every sample ``t_k = k·Ts`` from rest.

    ``torque[k]`` is the torque reference recorded at sample ``k`` and ``load[k]`` the load
    torque over sample ``k``.
    """
    A, B = _continuous(params)
    h = Ts / COULOMB_SUBSTEPS
    phi, gam = zoh(A, B, Ts)
    sub_phi, sub_gam = zoh(A, B, h)
    half_phi, half_gam = zoh(A, B, h / 2.0)
    steps = torque.size
    delayed = np.zeros(steps)
    d = params.delay_samples
    delayed[d:] = torque[: steps - d] if d else torque
    speeds = np.empty((steps, 2))
    coulomb = params.c1 > 0.0 or params.c2 > 0.0
    _recur(
        phi, gam, sub_phi, sub_gam, half_phi, half_gam,
        params.c1 / params.T1, params.c2 / params.T2, 1.0 / params.friction_width, h,
        COULOMB_SUBSTEPS if coulomb else 0,
        np.ascontiguousarray(delayed), np.ascontiguousarray(load, dtype=np.float64), speeds,
    )  # fmt: skip
    if not math.isfinite(float(speeds[-1, 0] + speeds[-1, 1])):
        speeds[~np.isfinite(speeds)] = 1e6  # a diverging candidate: large, finite residuals
    return speeds[:, 0], speeds[:, 1]


@njit(cache=True, nogil=True)
def _recur(  # type: ignore[no-untyped-def]
    phi, gam, sub_phi, sub_gam, half_phi, half_gam,
    coulomb_motor, coulomb_load, inv_width, h, substeps, torque, load, speeds,
):  # fmt: skip
    """Step the twin from rest, recording ``x[k][0:2]``: exactly with ``substeps = 0``, else
    by the engine's Lawson RK4 with Coulomb friction."""
    S = phi.shape[0]
    x = np.zeros(S)
    tmp = np.zeros(S)
    stages = np.zeros((4, 2))
    flows = np.zeros((2, S))
    for k in range(torque.shape[0]):
        speeds[k, 0] = x[0]
        speeds[k, 1] = x[1]
        if substeps == 0:
            _affine(phi, gam, x, torque[k], load[k], tmp)
            for r in range(S):
                x[r] = tmp[r]
        else:
            for _ in range(substeps):
                _lawson_step(
                    x, (sub_phi, sub_gam), (half_phi, half_gam), torque[k], load[k],
                    coulomb_motor, coulomb_load, inv_width, h, stages, flows, tmp,
                )  # fmt: skip
