"""Wall time of the paper's study through the queue, next to the same study in-process.

The study: Structure 1 and Structure 3, BiOA, 12 runs each, the CLI's default budget. It is run
once in this process without a database (after warming up the kernels: the baseline), then
through the queue with 1 and 2 worker processes on SQLite and on PostgreSQL. For each queue
configuration it prints

- ``wall``: from starting the worker processes to the last one exiting (process start-up and
  kernel warm-up included);
- ``busy``: from the first claim to the last stored result (read from the database);
- ``runs``: the sum over runs of claim-to-result time (the per-run cost, whatever the scaling);
- the overhead ratios ``wall / ideal`` and ``busy / ideal``, where ``ideal`` is the in-process
  time divided by the number of workers (perfect scaling, no queue), and ``runs / in-process``;
- whether every stored J equals the in-process J bit for bit.

The in-process baseline is timed before and after the queue runs (their mean is the baseline),
and the load average is printed with the figures: on a shared machine other processes skew them.

    .venv/bin/python bench/queue.py [--budget 5000] [--runs 12] [--workers 1 2]
        [--databases sqlite postgres] [--postgres-url URL] [--json]
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import tempfile
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

# This file is named queue.py: keep its folder off sys.path so `import queue` finds the stdlib.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
sys.path.insert(0, str(_HERE.parent))

from sqlalchemy import create_engine, func, select, text  # noqa: E402
from sqlalchemy.engine import make_url  # noqa: E402

from drivetune.cli.jobs_cmds import DEFAULT_BUDGET  # noqa: E402
from drivetune.cli.output import format_table  # noqa: E402
from drivetune.jobs import migrate  # noqa: E402
from drivetune.jobs.db import make_engine, read_session  # noqa: E402
from drivetune.jobs.models import Run  # noqa: E402
from drivetune.jobs.queue import JobQueue  # noqa: E402
from drivetune.jobs.runner import run_study_in_process, warm_up  # noqa: E402
from drivetune.jobs.settings import get_settings  # noqa: E402
from drivetune.jobs.worker import start_worker_processes  # noqa: E402

DEFAULT_POSTGRES_URL = "postgresql+psycopg://postgres@127.0.0.1:5432/test"


def paper_specs(structures: list[int], runs: int, budget: int) -> list[dict[str, object]]:
    """The paper's study for each structure: BiOA, ``runs`` runs, ``budget`` evaluations."""
    return [
        {
            "problem": {"structure": structure},
            "optimizer": {"name": "bioa", "config": {}},
            "budget": {"max_evals": budget},
            "runs": runs,
            "seed": 0,
            "name": f"paper study, structure {structure}",
        }
        for structure in structures
    ]


@contextmanager
def fresh_database(kind: str, postgres_url: str) -> Iterator[str]:
    """Yield the URL of an empty database of ``kind`` (a temp SQLite file or a new PG schema)."""
    if kind == "sqlite":
        with tempfile.TemporaryDirectory() as folder:
            yield f"sqlite:///{Path(folder) / 'bench.sqlite'}"
        return
    schema = f"bench_queue_{uuid.uuid4().hex[:10]}"
    admin = create_engine(postgres_url)
    with admin.begin() as connection:
        connection.execute(text(f'CREATE SCHEMA "{schema}"'))
    url = make_url(postgres_url).update_query_dict({"options": f"-csearch_path={schema}"})
    try:
        yield url.render_as_string(hide_password=False)
    finally:
        with admin.begin() as connection:
            connection.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
        admin.dispose()


