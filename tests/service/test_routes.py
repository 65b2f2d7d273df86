"""Every route through the real app, on SQLite and on PostgreSQL (``db_url`` runs both)."""

from __future__ import annotations

import csv
import io

import pytest
from fastapi.testclient import TestClient

from drivetune.engine import Problem
from drivetune.service.api.schemas.events import EndEventData, ProgressEventData
from drivetune.sse import parse_events
from tests.helpers.service import API, WRITE, claim_one, finish_runs
from tests.helpers.specs import study_spec

PROBLEM_JSON = "application/problem+json"


def submit(client: TestClient, spec: dict | None = None, **headers: str) -> dict:
    response = client.post(f"{API}/studies", json=spec or study_spec(), headers=headers)
    assert response.status_code == 202, response.text
    return response.json()


def test_submit_returns_202_location_and_the_queued_study(client: TestClient) -> None:
    response = client.post(f"{API}/studies", json=study_spec(runs=4, seed=11, name="paper S1"))
    assert response.status_code == 202
    study = response.json()
    assert response.headers["location"] == f"{API}/studies/{study['id']}"
    assert study["status"] == "queued"
    assert (study["n_runs"], study["seed"], study["name"]) == (4, 11, "paper S1")
    assert study["structure"] == 1 and study["optimizer"] == "random"
    assert study["progress"]["runs"]["queued"] == 4
    assert study["progress"]["evaluations_total"] == 4 * 200
    assert study["problem_hash"] == Problem(structure=1).problem_hash()
    assert set(study["gain_bounds"]) == {"kp", "ki", "k1", "k4"}
    assert study["problem"]["structure"] == 1 and "plant" in study["problem"]
    assert study["links"]["events"] == f"{API}/studies/{study['id']}/events"
    assert study["best_run"] is None and study["summary"] is None


def test_get_study_reports_progress_summary_best_and_preferred_run(
    client: TestClient, db_url: str
) -> None:
    study = submit(client, study_spec(runs=3))
    finish_runs(db_url, [0.5, 0.3, 0.4])
    response = client.get(f"{API}/studies/{study['id']}")
    assert response.status_code == 200
    body = response.json()
    assert body["status"] == "succeeded"
    assert body["progress"]["runs_finished"] == 3 and body["progress"]["fraction"] == pytest.approx(
        60 / 600
    )
    assert body["summary"]["best"] == 0.3 and body["summary"]["worst"] == 0.5
    assert body["summary"]["best_run_index"] == 1
    assert body["best_run"]["index"] == 1 and body["best_run"]["J"] == 0.3
    assert body["preferred_run"]["index"] == body["preferred_run_index"]
    assert body["finished_at"] is not None


def test_list_filters_and_paginates_newest_first(client: TestClient) -> None:
    ids = [submit(client, study_spec(structure=s, seed=i))["id"] for i, s in enumerate([1, 3, 1])]
    submit(client, study_spec(optimizer="pso", max_evals=300, seed=9))
    everything = client.get(f"{API}/studies").json()
    assert [s["id"] for s in everything["items"]][1:] == ids[::-1]
    assert everything["next_cursor"] is None
    first = client.get(f"{API}/studies", params={"limit": 2}).json()
    second = client.get(
        f"{API}/studies", params={"limit": 2, "cursor": first["next_cursor"]}
    ).json()
    assert len(first["items"]) == 2 and len(second["items"]) == 2
    assert {s["id"] for s in first["items"]}.isdisjoint(s["id"] for s in second["items"])
    assert second["next_cursor"] is None
    s3 = client.get(f"{API}/studies", params={"structure": 3}).json()["items"]
    assert [s["id"] for s in s3] == [ids[1]]
    pso = client.get(f"{API}/studies", params={"optimizer": "pso"}).json()["items"]
    assert [s["optimizer"] for s in pso] == ["pso"]
    queued = client.get(f"{API}/studies", params={"status": "queued"}).json()["items"]
    assert len(queued) == 4
    assert client.get(f"{API}/studies", params={"status": "succeeded"}).json()["items"] == []


