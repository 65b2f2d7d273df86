"""A multi-objective study's progress snapshot, read as the service reads it for every event
stream: without loading numba into the web process (it imported the engine's objectives, which
load the kernels, on the first poll of the dashboard's live list), and with a hypervolume of 0,
not -0, before a run's front holds a feasible point (``study watch`` printed ``hypervolume -0``).
"""

from __future__ import annotations

import json
import math

from tests.test_layering import _modules_loaded_by, _numerical

#: A study of two objectives with one running run, in an in-memory SQLite database, then its
#: progress snapshot and its comparison samples (the two reads that tell J from hypervolume).
SNAPSHOT = """
import datetime, json, sqlalchemy
from sqlalchemy.orm import Session
from drivetune.jobs.models import Base, Run, Study
from drivetune.service.queries.rankings import study_samples
from drivetune.service.queries.runs import progress_snapshot
engine = sqlalchemy.create_engine("sqlite://")
Base.metadata.create_all(engine)
now = datetime.datetime.now(datetime.UTC)
with Session(engine) as session:
    session.add(Study(
        id=1, spec={}, problem={"structure": 1, "objectives": ["J", "torque_peak"]},
        problem_hash="0" * 64, structure=1, gain_bounds={}, optimizer="nsga2", max_evals=10,
        n_runs=1, seed=0, request_fingerprint="0" * 64, selection_tolerance=0.01,
        selection_rule="min_feedback", created_at=now, updated_at=now,
    ))
    session.add(Run(study_id=1, index=0, seed=0, status="running", progress_best_f=0.0,
                    created_at=now, updated_at=now))
    session.commit()
    snapshot = progress_snapshot(session, 1)
    study_samples(session, [1])
print(json.dumps({"measure": snapshot.measure, "hypervolume": snapshot.runs[0]["hypervolume"]}),
      file=open("{out}", "w"))
"""


def test_a_multi_objective_snapshot_loads_no_numba_and_says_zero(tmp_path) -> None:
    out = tmp_path / "snapshot.json"
    loaded = _modules_loaded_by(SNAPSHOT.replace("{out}", str(out)))
    assert _numerical(loaded) == []
    read = json.loads(out.read_text())
    assert read["measure"] == "hypervolume"
    assert read["hypervolume"] == 0.0 and math.copysign(1.0, read["hypervolume"]) == 1.0
