"""Bench studies in the database: leases, fencing, expiry, idempotent results, tokens, the gate,
and the computations a worker leases (the model's tuning, the calibration).

The protocol's state machine on SQLite and PostgreSQL with a hand-driven clock; the traces are
synthetic (their values only have to be well-formed here: the loop on a real bench is
``tests/service/test_bench_serve.py``).
"""

from __future__ import annotations

from datetime import timedelta
from typing import Any

import numpy as np
import pytest
from sqlalchemy import select, text
from sqlalchemy.orm import Session

from drivetune.engine.parameters import Plant, Scenario
from drivetune.engine.simulation import simulate
from drivetune.jobs import bench_studies as bench
from drivetune.jobs.bench_policy import initial_state
from drivetune.jobs.bench_work import BenchWork
from drivetune.jobs.db import make_engine, session_factory
from drivetune.jobs.errors import (
    BenchTokenRejected,
    InvalidJobArgument,
    InvalidTraces,
    LeaseConflict,
)
from drivetune.jobs.models import BenchStudy, BenchTrial
from drivetune.jobs.settings import JobSettings

from .conftest import FakeClock

PROBLEM = {"structure": 1, "scenario": {"horizon": 0.4, "load_time": 0.2}}
EXPERIMENT = {"Ts": 5e-4, "horizon": 0.4, "wref": 1.0, "load": 1.0, "load_time": 0.2}
LEASE = timedelta(seconds=30)
TWIN_BUDGET = 300  # the identified twin's tuning: quick
BENCH_PLANT = Plant(T2n=0.285 * 1.3, Tc=0.0026 * 0.8)  # the mismatched bench, for identification
ATTEMPTS = 3
COMPUTE_LEASE = 60.0  # a worker's lease on a bench computation (s)


def body(**changes: Any) -> dict[str, Any]:
    base = {
        "problem": PROBLEM,
        "experiment": EXPERIMENT,
        "limits": {"torque_peak": 3.0, "shaft_torque_peak": 3.0},
        "max_experiments": 3,
        "seed": 5,
    }
    return {**base, **changes}


@pytest.fixture(scope="module")
def tuned() -> dict[str, Any]:
    """The model tuned once for every test of the module (same problem and seed)."""
    request = bench.parse_request(body(), budget=3_000, max_model_samples=10**8)
    return {**initial_state(request.problem, request.seed), "budget": TWIN_BUDGET}


def traces(shift: float = 0.0, n: int = 800, Ts: float = 5e-4) -> dict[str, list[float]]:
    t = np.arange(n) * Ts
    return {
        "t": t.tolist(),
        "w1": np.full(n, 0.99 - shift).tolist(),  # no torsion: the estimated |ms| stays 0
        "w2": np.full(n, 0.99 - shift).tolist(),
        "me": np.where(t >= 0.2, 1.0, 0.1).tolist(),
    }


class Bench:
    """One study on one database, each call its own committed transaction; its model's tuning
    (``tuned``, computed once for the module) stored as a worker stores it."""

    def __init__(self, url: str, tuned: dict[str, Any] | None, **changes: Any) -> None:
        self.engine = make_engine(url)
        self.factory = session_factory(self.engine, write=True)
        self.clock = FakeClock()
        with self.factory.begin() as session:
            study, self.token = bench.create_bench_study(
                session,
                bench.parse_request(body(**changes), budget=3_000, max_model_samples=10**8),
                now=self.clock(),
                budget=TWIN_BUDGET,
            )
            self.id = study.id
        if tuned is not None:
            lease = self.worker("model-worker").claim("model-worker")
            assert lease is not None and lease.task == "model"
            assert self.worker("model-worker").store(lease, tuned)

    def worker(self, name: str = "worker") -> BenchWork:
        settings = JobSettings(lease_seconds=COMPUTE_LEASE, heartbeat_seconds=5.0)
        return BenchWork(self.engine, settings=settings, clock=self.clock)

    def work(self, name: str = "worker") -> bool:
        """Do the study's pending computation as a worker does; False when none is pending."""
        worker = self.worker(name)
        lease = worker.claim(name)
        return lease is not None and worker.process(lease)

    def __call__(self, work: Any, *args: Any, **kwargs: Any) -> Any:
        with self.factory.begin() as session:
            return work(session, self.id, *args, now=self.clock(), **kwargs)

    def suggest(self, client: str) -> bench.Suggestion:
        return self(bench.suggest, client, lease=LEASE, max_attempts=ATTEMPTS)

    def view(self) -> dict[str, Any]:
        with Session(self.engine) as session:
            return bench.study_view(bench.get_bench_study(session, self.id), now=self.clock())

    def trials(self) -> list[BenchTrial]:
        with Session(self.engine) as session:
            return list(
                session.scalars(
                    select(BenchTrial)
                    .where(BenchTrial.study_id == self.id)
                    .order_by(BenchTrial.position)
                )
            )


