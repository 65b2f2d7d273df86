"""The queue on SQLite and PostgreSQL: claim, heartbeat, finish, fail, sweep, cancel, limits."""

from __future__ import annotations

import statistics

import pytest
from sqlalchemy import func, select

from drivetune.jobs.db import read_session
from drivetune.jobs.errors import IdempotencyConflict, StudyNotFound
from drivetune.jobs.models import Run, RunHistory, Study
from drivetune.jobs.queue import JobQueue, ProgressUpdate
from tests.helpers.outcomes import outcome_for
from tests.helpers.specs import study_spec

from .conftest import FakeClock


def runs_of(queue: JobQueue, study_id: int) -> list[Run]:
    with read_session(queue.engine) as session:
        return list(
            session.execute(select(Run).where(Run.study_id == study_id).order_by(Run.index))
            .scalars()
            .all()
        )


def study_row(queue: JobQueue, study_id: int) -> Study:
    with read_session(queue.engine) as session:
        return session.execute(select(Study).where(Study.id == study_id)).scalar_one()


def test_enqueue_creates_one_queued_run_per_run_with_derived_seeds(queue: JobQueue) -> None:
    result = queue.enqueue(study_spec(runs=4))
    assert result.created and result.status == "queued"
    runs = runs_of(queue, result.study_id)
    assert [r.index for r in runs] == [0, 1, 2, 3]
    assert {r.status for r in runs} == {"queued"}
    assert len({r.seed for r in runs}) == 4
    study = study_row(queue, result.study_id)
    assert study.problem_hash == "fake-1" and study.structure == 1 and study.n_runs == 4
    assert study.spec["budget"] == {"max_evals": 200}
    assert study.selection_tolerance == 0.01 and study.selection_rule == "smallest_feedback"


def test_idempotency_key_returns_same_study_and_rejects_other_body(queue: JobQueue) -> None:
    first = queue.enqueue(study_spec(), idempotency_key="abc")
    again = queue.enqueue(study_spec(), idempotency_key="abc")
    assert again.study_id == first.study_id and not again.created
    with pytest.raises(IdempotencyConflict, match="different request"):
        queue.enqueue(study_spec(seed=8), idempotency_key="abc")
    with read_session(queue.engine) as session:
        assert session.execute(select(func.count()).select_from(Study)).scalar_one() == 1


def test_claim_takes_oldest_queued_run_and_leases_it(queue: JobQueue, clock: FakeClock) -> None:
    study_id = queue.enqueue(study_spec(runs=2)).study_id
    lease = queue.claim("w1")
    assert lease is not None and lease.index == 0 and lease.attempts == 1
    assert lease.expires_at == clock.now + queue.lease_duration
    assert lease.spec["seed"] == 7
    run = runs_of(queue, study_id)[0]
    assert run.status == "running" and run.lease_token == lease.token and run.lease_owner == "w1"
    assert queue.study_status(study_id) == "running"
    second = queue.claim("w2")
    assert second is not None and second.index == 1 and second.token != lease.token
    assert queue.claim("w3") is None


def test_heartbeat_renews_lease_and_records_progress(queue: JobQueue, clock: FakeClock) -> None:
    study_id = queue.enqueue(study_spec(runs=1)).study_id
    lease = queue.claim("w1")
    assert lease is not None
    clock.advance(5)
    progress = ProgressUpdate(
        iteration=2, nfev=20, best_f=3.0, history=((1, 10, 5.0), (2, 20, 3.0))
    )
    assert queue.heartbeat(lease, progress)
    assert queue.heartbeat(lease, progress)  # history upsert is idempotent
    run = runs_of(queue, study_id)[0]
    assert run.lease_expires_at == clock.now + queue.lease_duration
    assert (run.progress_iteration, run.progress_nfev, run.progress_best_f) == (2, 20, 3.0)
    with read_session(queue.engine) as session:
        rows = session.execute(select(RunHistory.iteration, RunHistory.best_f)).all()
    assert sorted(rows) == [(1, 5.0), (2, 3.0)]
    assert queue.holds(lease)