def test_cancel_stops_open_runs_and_needs_an_existing_study(
    client: TestClient, db_url: str
) -> None:
    study = submit(client, study_spec(runs=3))
    finish_runs(db_url, [0.7])
    claim_one(db_url)
    response = client.post(f"{API}/studies/{study['id']}/cancel", headers=WRITE)
    assert response.status_code == 200
    body = response.json()
    assert body["status"] == "cancelled"
    assert body["progress"]["runs"]["cancelled"] == 2 and body["progress"]["runs"]["succeeded"] == 1
    assert body["cancel_requested_at"] is not None
    again = client.post(f"{API}/studies/{study['id']}/cancel", headers=WRITE)
    assert again.status_code == 200 and again.json()["status"] == "cancelled"
    missing = client.post(f"{API}/studies/999/cancel", headers=WRITE)
    assert missing.status_code == 404 and missing.headers["content-type"] == PROBLEM_JSON


def test_runs_of_a_study_and_one_run_with_history(client: TestClient, db_url: str) -> None:
    study = submit(client, study_spec(runs=3))
    finish_runs(db_url, [0.5, 0.25])
    claim_one(db_url)
    page = client.get(f"{API}/studies/{study['id']}/runs").json()
    runs = page["items"]
    assert [r["index"] for r in runs] == [0, 1, 2]
    assert [r["status"] for r in runs] == ["succeeded", "succeeded", "running"]
    done = runs[1]
    for key in ("id", "index", "seed", "status", "attempts", "gains", "J", "nfev", "metrics"):
        assert key in done
    assert done["J"] == 0.25 and done["nfev"] == 20 and done["attempts"] == 1
    assert done["metrics"]["T2n"]["rmse_track"] == 0.25
    assert done["stability"]["stable"] is True
    assert runs[2]["progress"] == {"iteration": 3, "nfev": 40, "best_f": 0.5}
    assert len({r["seed"] for r in runs}) == 3
    paged = client.get(f"{API}/studies/{study['id']}/runs", params={"limit": 2}).json()
    assert [r["index"] for r in paged["items"]] == [0, 1]
    rest = client.get(
        f"{API}/studies/{study['id']}/runs", params={"cursor": paged["next_cursor"]}
    ).json()
    assert [r["index"] for r in rest["items"]] == [2]
    detail = client.get(f"{API}/runs/{done['id']}").json()
    assert detail["history"] == [
        {"iteration": 0, "nfev": 10, "best_f": 1.25},
        {"iteration": 1, "nfev": 20, "best_f": 0.25},
    ]
    assert detail["optimizer_config"] == {"batch_size": 10}
    assert detail["links"]["study"] == f"{API}/studies/{study['id']}"
    assert client.get(f"{API}/runs/999999").status_code == 404
    assert client.get(f"{API}/studies/999/runs").status_code == 404


def test_events_stream_progress_then_end_for_a_finished_study(
    client: TestClient, db_url: str
) -> None:
    study = submit(client, study_spec(runs=2))
    finish_runs(db_url, [0.4, 0.2])
    with client.stream("GET", f"{API}/studies/{study['id']}/events") as response:
        assert response.status_code == 200
        assert response.headers["content-type"].startswith("text/event-stream")
        assert response.headers["cache-control"] == "no-cache"
        events = list(parse_events(response.iter_lines()))
    assert [e.event for e in events] == ["progress", "end"]
    ProgressEventData.model_validate(events[0].json())  # the documented payloads
    EndEventData.model_validate(events[1].json())
    progress = events[0].json()
    assert progress["status"] == "succeeded" and progress["runs_finished"] == 2
    assert [r["best_J"] for r in progress["runs"]] == [0.4, 0.2]
    assert [r["nfev"] for r in progress["runs"]] == [20, 20]
    end = events[1].json()
    assert end["status"] == "succeeded" and end["summary"]["best"] == 0.2
    assert client.get(f"{API}/studies/999/events").status_code == 404