@pytest.fixture
def study(db_url: str, tuned: dict[str, Any]) -> Any:
    made = Bench(db_url, tuned)
    yield made
    made.engine.dispose()


def test_the_token_is_stored_hashed_and_only_its_own_opens_the_study(
    study: Bench, db_url: str, tuned: dict[str, Any]
) -> None:
    with Session(study.engine) as session:
        row = session.get(BenchStudy, study.id)
        assert row is not None
        assert row.token_hash == bench.token_digest(study.token) != study.token
        dump = session.execute(text("SELECT * FROM bench_studies")).all()
        assert study.token not in repr(dump)
        bench.check_token(session, study.id, study.token)
        other = Bench(db_url, tuned)
        for wrong in (None, "", study.token + "x", other.token):
            with pytest.raises(BenchTokenRejected):
                bench.check_token(session, study.id, wrong)
        other.engine.dispose()


def test_no_token_starts_with_a_dash_a_command_line_would_take_for_an_option(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """``drivetune testbench --token T`` failed when T began with "-" (argparse: "expected one
    argument"), one token in 64 of ``secrets.token_urlsafe``; CI met it twice in one run."""
    draws = iter(["-starts-with-a-dash", "_fine", "also-fine"])
    monkeypatch.setattr(bench.secrets, "token_urlsafe", lambda nbytes: next(draws))
    assert bench.new_bench_token() == "_fine"


def test_the_same_client_gets_the_same_trial_and_another_client_waits(study: Bench) -> None:
    first = study.suggest("bench-a")
    assert first.trial is not None and first.trial.kind == "identification"
    again = study.suggest("bench-a")
    assert again.trial is not None and again.trial.id == first.trial.id
    assert again.trial.lease_expires_at == first.trial.lease_expires_at
    other = study.suggest("bench-b")
    assert other.trial is None and not other.done
    assert "waiting for trial(s) 1" in other.reason


def test_an_expired_lease_offers_the_candidate_again_and_refuses_the_late_result(
    study: Bench,
) -> None:
    first = study.suggest("bench-a")
    assert first.trial is not None
    trial_id, gains = first.trial.id, first.trial.gains
    study.clock.advance(31)
    taken = study.suggest("bench-b")
    assert taken.trial is not None and taken.trial.id == trial_id and taken.trial.gains == gains
    assert taken.trial.attempts == 2
    with pytest.raises(LeaseConflict, match="leased to another client"):
        study(bench.report, trial_id, "bench-a", traces())
    with pytest.raises(LeaseConflict):
        study(bench.extend, trial_id, "bench-a", lease=LEASE)
    stored = study.trials()[0]
    assert stored.status == "leased" and stored.measured is None and stored.traces_sha256 is None
    study(bench.report, trial_id, "bench-b", traces())
    assert study.trials()[0].status == "measured"


def test_a_result_after_the_lease_expired_is_refused_and_stored_nowhere(study: Bench) -> None:
    first = study.suggest("bench-a")
    assert first.trial is not None
    study.clock.advance(31)  # expired, not yet swept: still refused
    with pytest.raises(LeaseConflict, match="expired"):
        study(bench.report, first.trial.id, "bench-a", traces())
    stored = study.trials()[0]
    assert stored.measured is None and stored.traces_sha256 is None


def test_extend_keeps_the_lease(study: Bench) -> None:
    first = study.suggest("bench-a")
    assert first.trial is not None
    study.clock.advance(20)
    study(bench.extend, first.trial.id, "bench-a", lease=LEASE)
    study.clock.advance(20)
    assert study.suggest("bench-b").trial is None
    study(bench.report, first.trial.id, "bench-a", traces())


def test_a_duplicate_result_is_idempotent_and_a_different_one_refused(study: Bench) -> None:
    first = study.suggest("bench-a")
    assert first.trial is not None
    stored = study(bench.report, first.trial.id, "bench-a", traces())
    measured = stored.measured
    again = study(bench.report, first.trial.id, "bench-a", traces())
    assert again.measured == measured
    with pytest.raises(LeaseConflict, match="different result"):
        study(bench.report, first.trial.id, "bench-a", traces(shift=0.01))
    with pytest.raises(LeaseConflict):
        study(bench.report, first.trial.id, "bench-b", traces())
    assert len([t for t in study.trials() if t.status == "measured"]) == 1


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda tr: tr["w1"].pop(), "lengths differ"),
        (lambda tr: tr["w2"].__setitem__(3, float("nan")), "w2: sample 3 is not finite"),
        (lambda tr: tr.update(t=(np.arange(800) * 1e-3).tolist()), "t: sample 1 is at"),
        (lambda tr: [tr[k].pop() for k in tr], "799"),
    ],
    ids=["lengths-differ", "nan", "wrong-Ts", "wrong-length"],
)
def test_malformed_traces_are_refused_naming_the_field(
    study: Bench, change: Any, field: str
) -> None:
    first = study.suggest("bench-a")
    assert first.trial is not None
    bad = traces()
    change(bad)
    with pytest.raises(InvalidTraces, match=field):
        study(bench.report, first.trial.id, "bench-a", bad)
    assert study.trials()[0].status == "leased"