def test_heartbeat_with_a_stale_token_is_refused(queue: JobQueue, clock: FakeClock) -> None:
    queue.enqueue(study_spec(runs=1))
    stale = queue.claim("w1")
    assert stale is not None
    clock.advance(11)
    assert queue.sweep().requeued == (stale.run_id,)
    fresh = queue.claim("w2")
    assert fresh is not None and fresh.run_id == stale.run_id and fresh.attempts == 2
    assert not queue.heartbeat(stale, ProgressUpdate(9, 90, 0.5, ((9, 90, 0.5),)))
    assert not queue.holds(stale) and queue.holds(fresh)
    with read_session(queue.engine) as session:
        assert session.execute(select(func.count()).select_from(RunHistory)).scalar_one() == 0


def test_finish_stores_result_history_and_is_idempotent(queue: JobQueue) -> None:
    study_id = queue.enqueue(study_spec(runs=1)).study_id
    lease = queue.claim("w1")
    assert lease is not None
    outcome = outcome_for(lease, J=0.25)
    assert queue.finish(lease, outcome)
    assert queue.finish(lease, outcome)  # a retried write is accepted and changes nothing
    run = runs_of(queue, study_id)[0]
    assert run.status == "succeeded" and run.J == 0.25 and run.nfev == 200 and run.nit == 20
    assert run.gains == outcome.gains and run.metrics == {"T2n": {"rmse_track": 0.1}}
    assert run.stability == outcome.stored_stability and run.stability["stable"] is True
    assert run.lease_expires_at is None
    with read_session(queue.engine) as session:
        history = session.execute(
            select(RunHistory.iteration, RunHistory.nfev, RunHistory.best_f).order_by(
                RunHistory.iteration
            )
        ).all()
    assert [tuple(h) for h in history] == list(outcome.history)
    assert not queue.heartbeat(lease)


def test_finish_with_lost_lease_writes_nothing(queue: JobQueue, clock: FakeClock) -> None:
    study_id = queue.enqueue(study_spec(runs=1)).study_id
    stale = queue.claim("w1")
    assert stale is not None
    clock.advance(11)
    queue.sweep()
    fresh = queue.claim("w2")
    assert fresh is not None
    assert queue.finish(fresh, outcome_for(fresh, J=0.5))
    assert not queue.finish(stale, outcome_for(stale, J=99.0))
    assert not queue.fail(stale, "late failure")
    assert not queue.release(stale)
    run = runs_of(queue, study_id)[0]
    assert run.status == "succeeded" and run.J == 0.5 and run.lease_owner == "w2"


def test_last_run_writes_summary_and_preferred_run(queue: JobQueue) -> None:
    study_id = queue.enqueue(study_spec(runs=3)).study_id
    leases = [queue.claim(f"w{i}") for i in range(3)]
    # run 0: best J but large k1; run 1: within 1 % and small k1; run 2: far worse.
    results = {0: (1.000, 0.4), 1: (1.005, 0.01), 2: (2.0, 0.0)}
    for lease in leases:
        assert lease is not None
        J, k1 = results[lease.index]
        assert queue.study_status(study_id) == "running"
        assert queue.finish(lease, outcome_for(lease, J=J, k1=k1))
    study = study_row(queue, study_id)
    assert study.status == "succeeded" and study.finished_at is not None
    assert study.preferred_run_index == 1
    summary = study.summary
    assert summary is not None
    assert summary["best"] == 1.0 and summary["worst"] == 2.0 and summary["median"] == 1.005
    assert summary["mean"] == pytest.approx((1.0 + 1.005 + 2.0) / 3)
    assert summary["std"] == pytest.approx(statistics.stdev([1.0, 1.005, 2.0]), rel=1e-12)
    assert summary["best_run_index"] == 0 and summary["runs"]["succeeded"] == 3


def test_fail_marks_run_failed_and_study_failed(queue: JobQueue) -> None:
    study_id = queue.enqueue(study_spec(runs=2)).study_id
    first, second = queue.claim("w1"), queue.claim("w2")
    assert first is not None and second is not None
    assert queue.fail(first, "ValueError: optimizer.config.x: unknown")
    assert queue.study_status(study_id) == "running"
    assert queue.finish(second, outcome_for(second, J=0.3))
    study = study_row(queue, study_id)
    assert study.status == "failed"
    assert study.summary is not None and study.summary["count"] == 1
    assert study.preferred_run_index == second.index
    assert runs_of(queue, study_id)[first.index].error == "ValueError: optimizer.config.x: unknown"