def test_events_follow_a_running_study_until_it_ends(client: TestClient, db_url: str) -> None:
    import threading

    study = submit(client, study_spec(runs=2))
    lease = claim_one(db_url)
    followed = threading.Event()  # the stream is open and its first event arrived

    def finish_later() -> None:
        assert followed.wait(30)
        finish_runs(db_url, [0.3])  # the other run
        from drivetune.jobs.db import make_engine
        from drivetune.jobs.queue import JobQueue
        from tests.helpers.service import ranked_outcome

        engine = make_engine(db_url)
        JobQueue(engine).finish(lease, ranked_outcome(lease, 0.6))
        engine.dispose()

    worker = threading.Thread(target=finish_later)
    worker.start()
    events = []
    with client.stream("GET", f"{API}/studies/{study['id']}/events") as response:
        for sent in parse_events(response.iter_lines()):
            events.append(sent)
            followed.set()
    worker.join()
    kinds = [e.event for e in events]
    assert kinds[-1] == "end" and kinds.count("end") == 1
    statuses = [e.json()["status"] for e in events if e.event == "progress"]
    assert statuses[0] == "running" and statuses[-1] == "succeeded"
    first_runs = events[0].json()["runs"]
    assert {r["status"] for r in first_runs} == {"running", "queued"}
    assert any(r["iteration"] == 3 and r["nfev"] == 40 for r in first_runs)
    assert [int(e.id) for e in events] == sorted(int(e.id) for e in events)


def test_a_stream_closes_after_its_time_limit_with_keep_alives(client: TestClient) -> None:
    import time

    study = submit(client, study_spec(runs=1))  # no worker: it stays queued
    started = time.monotonic()
    with client.stream("GET", f"{API}/studies/{study['id']}/events") as response:
        lines = list(response.iter_lines())
    elapsed = time.monotonic() - started
    assert 2.0 <= elapsed < 10.0
    events = list(parse_events(lines))
    assert [e.event for e in events] == ["progress"]  # nothing changed: one snapshot only
    assert events[0].json()["status"] == "queued"
    assert lines.count(": keep-alive") >= 5  # every 0.2 s of silence
    assert lines[-2] == ": stream time limit reached; reconnect to continue"


def test_export_csv_and_json(client: TestClient, db_url: str) -> None:
    study = submit(client, study_spec(runs=2))
    finish_runs(db_url, [0.4, 0.2])
    response = client.get(f"{API}/studies/{study['id']}/export", params={"format": "csv"})
    assert response.status_code == 200 and response.headers["content-type"].startswith("text/csv")
    assert "attachment" in response.headers["content-disposition"]
    rows = list(csv.DictReader(io.StringIO(response.text)))
    assert [float(r["J"]) for r in rows] == [0.4, 0.2]
    assert {"kp", "ki", "k1", "k4", "rmse_track@T2n", "itae_tors@5T2n"} <= set(rows[0])
    exported = client.get(f"{API}/studies/{study['id']}/export", params={"format": "json"}).json()
    assert exported["study"]["id"] == study["id"]
    assert [len(r["history"]) for r in exported["runs"]] == [2, 2]
    assert client.get(f"{API}/studies/{study['id']}/export?format=xml").status_code == 422


