"""Stability over a load-inertia sweep: the paper's reduced poles (Fig. 9) and, beyond the paper,
the eigenvalues of the complete linearised sampled-data loop (MODEL.md section 10).

The complete loop is the kernel's loop without the torque limit: plant (exact ZOH), observer,
the velocity-form controller (its integrator state is the torque), ``y_prev`` and Structure 3's
lag state — or a shift register for the transport delay. Its state is

    v = [w1, w2, ms, ŵ1, m̂s, m̂s′, m̂s″, me, y_prev, z | delay register…]

and one sample maps ``v⁺ = F·v + G·[ωr, mL]`` (G is exact in observer mode).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from drivetune.engine.design import characteristic_polynomial
from drivetune.engine.errors import EngineError
from drivetune.engine.linear import BASE_STATES, MAX_LOOP_STATES, fill_loop_matrix
from drivetune.engine.parameters import GAIN_NAMES, DelayKind, Observer, Plant, check_structure
from drivetune.engine.simulation import (
    check_scales,
    controller_coefficients,
    gains_vector,
    loop_matrices,
)


@dataclass(frozen=True)
class LinearLoop:
    """``v⁺ = F·v + G·u`` with ``u = [ωr, mL]`` over one sample of length ``Ts``."""

    F: np.ndarray
    G: np.ndarray
    Ts: float


def linear_loop(
    structure: int,
    gains: Mapping[str, float],
    *,
    plant: Plant | None = None,
    observer: Observer | None = None,
    Ts: float = 0.5e-3,
    t2_scale: float = 1.0,
    delay: DelayKind = "lag",
    ideal_feedback: bool = False,
) -> LinearLoop:
    """The complete linearised sampled-data loop (no torque limit) as matrices.

    In ideal-feedback mode ``G`` omits the previous sample's load torque, which enters m̈s.
    """
    structure = check_structure(structure)
    plant = plant or Plant()
    observer = observer or Observer()
    x = gains_vector(structure, gains)
    ctrl, delay_steps = controller_coefficients(
        structure, x[None, :], Ts, delay if structure == 3 else "lag"
    )
    transport = structure == 3 and delay == "transport"
    d = int(delay_steps[0]) if transport else -1
    size = BASE_STATES + max(d, 0)
    if size > MAX_LOOP_STATES:
        raise EngineError(
            "td",
            f"a transport delay of {d} samples (td/Ts) makes a loop of {size} states; the "
            f"analysis takes at most {MAX_LOOP_STATES} (raise Ts or shorten td)",
        )
    phi, gam, inv_t2, obs_a, obs_b = loop_matrices(plant, observer, Ts, check_scales((t2_scale,)))
    out = np.zeros((size, size + 2))
    fill_loop_matrix(
        *ctrl[:, 0], d, phi[0], gam[0], obs_a, obs_b, Ts, plant.T1, plant.Tc,
        inv_t2[0], ideal_feedback, out, np.zeros((5, size + 2)),
    )  # fmt: skip
    return LinearLoop(F=out[:, :size].copy(), G=out[:, size:].copy(), Ts=Ts)


@dataclass(frozen=True)
class ReducedPoles:
    """The reduced model's closed-loop poles (eqs. 6-7) at each inertia of a sweep.

    ``poles[i]`` lists ``[re, im]`` pairs (sorted) at the sweep's ``i``-th inertia.
    """

    poles: list[list[list[float]]]
    stable: list[bool]
    min_damping: list[float]


@dataclass(frozen=True)
class FullLoopEigenvalues:
    """The complete sampled loop's eigenvalues (MODEL.md section 10) at each inertia."""

    eigenvalues: list[list[list[float]]]
    max_abs_eigenvalue: list[float]
    stable: list[bool]
    min_damping: list[float]