def through_queue(
    url: str, specs: list[dict[str, object]], workers: int
) -> tuple[float, float, float, list[float]]:
    """Run the studies with ``workers`` processes; return wall, busy, runs and the stored J."""
    migrate.upgrade(url)
    engine = make_engine(url)
    queue = JobQueue(engine)
    study_ids = [queue.enqueue(spec).study_id for spec in specs]
    start = time.perf_counter()
    processes = start_worker_processes(url, workers, exit_when_idle=True, log_level=logging.WARNING)
    for process in processes:
        process.join()
    wall = time.perf_counter() - start
    if any(process.exitcode != 0 for process in processes):
        raise RuntimeError(f"a worker failed: {[p.exitcode for p in processes]}")
    with read_session(engine) as session:
        first, last = session.execute(
            select(func.min(Run.started_at), func.max(Run.finished_at))
        ).one()
        rows = session.execute(
            select(Run.J, Run.started_at, Run.finished_at)
            .where(Run.study_id.in_(study_ids))
            .order_by(Run.study_id, Run.index)
        ).all()
    engine.dispose()
    runs = sum((end - begin).total_seconds() for _, begin, end in rows)
    return wall, (last - first).total_seconds(), runs, [float(row[0]) for row in rows]


def in_process_run(specs: list[dict[str, object]]) -> tuple[float, list[float]]:
    """Run the studies in this process without a database; return the time and every J."""
    start = time.perf_counter()
    fitness = [run.J for spec in specs for run in run_study_in_process(spec).runs]
    return time.perf_counter() - start, fitness


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=DEFAULT_BUDGET)
    parser.add_argument("--runs", type=int, default=12)
    parser.add_argument("--structures", type=int, nargs="+", default=[1, 3])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument(
        "--databases", nargs="+", choices=("sqlite", "postgres"), default=["sqlite", "postgres"]
    )
    parser.add_argument(
        "--postgres-url",
        default=os.environ.get("DRIVETUNE_TEST_POSTGRES_URL", DEFAULT_POSTGRES_URL),
    )
    parser.add_argument("--json", action="store_true", help="print JSON")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, stream=sys.stderr)

    specs = paper_specs(args.structures, args.runs, args.budget)
    warm_up()
    load_before = os.getloadavg()[0]
    before, baseline = in_process_run(specs)

    rows: list[dict[str, object]] = []
    for kind in args.databases:
        for workers in args.workers:
            with fresh_database(kind, args.postgres_url) as url:
                wall, busy, runs, stored = through_queue(url, specs, workers)
            rows.append(
                {
                    "database": kind,
                    "workers": workers,
                    "wall_s": wall,
                    "busy_s": busy,
                    "runs_s": runs,
                    "identical_J": stored == baseline,
                }
            )
            print(f"{kind} x{workers}: wall {wall:.1f} s", file=sys.stderr)
    after, _ = in_process_run(specs)
    in_process = (before + after) / 2
    for row in rows:
        ideal = in_process / int(row["workers"])  # type: ignore[call-overload]
        row.update(
            ideal_s=ideal,
            wall_ratio=float(row["wall_s"]) / ideal,  # type: ignore[arg-type]
            busy_ratio=float(row["busy_s"]) / ideal,  # type: ignore[arg-type]
            runs_ratio=float(row["runs_s"]) / in_process,  # type: ignore[arg-type]
        )

    header = {
        "study": {
            "structures": args.structures,
            "optimizer": "bioa",
            "runs": args.runs,
            "budget": args.budget,
        },
        "in_process_s": in_process,
        "in_process_before_after_s": [before, after],
        "load_average_before_after": [load_before, os.getloadavg()[0]],
        "lease_seconds": get_settings().lease_seconds,
        "heartbeat_seconds": get_settings().heartbeat_seconds,
        "cpus": os.cpu_count(),
    }
    if args.json:
        print(json.dumps({**header, "queue": rows}, indent=2))
        return 0
    print(
        f"paper study: structures {args.structures}, BiOA, {args.runs} runs x {args.budget} "
        f"evals; in-process (no database): {in_process:.2f} s (before {before:.2f} s, after "
        f"{after:.2f} s) on {os.cpu_count()} CPUs; load average {load_before:.2f} -> "
        f"{os.getloadavg()[0]:.2f}"
    )
    columns = ["database", "workers", "wall_s", "busy_s", "ideal_s", "wall_ratio", "busy_ratio"]
    columns += ["runs_s", "runs_ratio"]
    print(
        format_table(
            [*columns, "identical J"],
            [[row[c] for c in columns] + [row["identical_J"]] for row in rows],
        )
    )
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench.provenance import measured

    raise SystemExit(measured(main))
