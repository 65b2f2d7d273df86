"""CPU time per request of the API's common reads, in process, without HTTP or a load generator.

``bench/load.py`` measures the real server under load, but on a shared machine its CPU figure
moves with whatever else runs. This benchmark isolates the application: it calls the ASGI app
(middleware, routing, dependencies, route threads, queries, serialisation — everything but
uvicorn's HTTP parsing) directly from a minimal driver on uvloop, one endpoint of the
dashboard's read mix at a time, and reports the process CPU time per request (all threads),
the minimum and the median over repeats (the minimum is the figure least disturbed by other
processes).

The database is the one ``bench/load.py`` reads: a finished paper study (Structure 1, 12 BiOA
runs) and a long Structure 3 study with two runs in progress, built once by a real
``drivetune serve`` (a copy taken while the workers run) and kept at ``--db``.

    .venv/bin/python bench/api_cpu.py --db /tmp/drivetune-api-cpu.sqlite
    .venv/bin/python bench/api_cpu.py --db /tmp/drivetune-api-cpu.sqlite --requests 500 --json
    py-spy record --format raw -o /tmp/api.txt -- .venv/bin/python bench/api_cpu.py --db ...

With ``--concurrency N`` the requests of one endpoint are issued N at a time (the thread pool
and the event loop then interleave them, as under load).

``--instructions`` counts instead of timing, the figure that other processes cannot disturb:
it runs this benchmark once under ``valgrind --tool=callgrind`` (a few minutes), zeroing the
counters before each endpoint's ``--requests`` requests and dumping them after, and reports
the instructions executed per request (all threads; start-up and warm-up excluded).

    .venv/bin/python bench/api_cpu.py --db /tmp/drivetune-api-cpu.sqlite --instructions
"""

from __future__ import annotations

import sys
from pathlib import Path

# bench/queue.py would shadow the standard library's queue module (asyncio needs the real one).
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]

import argparse  # noqa: E402
import asyncio  # noqa: E402
import importlib.util  # noqa: E402
import json  # noqa: E402
import logging  # noqa: E402
import os  # noqa: E402
import re  # noqa: E402
import shutil  # noqa: E402
import sqlite3  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from typing import Any  # noqa: E402

log = logging.getLogger("bench.api_cpu")

API = "/api/v1"