@dataclass(frozen=True)
class StabilitySweep:
    """Stability over a load-inertia sweep: per-inertia lists follow ``t2_scales``.

    ``stable`` and ``min_damping`` summarise the full loop over the whole sweep.
    """

    t2_scales: list[float]
    reduced: ReducedPoles
    full_loop: FullLoopEigenvalues
    stable: bool
    min_damping: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form, as stored with a run and served by ``/poles``."""
        return asdict(self)


def damping_ratios_discrete(eigenvalues: np.ndarray, Ts: float) -> np.ndarray:
    """Damping ratio of each discrete eigenvalue via ``s = ln(z)/Ts``.

    Deadbeat modes (z ≈ 0) count as 1; a mode at z = 1 exactly (s = 0: an open integrator, as
    with ki = 0) does not decay and counts as 0.
    """
    z = np.asarray(eigenvalues, dtype=complex)
    ratios = np.ones(z.shape)
    live = np.abs(z) > 1e-9
    s = np.log(z[live]) / Ts
    size = np.abs(s)
    ratios[live] = np.where(size > 0.0, -s.real / np.where(size > 0.0, size, 1.0), 0.0)
    return ratios


def damping_ratios_continuous(poles: np.ndarray) -> np.ndarray:
    """Damping ratio ``−Re(p)/|p|`` of each continuous pole."""
    p = np.asarray(poles, dtype=complex)
    ratios: np.ndarray = -p.real / np.maximum(np.abs(p), 1e-300)
    return ratios


def _pairs(values: np.ndarray) -> list[list[float]]:
    order = np.lexsort((values.imag, values.real))
    return [[float(v.real), float(v.imag)] for v in values[order]]


def loop_states(structure: int, td: float, Ts: float, delay: DelayKind) -> int:
    """States of the linearised loop: 10, plus ``round(td/Ts)`` for Structure 3's transport delay.

    The eigenvalue analysis costs ``O(states³)`` per inertia (dense ``eigvals``).
    """
    if structure == 3 and delay == "transport":
        return BASE_STATES + int(np.rint(td / Ts))
    return BASE_STATES


def stability_sweep(
    structure: int,
    gains: Mapping[str, float],
    *,
    t2_scales: Sequence[float] = (1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0),
    plant: Plant | None = None,
    observer: Observer | None = None,
    Ts: float = 0.5e-3,
    delay: DelayKind = "lag",
    ideal_feedback: bool = False,
) -> StabilitySweep:
    """Reduced poles (eqs. 6-7) and full-loop eigenvalues for each inertia of ``t2_scales``."""
    structure = check_structure(structure)
    plant = plant or Plant()
    scales = check_scales(t2_scales)
    named = {name: float(gains[name]) for name in GAIN_NAMES[structure]}
    reduced_poles: list[list[list[float]]] = []
    reduced_stable: list[bool] = []
    reduced_damping: list[float] = []
    full_eigs: list[list[list[float]]] = []
    full_max: list[float] = []
    full_stable: list[bool] = []
    full_damping: list[float] = []
    for scale in scales:
        poles = np.roots(characteristic_polynomial(structure, named, plant, scale))
        reduced_poles.append(_pairs(poles))
        reduced_stable.append(bool(np.all(poles.real < 0.0)))
        reduced_damping.append(float(damping_ratios_continuous(poles).min()))
        loop = linear_loop(
            structure,
            named,
            plant=plant,
            observer=observer,
            Ts=Ts,
            t2_scale=scale,
            delay=delay,
            ideal_feedback=ideal_feedback,
        )
        eigenvalues = np.linalg.eigvals(loop.F)
        full_eigs.append(_pairs(eigenvalues))
        radius = float(np.abs(eigenvalues).max())
        full_max.append(radius)
        full_stable.append(radius < 1.0)
        full_damping.append(float(damping_ratios_discrete(eigenvalues, Ts).min()))
    return StabilitySweep(
        t2_scales=list(scales),
        reduced=ReducedPoles(
            poles=reduced_poles, stable=reduced_stable, min_damping=reduced_damping
        ),
        full_loop=FullLoopEigenvalues(
            eigenvalues=full_eigs,
            max_abs_eigenvalue=full_max,
            stable=full_stable,
            min_damping=full_damping,
        ),
        stable=all(full_stable),
        min_damping=min(full_damping),
    )
