"""Helpers of the service (and export) tests: finishing runs with chosen results.

:func:`finish_runs` plays the worker's part through the real queue (claim, heartbeat with
history, finish), with outcomes whose J the test chooses, so that leaderboards and statistics
can be checked against hand-computed values without running optimisers.
"""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy import func, select

from drivetune.engine.paper import SELECTED_RUN, TABLE1
from drivetune.jobs.db import make_engine
from drivetune.jobs.models import Run, Study
from drivetune.jobs.outcome import RunMetrics, RunOutcome
from drivetune.jobs.queue import JobQueue, Lease, ProgressUpdate
from drivetune.jobs.settings import JobSettings
from tests.helpers.outcomes import small_sweep

API = "/api/v1"
WRITE = {"X-Requested-With": "drivetune-tests"}
"""The header that marks a bodiless write (a cancel) as not a cross-site simple request."""
PROBLEM_JSON = "application/problem+json"

#: The paper's selected run of Table 1 (run 5) for Structures 1 and 3.
GAINS = {structure: dict(TABLE1[structure][SELECTED_RUN - 1]) for structure in (1, 3)}


def metrics_for(J: float) -> dict[str, dict[str, float | None]]:
    """Metrics at the three inertias, derived from J so they differ between runs."""
    return {
        label: {
            "rmse_track": J * scale,
            "rmse_tors": J * scale / 10,
            "itae_track": J * scale / 5,
            "itae_tors": J * scale / 50,
            "settling_time": None,
        }
        for label, scale in (("T2n", 1.0), ("3T2n", 1.5), ("5T2n", 2.0))
    }


def limit_metrics(violation: float) -> dict[str, float]:
    """``metrics["limits"]`` of a run of a problem limiting peak |ms| to 3 p.u., with the total
    normalised ``violation`` given (0: feasible), as the runner stores it."""
    peak = 3.0 * (1.0 + violation)
    return {
        "shaft_torque_peak": peak,
        "shaft_torque_peak_limit": 3.0,
        "shaft_torque_peak_margin": 3.0 - peak,
        "violation": violation,
        "feasible": 1.0 if violation == 0.0 else 0.0,
    }


def ranked_outcome(
    lease: Lease, J: float, structure: int = 1, violation: float | None = None
) -> RunOutcome:
    """A finished run with fitness ``J`` (and gains scaled by J, inside the default bounds);
    with ``violation``, its limits' entry too (:func:`limit_metrics`)."""
    gains = {
        name: value * (1.0 if name == "kp" else 0.9 + J / 10)
        for name, value in GAINS[structure].items()
    }
    gains["kp"] = 30.0
    return RunOutcome(
        index=lease.index,
        seed=lease.seed,
        gains=gains,
        J=J,
        nfev=20,
        nit=1,
        history=((0, 10, J + 1.0), (1, 20, J)),
        stable=True,
        metrics=RunMetrics(
            by_inertia=metrics_for(J),
            limits=None if violation is None else dict(limit_metrics(violation)),
        ),
        stability=small_sweep(min_damping=0.3, t2_scales=(1.0, 5.0)),
        message="budget exhausted",
        config={"batch_size": 10},
    )


def finish_runs(
    db_url: str,
    values: Sequence[float],
    *,
    settings: JobSettings | None = None,
    structure: int = 1,
    violations: Sequence[float] | None = None,
) -> list[Lease]:
    """Claim queued runs in order and finish the i-th with J = ``values[i]`` (and a limits'
    violation ``violations[i]`` when given)."""
    engine = make_engine(db_url)
    queue = JobQueue(engine, settings=settings or JobSettings())
    leases = []
    try:
        for i, J in enumerate(values):
            lease = queue.claim("test-worker")
            assert lease is not None, "no queued run left to finish"
            queue.heartbeat(
                lease,
                ProgressUpdate(iteration=0, nfev=10, best_f=J + 1.0, history=((0, 10, J + 1.0),)),
            )
            violation = None if violations is None else violations[i]
            assert queue.finish(lease, ranked_outcome(lease, J, structure, violation))
            leases.append(lease)
    finally:
        engine.dispose()
    return leases


def claim_one(db_url: str, *, settings: JobSettings | None = None) -> Lease:
    """Claim one queued run and leave it running, with a progress heartbeat."""
    engine = make_engine(db_url)
    try:
        queue = JobQueue(engine, settings=settings or JobSettings())
        lease = queue.claim("test-worker")
        assert lease is not None
        queue.heartbeat(
            lease, ProgressUpdate(iteration=3, nfev=40, best_f=0.5, history=((3, 40, 0.5),))
        )
        return lease
    finally:
        engine.dispose()


def assert_problem(response, status: int) -> dict:  # an httpx response
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == PROBLEM_JSON
    body = response.json()
    assert body["status"] == status
    assert body["title"] and body["type"]
    assert "Traceback" not in response.text
    return body


def count_rows(db_url: str) -> tuple[int, int]:
    engine = make_engine(db_url)
    try:
        with engine.connect() as connection:
            studies = connection.execute(select(func.count()).select_from(Study)).scalar_one()
            runs = connection.execute(select(func.count()).select_from(Run)).scalar_one()
        return int(studies), int(runs)
    finally:
        engine.dispose()
