"""How long a PostgreSQL outage a ``drivetune worker`` waits out, and what it keeps.

For each outage length: a fresh schema, a study of ``--runs`` real runs (Structure 1, random
search, ``--budget`` evaluations each), one ``drivetune worker --exit-when-idle`` process talking
to PostgreSQL through a loopback TCP proxy (:mod:`testsupport.tcp_proxy`) with a lease far
shorter than the outage. Once the first run shows progress the proxy is cut (connections reset,
new ones refused) for the outage's length, then restored. Printed per outage: whether the worker
exited 0, the runs' statuses and attempts, whether every stored J equals the same run computed
in this process, the outage and failed-attempt counts the worker logged ("database reachable
again after …"), and the time from the restore to the study's end. The load average is printed
too: the machine may be shared.

    .venv/bin/python bench/outage.py [--outages 10 60 180] [--runs 3] [--budget 20000]
        [--postgres-url URL]
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

# bench/queue.py would shadow the stdlib's queue: keep this folder off sys.path.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
sys.path.insert(0, str(_HERE.parent))

from sqlalchemy import create_engine, select, text  # noqa: E402
from sqlalchemy.engine import make_url  # noqa: E402

from drivetune.jobs import migrate  # noqa: E402
from drivetune.jobs.db import make_engine, read_session  # noqa: E402
from drivetune.jobs.models import Run  # noqa: E402
from drivetune.jobs.queue import JobQueue  # noqa: E402
from drivetune.jobs.runner import execute_run  # noqa: E402
from testsupport.tcp_proxy import TcpProxy  # noqa: E402

DEFAULT_POSTGRES_URL = "postgresql+psycopg://postgres@127.0.0.1:5432/test"
_RECOVERED = re.compile(r"database reachable again after ([\d.]+) s \((\d+) failed attempts\)")
ENV = {
    "DRIVETUNE_LEASE_SECONDS": "5",
    "DRIVETUNE_HEARTBEAT_SECONDS": "1",
    "DRIVETUNE_POLL_SECONDS": "0.2",
}


def one_outage(base: str, outage: float, runs: int, budget: int) -> dict[str, object]:
    """Run the study through a proxy cut for ``outage`` seconds; return what happened."""
    admin = create_engine(base, isolation_level="AUTOCOMMIT")
    schema = f"dt_outage_{uuid.uuid4().hex[:10]}"
    with admin.connect() as connection:
        connection.execute(text(f'CREATE SCHEMA "{schema}"'))
    url = make_url(base).update_query_dict({"options": f"-csearch_path={schema}"})
    direct = url.render_as_string(hide_password=False)
    proxy = TcpProxy((url.host or "127.0.0.1", url.port or 5432))
    proxied = url.set(host="127.0.0.1", port=proxy.port).render_as_string(hide_password=False)
    try:
        migrate.upgrade(direct)
        engine = make_engine(direct)
        spec = {
            "problem": {"structure": 1},
            "optimizer": {"name": "random", "config": {}},
            "budget": {"max_evals": budget},
            "runs": runs,
            "seed": 11,
        }
        study_id = JobQueue(engine).enqueue(spec).study_id
        with tempfile.NamedTemporaryFile("w+", suffix=".log") as log_file:
            command = [sys.executable, "-m", "drivetune.cli", "worker", "--db", proxied]
            worker = subprocess.Popen(
                [*command, "--exit-when-idle"],
                stdout=log_file,
                stderr=log_file,
                env={**os.environ, **ENV},
            )
            while not any(r.progress_iteration for r in _runs(engine, study_id)):
                time.sleep(0.2)
            proxy.cut()
            time.sleep(outage)
            proxy.restore()
            restored = time.monotonic()
            code = worker.wait(600)
            finished_after = time.monotonic() - restored
            log = Path(log_file.name).read_text()
        stored = _runs(engine, study_id)
        same_j = [r.J for r in stored] == [execute_run(spec, i).J for i in range(runs)]
        engine.dispose()
        return {
            "outage_s": outage,
            "exit": code,
            "runs": [(r.status, r.attempts) for r in stored],
            "same_J": same_j,
            "logged": [(float(s), int(n)) for s, n in _RECOVERED.findall(log)],
            "unavailable_lines": log.count("database unavailable while"),
            "end_after_restore_s": round(finished_after, 1),
            "tracebacks": log.count("Traceback"),
        }
    finally:
        proxy.close()
        with admin.connect() as connection:
            connection.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
        admin.dispose()


def _runs(engine: object, study_id: int) -> list[Run]:
    with read_session(engine) as session:  # type: ignore[arg-type]
        query = select(Run).where(Run.study_id == study_id).order_by(Run.index)
        return list(session.execute(query).scalars())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--outages", type=float, nargs="+", default=[10.0, 60.0, 180.0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--budget", type=int, default=20_000)
    parser.add_argument(
        "--postgres-url",
        default=os.environ.get("DRIVETUNE_TEST_POSTGRES_URL", DEFAULT_POSTGRES_URL),
    )
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()}; lease {ENV['DRIVETUNE_LEASE_SECONDS']} s")
    for outage in args.outages:
        print(one_outage(args.postgres_url, outage, args.runs, args.budget), flush=True)
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench.provenance import measured

    raise SystemExit(measured(main))