def test_leaderboard_ranks_runs_of_the_same_problem(client: TestClient, db_url: str) -> None:
    a = submit(client, study_spec(runs=2, name="a"))
    finish_runs(db_url, [0.5, 0.2])
    b = submit(client, study_spec(optimizer="pso", max_evals=300, runs=2, name="b"))
    finish_runs(db_url, [0.3, 0.9])
    other = submit(client, study_spec(runs=1, problem={"structure": 1, "penalty": 500.0}))
    finish_runs(db_url, [0.01])
    board = client.get(f"{API}/leaderboard", params={"structure": 1}).json()
    assert board["problem_hash"] == Problem(structure=1).problem_hash()
    assert [(e["study_id"], e["J"]) for e in board["entries"]] == [
        (a["id"], 0.2),
        (b["id"], 0.3),
        (a["id"], 0.5),
        (b["id"], 0.9),
    ]
    top = board["entries"][0]
    assert top["rank"] == 1 and top["optimizer"] == "random" and top["study_name"] == "a"
    assert set(top["metrics"]["T2n"]) == {"rmse_track", "rmse_tors", "itae_track", "itae_tors"}
    assert top["gains"]["kp"] == 30.0
    only_pso = client.get(f"{API}/leaderboard", params={"structure": 1, "optimizer": "pso"}).json()
    assert [e["J"] for e in only_pso["entries"]] == [0.3, 0.9]
    limited = client.get(f"{API}/leaderboard", params={"structure": 1, "limit": 1}).json()
    assert len(limited["entries"]) == 1
    custom = client.get(
        f"{API}/leaderboard", params={"structure": 1, "problem": other["problem_hash"]}
    ).json()
    assert [e["J"] for e in custom["entries"]] == [0.01]
    assert client.get(f"{API}/leaderboard", params={"structure": 2}).json()["entries"] == []


def test_leaderboard_ranks_feasible_runs_first_then_by_violation(
    client: TestClient, db_url: str
) -> None:
    problem = {"structure": 1, "limits": {"shaft_torque_peak": 3.0}}
    a = submit(client, study_spec(runs=3, name="a", problem=problem))
    finish_runs(db_url, [0.2, 0.5, 0.3], violations=[0.5, 0.0, 0.1])
    b = submit(client, study_spec(runs=2, name="b", problem=problem))
    finish_runs(db_url, [0.9, 0.25], violations=[0.0, 0.1])
    assert a["problem_hash"] == b["problem_hash"] != Problem(structure=1).problem_hash()
    board = client.get(
        f"{API}/leaderboard", params={"structure": 1, "problem": a["problem_hash"]}
    ).json()
    ranked = [(e["study_id"], e["J"], e["feasible"], e["violation"]) for e in board["entries"]]
    assert ranked == [
        (a["id"], 0.5, True, 0.0),  # feasible, by J
        (b["id"], 0.9, True, 0.0),
        (b["id"], 0.25, False, 0.1),  # then infeasible, by violation, then J
        (a["id"], 0.3, False, 0.1),
        (a["id"], 0.2, False, 0.5),  # the lowest J, but the largest violation: last
    ]
    assert all("limits" not in e["metrics"] for e in board["entries"])
    # the study's best and preferred run are its feasible run, not its lowest J
    study = client.get(f"{API}/studies/{a['id']}").json()
    assert study["summary"]["best_run_index"] == 1 and study["preferred_run_index"] == 1
    assert study["summary"]["infeasible_runs"] == [0, 2]
    plain = client.get(f"{API}/leaderboard", params={"structure": 1}).json()
    assert plain["entries"] == []  # another problem


def test_compare_two_studies(client: TestClient, db_url: str) -> None:
    a = submit(client, study_spec(runs=3))
    finish_runs(db_url, [1.0, 1.005, 1.2])
    b = submit(client, study_spec(optimizer="pso", max_evals=300, runs=2))
    finish_runs(db_url, [1.02, 1.3])
    result = client.get(f"{API}/compare", params={"studies": f"{a['id']},{b['id']}"}).json()
    assert result["best_seen"] == 1.0 and result["same_problem"] is True
    sa, sb = result["studies"]
    assert (sa["study_id"], sa["count"], sa["median"]) == (a["id"], 3, 1.005)
    assert sa["success_rate"] == pytest.approx(2 / 3) and sb["success_rate"] == 0.0
    assert sb["optimizer"] == "pso" and sb["finished"] == 2
    (pair,) = result["pairs"]
    assert (pair["a"], pair["b"]) == (a["id"], b["id"])
    assert pair["a12"] == pytest.approx(1 / 6) and pair["lower"] == a["id"]
    assert 0.0 < pair["p_value"] <= 1.0 and pair["p_holm"] == pair["p_value"]
    wide = client.get(
        f"{API}/compare", params={"studies": f"{a['id']},{b['id']}", "tolerance": 0.5}
    ).json()
    assert [s["success_rate"] for s in wide["studies"]] == [1.0, 1.0]
    assert client.get(f"{API}/compare", params={"studies": f"{a['id']},999"}).status_code == 404
    assert client.get(f"{API}/compare", params={"studies": f"{a['id']}"}).status_code == 422


