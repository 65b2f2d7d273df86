"""Run results for tests that play the worker's part through the real queue."""

from __future__ import annotations

from collections.abc import Sequence

from drivetune.engine.stability import FullLoopEigenvalues, ReducedPoles, StabilitySweep
from drivetune.jobs.outcome import RunMetrics, RunOutcome
from drivetune.jobs.queue import Lease


def small_sweep(
    *, stable: bool = True, min_damping: float = 0.5, t2_scales: Sequence[float] = (1.0,)
) -> StabilitySweep:
    """A stability sweep of the right shape with made-up values, for a double's outcome."""
    n = len(t2_scales)
    return StabilitySweep(
        t2_scales=list(t2_scales),
        reduced=ReducedPoles(poles=[[[-1.0, 0.0]]] * n, stable=[stable] * n, min_damping=[1.0] * n),
        full_loop=FullLoopEigenvalues(
            eigenvalues=[[[0.5, 0.0]]] * n,
            max_abs_eigenvalue=[0.5] * n,
            stable=[stable] * n,
            min_damping=[min_damping] * n,
        ),
        stable=stable,
        min_damping=min_damping,
    )


def outcome_for(lease: Lease, J: float = 1.0, k1: float = 0.1) -> RunOutcome:
    """A plausible run result for ``lease``."""
    return RunOutcome(
        index=lease.index,
        seed=lease.seed,
        gains={"kp": 30.0, "ki": 150.0, "k1": k1, "k4": 0.001},
        J=J,
        nfev=200,
        nit=20,
        history=((1, 10, 5.0), (2, 20, 3.0), (3, 30, J)),
        stable=True,
        metrics=RunMetrics(by_inertia={"T2n": {"rmse_track": 0.1}}),
        stability=small_sweep(),
        message="budget exhausted",
        config={"population": 10},
    )