def test_fail_offers_again_and_abandon_never(study: Bench) -> None:
    first = study.suggest("bench-a")
    assert first.trial is not None
    study(bench.fail, first.trial.id, "bench-a", "encoder fault", max_attempts=ATTEMPTS)
    again = study.suggest("bench-b")
    assert again.trial is not None and again.trial.id == first.trial.id
    study(bench.abandon, first.trial.id, "bench-b")
    after = study.suggest("bench-b")
    assert after.trial is None and after.done
    assert "no safe measured point" in after.reason


def engine_traces(trial: BenchTrial, plant: Plant = BENCH_PLANT) -> dict[str, list[float]]:
    """The traces of ``trial`` on a bench the engine simulates (``plant``, noise-free)."""
    experiment = trial.experiment
    wref = experiment["wref"]
    reference = np.asarray(wref) if isinstance(wref, list) else None
    response = simulate(
        1,
        trial.gains,
        plant=plant,
        scenario=Scenario(**{**experiment, "wref": float(np.ravel(wref)[-1])}),
        reference=reference,
    )
    return {
        "t": response.t.tolist(),
        "w1": response.omega_motor[0].tolist(),
        "w2": response.omega_load[0].tolist(),
        "me": response.torque_motor[0].tolist(),
    }


def test_the_whole_study_identifies_verifies_refines_and_recommends(study: Bench) -> None:
    shifts = iter([0.02, 0.0])
    while True:
        got = study.suggest("bench-a")
        if got.trial is None and got.reason.startswith("calibrating"):
            assert not got.done and study.work()
            continue
        if got.trial is None:
            assert got.done
            break
        if got.trial.kind == "identification":
            result = engine_traces(got.trial)
        else:
            result = traces(shift=next(shifts))
        study(bench.report, got.trial.id, "bench-a", result)
    trials = study.trials()
    sent = [t for t in trials if t.status != "refused"]
    assert [t.kind for t in sent] == ["identification", "verification", "tuning"]
    for refused in (t for t in trials if t.status == "refused"):  # the gate on the new twin
        assert refused.kind == "tuning" and "exceeds the limit" in (refused.refusal or "")
    identification = trials[0].experiment
    assert isinstance(identification["wref"], list) and len(identification["wref"]) == 800
    assert len(set(identification["wref"])) == 2  # the step ± the binary sequence
    assert all(t.experiment == EXPERIMENT for t in trials[1:])
    with Session(study.engine) as session:
        row = bench.get_bench_study(session, study.id)
        view = bench.study_view(row, now=study.clock())
        calibration = row.policy_state["calibration"]
    assert view["status"] == "done" and view["experiments_used"] == 3
    twin = view["twin"]
    assert twin["identified"] and twin["kind"] == "identified"
    for name, true in (("T1", BENCH_PLANT.T1), ("T2", BENCH_PLANT.T2n), ("Tc", BENCH_PLANT.Tc)):
        assert twin["parameters"][name] == pytest.approx(true, rel=1e-3), name
        assert twin["uncertainty"][name]["std_error"] >= 0.0
    assert trials[1].gains == calibration["twin_optimum"] == twin["optimum"]["gains"]
    assert trials[1].predicted["J"] != trials[0].predicted["J"]  # predicted by the new twin
    best = sent[2]  # the shift 0.0; the identification's J does not compete
    assert view["recommendation"]["trial_id"] == best.id
    assert view["recommendation"]["J"] == best.measured["J"]