def test_optimizers_and_structures(client: TestClient) -> None:
    optimizers = {o["name"]: o for o in client.get(f"{API}/optimizers").json()}
    assert {"bioa", "pso", "gwo"} <= set(optimizers)
    assert "population" in optimizers["bioa"]["config_schema"]["properties"]
    assert optimizers["gwo"]["citation"]
    structures = client.get(f"{API}/structures").json()
    assert [s["structure"] for s in structures] == [1, 2, 3]
    s3 = structures[2]
    assert s3["gain_names"] == ["kp", "ki", "k1", "k7", "td"]
    assert s3["default_bounds"]["td"] == [0.001, 0.203]
    assert s3["default_problem_hash"] == Problem(structure=3).problem_hash()


def test_simulate_returns_responses_and_metrics_per_inertia(client: TestClient) -> None:
    body = {
        "structure": 1,
        "gains": {"kp": 30.0, "ki": 155.1082, "k1": 0.1748, "k4": 0.00057},
        "t2_scales": [1.0, 3.0],
        "max_points": 500,
    }
    response = client.post(f"{API}/simulate", json=body)
    assert response.status_code == 200, response.text
    out = response.json()
    assert out["stride"] == 8 and len(out["t"]) == 500  # 4000 samples of the default scenario
    assert [r["t2_scale"] for r in out["responses"]] == [1.0, 3.0]
    nominal = out["responses"][0]
    for key in (
        "omega_motor",
        "omega_load",
        "torque_motor",
        "torque_shaft",
        "torque_shaft_estimate",
    ):
        assert len(nominal[key]) == 500
    assert nominal["omega_load"][-1] == pytest.approx(1.0, abs=0.05)  # tracks the reference
    assert nominal["metrics"]["rmse_track"] > 0 and nominal["metrics"]["itae_track"] > 0
    assert out["responses"][1]["metrics"]["rmse_track"] != nominal["metrics"]["rmse_track"]


def test_simulate_rejects_oversized_and_invalid_requests(client: TestClient) -> None:
    gains = {"kp": 30.0, "ki": 155.0, "k1": 0.17, "k4": 0.0}
    big = client.post(
        f"{API}/simulate",
        json={"structure": 1, "gains": gains, "scenario": {"horizon": 20, "Ts": 1e-4}},
    )
    assert big.status_code == 422 and big.headers["content-type"] == PROBLEM_JSON
    assert "exceeds" in big.json()["detail"]
    wrong = client.post(f"{API}/simulate", json={"structure": 1, "gains": {"kp": 30.0}})
    assert wrong.status_code == 422 and "missing gain" in wrong.json()["detail"]
    unknown = client.post(f"{API}/simulate", json={"structure": 1, "gains": gains, "x": 1})
    assert unknown.status_code == 422


def test_health_readiness_and_the_root_page(client: TestClient) -> None:
    assert client.get("/healthz").json() == {"status": "ok"}
    ready = client.get("/readyz")
    assert ready.status_code == 200 and ready.json()["status"] == "ready"
    root = client.get("/")
    assert root.status_code == 200 and "text/html" in root.headers["content-type"]
    assert "/docs" in root.text
    assert client.get("/openapi.json").json()["info"]["title"] == "drivetune"