def _load_bench() -> Any:
    """``bench/load.py`` as a module (its study preparation and request mix)."""
    spec = importlib.util.spec_from_file_location("bench_load", _HERE / "load.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def build_database(target: Path) -> dict[str, int]:
    """Fill a database as ``bench/load.py`` does and copy it to ``target`` while the workers
    run the long study; return the study ids."""
    from testsupport.process import ServeProcess

    bench = _load_bench()
    with tempfile.TemporaryDirectory(prefix="drivetune-api-cpu-") as tmp:
        server = ServeProcess(Path(tmp), workers=2, env={"DRIVETUNE_API_TOKEN": ""})
        url = server.start()
        try:
            ids = bench.prepare(url)
            source = sqlite3.connect(Path(tmp) / "drivetune.sqlite")
            copy = sqlite3.connect(target)
            try:
                source.backup(copy)
            finally:
                copy.close()
                source.close()
        finally:
            server.stop()
    target.with_suffix(".ids.json").write_text(json.dumps(ids))
    return ids


def database(path: Path) -> tuple[Path, dict[str, int]]:
    """A private copy of the benchmark database (built at ``path`` on first use)."""
    ids_file = path.with_suffix(".ids.json")
    if path.exists() and ids_file.exists():
        ids = json.loads(ids_file.read_text())
    else:
        log.info("building the benchmark database at %s (a few minutes)", path)
        ids = build_database(path)
    work = Path(tempfile.mkdtemp(prefix="drivetune-api-cpu-")) / "db.sqlite"
    shutil.copy(path, work)
    return work, ids


class Driver:
    """Calls an ASGI app as a server would, with as little work of its own as possible."""

    def __init__(self, app: Any, state: dict[str, Any]) -> None:
        self.app = app
        self.state = state

    async def get(self, target: str) -> tuple[int, bytes]:
        """``GET target``; return the status and the body."""
        path, _, query = target.partition("?")
        scope = {
            "type": "http",
            "asgi": {"version": "3.0", "spec_version": "2.4"},
            "http_version": "1.1",
            "method": "GET",
            "scheme": "http",
            "path": path,
            "raw_path": path.encode(),
            "query_string": query.encode(),
            "root_path": "",
            "headers": [(b"host", b"127.0.0.1:8000")],
            "client": ("127.0.0.1", 50000),
            "server": ("127.0.0.1", 8000),
            "state": dict(self.state),
        }
        status = 0
        body: list[bytes] = []

        async def receive() -> dict[str, Any]:
            return {"type": "http.request", "body": b"", "more_body": False}

        async def send(message: dict[str, Any]) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
            elif message["type"] == "http.response.body":
                body.append(message.get("body", b""))

        await self.app(scope, receive, send)
        return status, b"".join(body)


async def measure(
    db: Path, ids: dict[str, int], requests: int, repeats: int, concurrency: int
) -> dict[str, Any]:
    """CPU milliseconds per request of every endpoint of the mix (min and median of repeats)."""
    from drivetune.service.api import create_app

    bench = _load_bench()
    app = create_app(f"sqlite:///{db}", tune_gc=True)  # as drivetune serve builds it
    mix = bench.request_mix(ids)
    results: dict[str, dict[str, float]] = {}
    state: dict[str, Any] = {}
    async with app.router.lifespan_context(app) as maybe_state:
        state.update(maybe_state or {})
        driver = Driver(app, state)
        for _, path in mix:  # warm up: first-use imports, caches, connections
            for _ in range(20):
                status, _ = await driver.get(API + path)
                if status != 200:
                    raise RuntimeError(f"GET {path}: HTTP {status}")
        for label, path in mix:
            target = API + path
            samples = []
            for _ in range(repeats):
                _callgrind("--zero")  # under --instructions: count this endpoint's requests only
                started = time.process_time()
                for _ in range(requests // concurrency):
                    await asyncio.gather(*(driver.get(target) for _ in range(concurrency)))
                cpu = time.process_time() - started
                _callgrind("--dump")
                samples.append(1000.0 * cpu / (requests // concurrency * concurrency))
            results[label] = {"min_ms": min(samples), "median_ms": statistics.median(samples)}
    mean_min = statistics.fmean(r["min_ms"] for r in results.values())
    mean_median = statistics.fmean(r["median_ms"] for r in results.values())
    return {
        "requests": requests,
        "repeats": repeats,
        "concurrency": concurrency,
        "by_endpoint": results,
        "mix_min_ms": mean_min,
        "mix_median_ms": mean_median,
    }


def _callgrind(command: str) -> None:
    """Zero or dump the counters of callgrind when it runs this process (``--instructions``)."""
    if os.environ.get("DRIVETUNE_API_CPU_CALLGRIND"):
        subprocess.run(["callgrind_control", command, str(os.getpid())], capture_output=True)


def count_instructions(db: Path, requests: int) -> dict[str, Any]:
    """Instructions per request of every endpoint, from one run under callgrind whose counters
    are zeroed before and dumped after each endpoint's requests (see the module)."""
    with tempfile.TemporaryDirectory(prefix="drivetune-callgrind-") as tmp:
        command = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={tmp}/out"]
        command += [sys.executable, __file__, "--db", str(db), "--repeats", "1"]
        command += ["--requests", str(requests)]
        env = {**os.environ, "DRIVETUNE_API_CPU_CALLGRIND": "1"}
        subprocess.run(command, capture_output=True, text=True, check=True, env=env)
        dumps = sorted(Path(tmp).glob("out.*"), key=lambda p: int(p.name.rsplit(".", 1)[1]))
        totals = []
        for dump in dumps:
            match = re.search(r"^summary: (\d+)", dump.read_text(), flags=re.MULTILINE)
            if match is not None:
                totals.append(int(match.group(1)))
    bench = _load_bench()
    labels = [label for label, _ in bench.request_mix({"finished": 0, "busy": 0})]
    if len(totals) < len(labels):
        raise RuntimeError(f"callgrind wrote {len(totals)} dumps, expected {len(labels)}")
    by_endpoint = {label: total / requests for label, total in zip(labels, totals, strict=False)}
    return {
        "requests": requests,
        "by_endpoint": by_endpoint,
        "instructions_per_request": statistics.fmean(by_endpoint.values()),
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; return 0 (figures are reported, not judged)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--db", type=Path, default=Path(tempfile.gettempdir()) / "api-cpu.sqlite")
    parser.add_argument("--requests", type=int, default=400, help="per endpoint and repeat")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--concurrency", type=int, default=1)
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.add_argument(
        "--instructions", action="store_true", help="count instructions under callgrind"
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    logging.getLogger("httpx").setLevel(logging.WARNING)
    logging.getLogger("alembic").setLevel(logging.WARNING)
    import uvloop

    if args.instructions:
        database(args.db)  # built once, outside valgrind
        counted = count_instructions(args.db, args.requests)
        print(
            f"in-process ASGI reads under callgrind, {counted['requests']} requests per "
            "endpoint: million instructions per request"
        )
        for label, value in counted["by_endpoint"].items():
            print(f"  {label:<28} {value / 1e6:6.2f}")
        print(f"  {'mix (mean)':<28} {counted['instructions_per_request'] / 1e6:6.2f}")
        return 0
    db, ids = database(args.db)
    try:
        load_before = os.getloadavg()
        report = uvloop.run(measure(db, ids, args.requests, args.repeats, args.concurrency))
        report["load_before"] = load_before
        report["load_after"] = os.getloadavg()
    finally:
        shutil.rmtree(db.parent, ignore_errors=True)
    if args.json:
        json.dump(report, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    print(
        f"in-process ASGI reads, {report['requests']} requests x {report['repeats']} repeats per "
        f"endpoint, concurrency {report['concurrency']}; load average before "
        + " ".join(f"{v:.1f}" for v in report["load_before"])
        + ", after "
        + " ".join(f"{v:.1f}" for v in report["load_after"])
        + f" ({os.cpu_count()} cores)"
    )
    width = max(len(label) for label in report["by_endpoint"])
    print(f"{'endpoint':<{width}}  CPU ms/request  min   median")
    for label, figures in report["by_endpoint"].items():
        print(f"{label:<{width}}  {figures['min_ms']:20.2f}  {figures['median_ms']:6.2f}")
    print(
        f"{'mix (mean)':<{width}}                {report['mix_min_ms']:5.2f}  "
        f"{report['mix_median_ms']:6.2f}"
    )
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench.provenance import measured

    raise SystemExit(measured(main))