def test_release_requeues_without_counting_the_attempt(queue: JobQueue) -> None:
    study_id = queue.enqueue(study_spec(runs=1)).study_id
    lease = queue.claim("w1")
    assert lease is not None
    assert queue.heartbeat(lease, ProgressUpdate(1, 10, 2.0, ((1, 10, 2.0),)))
    assert queue.release(lease)
    run = runs_of(queue, study_id)[0]
    assert run.status == "queued" and run.attempts == 0 and run.lease_token is None
    assert run.progress_iteration is None
    again = queue.claim("w2")
    assert again is not None and again.attempts == 1


def test_sweep_requeues_only_expired_leases(queue: JobQueue, clock: FakeClock) -> None:
    queue.enqueue(study_spec(runs=2))
    old = queue.claim("w1")
    clock.advance(6)
    young = queue.claim("w2")
    assert old is not None and young is not None
    clock.advance(5)  # old: 11 s > 10 s lease; young: 5 s
    report = queue.sweep()
    assert report.requeued == (old.run_id,) and report.dead == ()
    assert queue.holds(young) and not queue.holds(old)
    assert queue.run_status(old.run_id) == "queued"
    assert "expired" in (runs_of(queue, old.study_id)[old.index].error or "")
    assert queue.sweep() == type(report)()


def test_heartbeats_keep_a_slow_run_alive(queue: JobQueue, clock: FakeClock) -> None:
    queue.enqueue(study_spec(runs=1))
    lease = queue.claim("w1")
    assert lease is not None
    for _ in range(5):
        clock.advance(8)
        assert queue.heartbeat(lease)
        assert queue.sweep().requeued == ()
    assert queue.holds(lease)


def test_attempt_limit_marks_run_dead_with_error(queue: JobQueue, clock: FakeClock) -> None:
    study_id = queue.enqueue(study_spec(runs=1)).study_id
    for attempt in range(1, 4):
        lease = queue.claim(f"w{attempt}")
        assert lease is not None and lease.attempts == attempt
        clock.advance(11)
        report = queue.sweep()
        if attempt < 3:
            assert report.requeued == (lease.run_id,)
        else:
            assert report.dead == (lease.run_id,)
    assert queue.claim("w9") is None
    run = runs_of(queue, study_id)[0]
    assert run.status == "dead" and run.attempts == 3
    assert "w3" in (run.error or "") and "giving up" in (run.error or "")
    study = study_row(queue, study_id)
    assert study.status == "failed" and study.summary is not None
    assert study.summary["runs"]["dead"] == 1 and study.preferred_run_index is None


def test_cancel_stops_queued_and_running_runs(queue: JobQueue) -> None:
    study_id = queue.enqueue(study_spec(runs=3)).study_id
    done = queue.claim("w1")
    running = queue.claim("w2")
    assert done is not None and running is not None
    assert queue.finish(done, outcome_for(done, J=0.2))
    assert queue.cancel(study_id) == "cancelled"
    statuses = [r.status for r in runs_of(queue, study_id)]
    assert statuses == ["succeeded", "cancelled", "cancelled"]
    assert not queue.holds(running)
    assert not queue.heartbeat(running)  # the worker sees it at its next callback
    assert not queue.finish(running, outcome_for(running, J=0.1))
    assert queue.claim("w3") is None
    study = study_row(queue, study_id)
    assert study.status == "cancelled" and study.summary is not None
    assert study.summary["count"] == 1 and study.preferred_run_index == done.index
    assert queue.cancel(study_id) == "cancelled"


def test_cancel_of_a_finished_study_changes_nothing(
    queue: JobQueue, caplog: pytest.LogCaptureFixture
) -> None:
    study_id = queue.enqueue(study_spec(runs=1)).study_id
    lease = queue.claim("w1")
    assert lease is not None and queue.finish(lease, outcome_for(lease))
    with caplog.at_level("INFO", logger="drivetune.jobs"):
        assert queue.cancel(study_id) == "succeeded"
    # the service's log said "cancelled study N (0 runs stopped); status succeeded"
    assert f"cancel of study {study_id} changed nothing: it succeeded" in caplog.text
    assert "cancelled study" not in caplog.text
    assert runs_of(queue, study_id)[0].status == "succeeded"
    with pytest.raises(StudyNotFound):
        queue.cancel(study_id + 100)


def test_claims_go_across_studies_in_submission_order(queue: JobQueue) -> None:
    first = queue.enqueue(study_spec(runs=1)).study_id
    second = queue.enqueue(study_spec(runs=1, seed=1)).study_id
    a, b = queue.claim("w"), queue.claim("w")
    assert a is not None and b is not None
    assert (a.study_id, b.study_id) == (first, second)