def test_the_same_results_give_the_same_trials(db_url: str, tuned: dict[str, Any]) -> None:
    runs = []
    for _ in range(2):
        made = Bench(db_url, tuned)
        gains = []
        for shift in (None, 0.02, 0.0):  # the identification, then synthetic results
            got = made.suggest("bench-a")
            assert got.trial is not None
            gains.append(got.trial.gains)
            result = engine_traces(got.trial) if shift is None else traces(shift=shift)
            made(bench.report, got.trial.id, "bench-a", result)
            if shift is None:
                assert made.work()  # the calibration
        runs.append(gains)
        made.engine.dispose()
    assert runs[0] == runs[1]


def test_the_gate_refuses_a_model_optimum_beyond_the_limits(
    db_url: str, tuned: dict[str, Any]
) -> None:
    made = Bench(db_url, tuned, limits={"torque_peak": 3.0, "shaft_torque_peak": 0.5})
    got = made.suggest("bench-a")
    assert got.trial is None and got.done
    assert "refused" in got.reason and "|ms|" in got.reason
    (refused,) = made.trials()
    assert refused.status == "refused" and refused.attempts == 0
    assert refused.predicted["shaft_torque_peak"] > 0.5
    made.engine.dispose()


def test_a_measured_violation_marks_the_trial_unsafe(db_url: str, tuned: dict[str, Any]) -> None:
    made = Bench(db_url, tuned, limits={"torque_peak": 3.0, "shaft_torque_peak": 3.0})
    got = made.suggest("bench-a")
    assert got.trial is not None
    violent = traces()
    violent["me"][100] = 3.5  # beyond the torque limit
    stored = made(bench.report, got.trial.id, "bench-a", violent)
    assert stored.status == "unsafe"
    assert stored.measured["unsafe"] and "|me| 3.5" in stored.measured["violations"][0]
    made.engine.dispose()


def test_a_model_too_long_to_tune_in_a_request_is_refused() -> None:
    long = body(problem={"structure": 1, "scenario": {"horizon": 100.0, "load_time": 50.0}})
    with pytest.raises(
        InvalidJobArgument, match=r"problem.scenario.horizon: .* at most 100,000,000"
    ):
        bench.parse_request(long, budget=3_000, max_model_samples=10**8)


def test_a_new_study_waits_for_a_worker_to_tune_its_model_and_says_so(db_url: str) -> None:
    made = Bench(db_url, None)  # no worker has tuned the model
    view = made.view()
    assert view["status"] == "running" and view["model"] == {"gains": None, "J": None}
    assert view["compute"]["task"] == "model" and view["compute"]["owner"] is None
    assert view["reason"].startswith("tuning the model: waiting for a worker (none has claimed")
    got = made.suggest("bench-a")
    assert got.trial is None and not got.done and got.reason == view["reason"]
    assert made.trials() == []
    lease = made.worker("w1").claim("w1")
    assert lease is not None and lease.task == "model" and lease.attempts == 1
    assert "worker w1 is computing it (attempt 1" in made.suggest("bench-a").reason
    assert made.worker("w1").process(lease)
    view = made.view()
    assert view["compute"] is None and view["model"]["gains"] is not None
    got = made.suggest("bench-a")
    assert got.trial is not None and got.trial.kind == "identification"
    assert got.trial.gains == view["model"]["gains"]
    made.engine.dispose()


def test_the_identifications_result_leaves_the_calibration_to_a_worker(study: Bench) -> None:
    first = study.suggest("bench-a")
    assert first.trial is not None
    study(bench.report, first.trial.id, "bench-a", engine_traces(first.trial))
    with Session(study.engine) as session:  # stored, not computed, by the result
        row = bench.get_bench_study(session, study.id)
        assert row.compute == "calibration" and "calibration" not in row.policy_state
    for client in ("bench-a", "bench-b"):
        waiting = study.suggest(client)
        assert waiting.trial is None and not waiting.done
        assert waiting.reason.startswith("calibrating the twin from trial 1")
        assert "waiting for a worker" in waiting.reason
    assert study.view()["compute"]["task"] == "calibration"
    assert study.work("w1")
    view = study.view()
    assert view["compute"] is None and view["twin"]["identified"]
    offered = study.suggest("bench-a")
    assert offered.trial is not None and offered.trial.kind == "verification"
    assert offered.trial.gains == view["twin"]["optimum"]["gains"]
    assert not study.work()  # nothing left to compute


def test_a_worker_lost_mid_calibration_loses_nothing(
    db_url: str, tuned: dict[str, Any], study: Bench
) -> None:
    """The calibration's lease expires, another worker redoes it, the late worker's result is
    refused, and the study goes on as an undisturbed one."""
    undisturbed = Bench(db_url, tuned)
    for made, lost in ((undisturbed, False), (study, True)):
        first = made.suggest("bench-a")
        assert first.trial is not None
        made(bench.report, first.trial.id, "bench-a", engine_traces(first.trial))
        if not lost:
            assert made.work()
            continue
        dead = made.worker("dead-worker")
        lease = dead.claim("dead-worker")  # ... and the worker dies computing it
        assert lease is not None and lease.attempts == 1
        assert made.worker("w2").claim("w2") is None  # leased: nobody else takes it
        made.clock.advance(COMPUTE_LEASE + 1)
        assert "the lease of dead-worker expired on attempt 1" in made.suggest("x").reason
        assert not dead.renew(lease)
        redo = made.worker("w2").claim("w2")
        assert redo is not None and redo.attempts == 2 and redo.inputs == lease.inputs
        assert made.worker("w2").process(redo)
        late = {"error": "a stale result"}
        assert not dead.store(lease, late)  # fenced: stored nowhere
    views = [made.view() for made in (undisturbed, study)]
    assert views[1]["twin"] == views[0]["twin"] and views[1]["twin"]["identified"]
    offered = [made.suggest("bench-a").trial for made in (undisturbed, study)]
    assert offered[0] is not None and offered[1] is not None
    assert offered[1].gains == offered[0].gains and offered[1].kind == "verification"
    undisturbed.engine.dispose()


def test_a_computation_whose_workers_keep_dying_is_given_up(db_url: str) -> None:
    made = Bench(db_url, None)
    worker = made.worker()
    for attempt in range(1, 4):  # JobSettings' max_attempts: 3
        lease = worker.claim(f"dying-{attempt}")
        assert lease is not None and lease.attempts == attempt
        made.clock.advance(COMPUTE_LEASE + 1)
    assert worker.claim("w") is None
    view = made.view()
    assert view["status"] == "done" and view["compute"] is None
    assert view["reason"].startswith("tuning the model failed: tuning the model was not finished")
    assert "dying-3 expired on attempt 3 of 3" in view["reason"]
    made.engine.dispose()
