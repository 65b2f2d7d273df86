"""Bounded load test of the HTTP API, on loopback only.

Starts a real ``drivetune serve`` (free port on 127.0.0.1, temporary SQLite database, two
worker processes), fills it with one finished paper study (Structure 1, 12 BiOA runs) and keeps
both workers busy on a long Structure 3 study (4 runs of 10⁶ evaluations; ``--idle-workers``
lets them finish a short one instead); then reads studies, one study, its runs and the
leaderboard — the dashboard's mix — for a fixed duration, with a minimal asyncio HTTP/1.1
client (keep-alive connections) so that the generator costs little CPU, in one of two modes:

* ``--mode open`` (what a user sees): requests arrive at a fixed rate (``--rate`` per second)
  whether or not earlier ones have been answered, each on an idle connection (a new one if
  none is free); latency counts from the request's scheduled arrival, so a slow server's queue
  shows up in it instead of slowing the arrivals down (no coordinated omission).
* ``--mode closed`` (peak throughput): N clients send back to back with no think time; the
  latency is then about clients / throughput and says little about a user's wait.
* ``--mode streams`` (issue 27): ``--streams`` progress streams stay open on a 40-run study
  the workers are computing, while ``/healthz`` and the read mix are probed at ``--rate``
  per second (open loop); the figures are the probes' latencies and the events the streams
  received. The streams all come from this one client, so its per-client cap is raised.

In open mode, 503 answers (load shedding, ``Retry-After``) are counted apart from errors, and
after the burst ``--after`` sequential requests check that no backlog is left.

Prints p50/p95/p99 latency overall and per endpoint, requests, throughput, errors, the API
process's CPU time per request and the load average before and after (the machine may be
shared).

    .venv/bin/python bench/load.py --mode open --rate 200 --seconds 20
    .venv/bin/python bench/load.py --mode open --rate 400 --seconds 20
    .venv/bin/python bench/load.py --mode streams --streams 500 --rate 20 --seconds 30
    .venv/bin/python bench/load.py --mode closed --clients 50 --idle-workers
    .venv/bin/python bench/load.py --clients 10 --seconds 5 --json
    .venv/bin/python bench/load.py --mode closed --idle-workers --py-spy /tmp/serve.txt
    .venv/bin/python bench/load.py --mode closed --idle-workers --perf /tmp/serve.perf
"""

from __future__ import annotations

import sys
from pathlib import Path

# Run as a script, this directory comes first on sys.path, where bench/queue.py would shadow the
# standard library's queue module (asyncio needs the real one).
if sys.path and Path(sys.path[0]).resolve() == Path(__file__).resolve().parent:
    del sys.path[0]
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # testsupport, outside the wheel

import argparse
import asyncio
import json
import logging
import os
import random
import signal
import subprocess
import tempfile
import time
from collections import defaultdict
from typing import Any

import httpx
import numpy as np
import psutil

from testsupport.process import ServeProcess

log = logging.getLogger("bench.load")

API = "/api/v1"


def study(structure: int, max_evals: int, runs: int = 12) -> dict[str, Any]:
    """The paper's study shape (BiOA, 12 runs) with a chosen budget."""
    return {
        "problem": {"structure": structure},
        "optimizer": {"name": "bioa"},
        "budget": {"max_evals": max_evals},
        "runs": runs,
        "seed": 1,
        "name": f"load S{structure}",
    }


def prepare(
    url: str, timeout: float = 300.0, *, idle_workers: bool = False, busy_runs: int = 4
) -> dict[str, int]:
    """Submit a small study and wait for it, then a long one of ``busy_runs`` runs and wait
    until both workers run (with ``idle_workers``, a short one, and wait until it has
    finished)."""
    with httpx.Client(base_url=url + API, timeout=30) as http:
        finished = http.post("/studies", json=study(1, 400)).raise_for_status().json()["id"]
        deadline = time.monotonic() + timeout
        while http.get(f"/studies/{finished}").json()["status"] != "succeeded":
            if time.monotonic() > deadline:
                raise RuntimeError("the warm-up study did not finish")
            time.sleep(0.5)
        budget = 400 if idle_workers else min(1_000_000, 10_000_000 // busy_runs)  # minutes
        long_study = study(3, budget, runs=busy_runs)
        busy = http.post("/studies", json=long_study).raise_for_status().json()["id"]
        while True:
            detail = http.get(f"/studies/{busy}").json()
            if (
                (detail["status"] == "succeeded")
                if idle_workers
                else (detail["progress"]["runs"]["running"] >= 2)
            ):
                break
            if time.monotonic() > deadline:
                raise RuntimeError("the workers did not start the long study")
            time.sleep(0.2)
    return {"finished": finished, "busy": busy}


def request_mix(ids: dict[str, int]) -> list[tuple[str, str]]:
    """The endpoints a client picks from, equally often: (label, path)."""
    return [
        ("GET /studies", "/studies"),
        ("GET /studies/{id}", f"/studies/{ids['finished']}"),
        ("GET /studies/{id} (running)", f"/studies/{ids['busy']}"),
        ("GET /studies/{id}/runs", f"/studies/{ids['finished']}/runs"),
        ("GET /leaderboard", "/leaderboard?structure=1"),
    ]


class Connection:
    """One keep-alive HTTP/1.1 connection with a minimal client: the generator must cost far
    less CPU than the server it measures (they share this machine's cores), which a full
    client library does not."""

    def __init__(self, host: str, port: int) -> None:
        self.host, self.port = host, port
        self.reader: asyncio.StreamReader | None = None
        self.writer: asyncio.StreamWriter | None = None

    async def get(self, path: str) -> int:
        """Send ``GET path``; read the whole response; return its status code."""
        if self.writer is None:
            self.reader, self.writer = await asyncio.open_connection(self.host, self.port)
        assert self.reader is not None
        self.writer.write(f"GET {path} HTTP/1.1\r\nHost: {self.host}\r\n\r\n".encode())
        head = await self.reader.readuntil(b"\r\n\r\n")
        lines = head.decode("latin-1").split("\r\n")
        status = int(lines[0].split(" ", 2)[1])
        headers = dict(line.split(": ", 1) for line in lines[1:] if ": " in line)
        lowered = {k.lower(): v for k, v in headers.items()}
        if "content-length" not in lowered:
            raise ValueError(f"{path}: response without Content-Length")
        await self.reader.readexactly(int(lowered["content-length"]))
        if lowered.get("connection", "").lower() == "close":
            await self.close()
        return status

    async def close(self) -> None:
        """Close the connection (a later request opens a new one)."""
        if self.writer is not None:
            self.writer.close()
            try:
                await self.writer.wait_closed()
            except OSError:  # reset by the server: closed all the same
                pass
        self.reader = self.writer = None


async def fetch(
    connection: Connection,
    label: str,
    path: str,
    errors: dict[str, int],
    *,
    retry_closed: bool = False,
) -> bool:
    """``GET path`` on ``connection``, tallying failures; True if the connection is reusable.

    With ``retry_closed`` (an idle keep-alive connection, which the server may have closed) a
    request that fails before its response is retried once on a new connection, as an HTTP
    client does with a GET.
    """
    try:
        try:
            status = await connection.get(API + path)
        except (OSError, asyncio.IncompleteReadError):
            if not retry_closed:
                raise
            await connection.close()
            status = await connection.get(API + path)
    except (OSError, ValueError, asyncio.IncompleteReadError) as exc:
        errors[f"{label}: {type(exc).__name__}"] += 1
        await connection.close()
        return False
    if status != 200:
        errors[f"{label}: HTTP {status}"] += 1
    return True


def _shed(errors: dict[str, int]) -> int:
    return sum(count for kind, count in errors.items() if kind.endswith("HTTP 503"))


async def client_loop(
    url: str,
    mix: list[tuple[str, str]],
    until: float,
    seed: int,
    results: dict[str, list[float]],
    errors: dict[str, int],
) -> None:
    """One client: requests back to back until ``until``, recording latency and errors."""
    address = httpx.URL(url)
    connection = Connection(address.host, address.port or 80)
    rng = random.Random(seed)
    try:
        while time.perf_counter() < until:
            label, path = rng.choice(mix)
            started = time.perf_counter()
            await fetch(connection, label, path, errors)
            results[label].append(time.perf_counter() - started)
    finally:
        await connection.close()


async def warm(url: str, mix: list[tuple[str, str]]) -> None:
    """One request to each endpoint (first-use imports, caches)."""
    async with httpx.AsyncClient(base_url=url, timeout=30) as http:
        for _, path in mix:
            (await http.get(API + path)).raise_for_status()


async def run_load(url: str, ids: dict[str, int], clients: int, seconds: float) -> dict[str, Any]:
    """Run ``clients`` concurrent clients for ``seconds``; return the figures."""
    results: dict[str, list[float]] = defaultdict(list)
    errors: dict[str, int] = defaultdict(int)
    mix = request_mix(ids)
    await warm(url, mix)
    started = time.perf_counter()
    until = started + seconds
    await asyncio.gather(
        *(client_loop(url, mix, until, seed, results, errors) for seed in range(clients))
    )
    wall = time.perf_counter() - started
    return summarize(results, errors, wall, clients, seconds)


async def run_open_loop(
    url: str, ids: dict[str, int], rate: float, seconds: float, seed: int = 0, after: int = 20
) -> dict[str, Any]:
    """Issue ``rate`` requests per second for ``seconds`` on a schedule fixed in advance;
    return the figures (latency from each request's scheduled arrival)."""
    results: dict[str, list[float]] = defaultdict(list)
    errors: dict[str, int] = defaultdict(int)
    mix = request_mix(ids)
    await warm(url, mix)
    address = httpx.URL(url)
    idle: list[Connection] = []
    opened = 0
    rng = random.Random(seed)
    count = int(rate * seconds)
    start = time.perf_counter() + 0.05

    async def one(scheduled: float, label: str, path: str) -> None:
        nonlocal opened
        reused = bool(idle)
        if reused:
            connection = idle.pop()
        else:
            connection = Connection(address.host, address.port or 80)
            opened += 1
        if await fetch(connection, label, path, errors, retry_closed=reused):
            idle.append(connection)
        results[label].append(time.perf_counter() - scheduled)

    tasks = []
    for index in range(count):
        label, path = rng.choice(mix)
        scheduled = start + index / rate
        delay = scheduled - time.perf_counter()
        if delay > 0:
            await asyncio.sleep(delay)
        tasks.append(asyncio.ensure_future(one(scheduled, label, path)))
    await asyncio.gather(*tasks)
    wall = time.perf_counter() - start
    for connection in idle:
        await connection.close()
    report = summarize(results, errors, wall, opened, seconds)
    report["rate"] = rate
    report["after_burst"] = await after_burst(address, mix, after)
    return report


async def after_burst(address: httpx.URL, mix: list[tuple[str, str]], count: int) -> dict:
    """``count`` requests one after the other once the burst is answered: a backlog left
    behind shows in their latency."""
    connection = Connection(address.host, address.port or 80)
    latencies: list[float] = []
    statuses: dict[int, int] = defaultdict(int)
    try:
        for index in range(count):
            _, path = mix[index % len(mix)]
            started = time.perf_counter()
            statuses[await connection.get(API + path)] += 1
            latencies.append(time.perf_counter() - started)
    finally:
        await connection.close()
    return {"requests": count, "statuses": dict(statuses), **_percentiles(latencies)}


async def _hold_stream(address: httpx.URL, path: str, received: list[int], index: int) -> None:
    """Keep one event stream open, counting its progress events, until cancelled."""
    reader, writer = await asyncio.open_connection(address.host, address.port or 80)
    try:
        writer.write(f"GET {path} HTTP/1.1\r\nHost: {address.host}\r\n\r\n".encode())
        while chunk := await reader.read(65536):
            received[index] += chunk.count(b"event: progress")
    finally:
        writer.close()


async def run_streams(
    url: str, ids: dict[str, int], streams: int, rate: float, seconds: float
) -> dict[str, Any]:
    """Hold ``streams`` progress streams of the busy study open while ``/healthz`` and the
    read mix are requested at ``rate`` per second (half each); return the figures."""
    address = httpx.URL(url)
    mix = request_mix(ids)
    await warm(url, mix)
    received = [0] * streams
    holders = [
        asyncio.ensure_future(
            _hold_stream(address, f"{API}/studies/{ids['busy']}/events", received, index)
        )
        for index in range(streams)
    ]
    await asyncio.sleep(3.0)  # all connected and past their first event
    opened = sum(1 for count in received if count > 0)
    results: dict[str, list[float]] = defaultdict(list)
    errors: dict[str, int] = defaultdict(int)
    rng = random.Random(0)
    start = time.perf_counter() + 0.05

    async def one(scheduled: float, label: str, path: str, probe: bool) -> None:
        connection = Connection(address.host, address.port or 80)
        try:
            if probe:
                status = await connection.get(path)
                if status != 200:
                    errors[f"{label}: HTTP {status}"] += 1
            else:
                await fetch(connection, label, path, errors)
        except (OSError, ValueError, asyncio.IncompleteReadError) as exc:
            errors[f"{label}: {type(exc).__name__}"] += 1
        finally:
            await connection.close()
        results["GET /healthz" if probe else "reads"].append(time.perf_counter() - scheduled)

    tasks = []
    before = sum(received)
    for index in range(int(rate * seconds)):
        scheduled = start + index / rate
        delay = scheduled - time.perf_counter()
        if delay > 0:
            await asyncio.sleep(delay)
        probe = index % 2 == 0
        label, path = ("GET /healthz", "/healthz") if probe else rng.choice(mix)
        tasks.append(asyncio.ensure_future(one(scheduled, label, path, probe)))
    await asyncio.gather(*tasks)
    wall = time.perf_counter() - start
    events = sum(received) - before
    alive = sum(1 for holder in holders if not holder.done())
    for holder in holders:
        holder.cancel()
    await asyncio.gather(*holders, return_exceptions=True)
    report = summarize(results, errors, wall, streams, seconds)
    report.update(
        rate=rate,
        streams=streams,
        streams_opened=opened,
        streams_alive_at_end=alive,
        progress_events_per_second=events / wall,
    )
    return report


def _percentiles(values: list[float]) -> dict[str, float]:
    array = np.asarray(values) * 1000.0
    p50, p95, p99 = np.percentile(array, [50, 95, 99])
    return {"p50_ms": p50, "p95_ms": p95, "p99_ms": p99, "max_ms": float(array.max())}


def summarize(
    results: dict[str, list[float]],
    errors: dict[str, int],
    wall: float,
    clients: int,
    seconds: float,
) -> dict[str, Any]:
    """Latency percentiles overall and per endpoint, counts and error tallies."""
    every = [v for values in results.values() for v in values]
    return {
        "clients": clients,
        "seconds": seconds,
        "wall_seconds": wall,
        "requests": len(every),
        "requests_per_second": len(every) / wall,
        "errors": sum(errors.values()) - _shed(errors),
        "shed_503": _shed(errors),
        "answered_within_1s": sum(1 for v in every if v < 1.0) / max(1, len(every)),
        "error_kinds": dict(errors),
        "overall": _percentiles(every),
        "by_endpoint": {
            label: {"requests": len(values), **_percentiles(values)}
            for label, values in sorted(results.items())
        },
    }


def print_report(report: dict[str, Any]) -> None:
    """The figures as a small table."""
    overall = report["overall"]
    wall = report["wall_seconds"]
    workers = "2 idle workers" if report["idle_workers"] else "2 busy workers"
    if report.get("worker_nice") is not None:
        workers += f" at --worker-nice {report['worker_nice']}"
    if report["mode"] == "open":
        load = f"open loop, {report['rate']:g} requests/s ({report['clients']} connections)"
    elif report["mode"] == "streams":
        load = (
            f"{report['streams']} open progress streams of a {report['busy_runs']}-run study "
            f"({report['streams_opened']} received events, {report['streams_alive_at_end']} "
            f"still open at the end; {report['progress_events_per_second']:.0f} progress "
            f"events/s in all), /healthz and reads at {report['rate']:g} requests/s"
        )
    else:
        load = f"closed loop, {report['clients']} clients, no think time"
    print(
        f"{load}, for {report['seconds']:g} s (wall {wall:.1f} s) against drivetune serve on "
        f"127.0.0.1: {report['api_processes']} API process(es), {workers}"
    )
    print(
        f"load average before {report['load_before']}, after {report['load_after']} "
        f"({os.cpu_count()} cores)"
    )
    print(
        f"requests {report['requests']}  ({report['requests_per_second']:.0f}/s)  errors "
        f"{report['errors']}  503 (shed) {report['shed_503']}  answered within 1 s "
        f"{100 * report['answered_within_1s']:.2f} %  API CPU per request "
        f"{report['api_cpu_ms_per_request']:.2f} ms"
    )
    print(
        f"latency  p50 {overall['p50_ms']:.1f} ms  p95 {overall['p95_ms']:.1f} ms  "
        f"p99 {overall['p99_ms']:.1f} ms  max {overall['max_ms']:.1f} ms"
    )
    width = max(len(label) for label in report["by_endpoint"])
    print(f"\n{'endpoint':<{width}}  requests   p50 ms   p95 ms   p99 ms")
    for label, figures in report["by_endpoint"].items():
        print(
            f"{label:<{width}}  {figures['requests']:>8}  {figures['p50_ms']:>7.1f}  "
            f"{figures['p95_ms']:>7.1f}  {figures['p99_ms']:>7.1f}"
        )
    for kind, count in report["error_kinds"].items():
        print(f"error: {kind} x{count}")
    after = report.get("after_burst")
    if after:
        print(
            f"after the burst: {after['requests']} sequential requests, statuses "
            f"{after['statuses']}, p50 {after['p50_ms']:.1f} ms, max {after['max_ms']:.1f} ms"
        )


def api_processes(serve_pid: int, count: int) -> list[psutil.Process]:
    """The processes that answer HTTP: ``serve`` itself, or its uvicorn children (those that
    hold the listening socket; the workers do not)."""
    root = psutil.Process(serve_pid)
    if count == 1:
        return [root]
    return [
        child
        for child in root.children()
        if any(c.status == psutil.CONN_LISTEN for c in child.net_connections(kind="tcp"))
    ]


def _cpu_seconds(processes: list[psutil.Process]) -> float:
    return sum(p.cpu_times().user + p.cpu_times().system for p in processes)


def _start_py_spy(output: Path, api: list[psutil.Process]) -> subprocess.Popen[bytes]:
    """Sample the API process (200 Hz, collapsed stacks) until :func:`_stop_py_spy`.

    Only the thread holding the interpreter lock is sampled (``--gil``): in a server whose
    threads wait for the lock, py-spy would otherwise count the waiting threads as busy in
    whatever released it (a SQLite call), several times over.
    """
    if len(api) != 1:
        raise SystemExit("--py-spy profiles one API process: use --api-processes 1")
    py_spy = Path(sys.executable).with_name("py-spy")
    command = [str(py_spy if py_spy.exists() else "py-spy"), "record", "--format", "raw", "--gil"]
    command += ["--rate", "200", "--pid", str(api[0].pid), "--output", str(output)]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    time.sleep(1.0)  # attached before the load starts
    return process


def _stop_py_spy(process: subprocess.Popen[bytes]) -> None:
    process.send_signal(signal.SIGINT)  # py-spy writes its output on SIGINT
    _, err = process.communicate(timeout=60)
    log.info("py-spy: %s", err.decode(errors="replace").strip().splitlines()[-1:])


def _start_perf(output: Path, api: list[psutil.Process]) -> subprocess.Popen[bytes]:
    """Record the API process's native stacks (cpu-clock, 499 Hz) until :func:`_stop_perf`."""
    if len(api) != 1:
        raise SystemExit("--perf records one API process: use --api-processes 1")
    command = ["perf", "record", "-e", "cpu-clock", "-F", "499", "-g"]
    command += ["-p", str(api[0].pid), "-o", str(output)]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(1.0)
    return process


def _stop_perf(process: subprocess.Popen[bytes], output: Path) -> None:
    process.send_signal(signal.SIGINT)
    process.wait(timeout=60)
    report = ["perf", "report", "-i", str(output), "--stdio", "--no-children", "-g", "none"]
    with open(f"{output}.txt", "w") as text:
        subprocess.run([*report, "--sort", "dso,sym"], stdout=text, stderr=subprocess.DEVNULL)
    log.info("perf: %s and its symbols in %s.txt", output, output)


def _load_average() -> str:
    return " ".join(f"{value:.1f}" for value in os.getloadavg())


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; return 0 (figures are reported, not judged)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mode", choices=("closed", "open", "streams"), default="closed")
    parser.add_argument("--streams", type=int, default=500, help="streams mode: open streams")
    parser.add_argument(
        "--busy-runs", type=int, default=None, help="runs of the busy study (4; streams: 40)"
    )
    parser.add_argument("--clients", type=int, default=50, help="closed loop: clients")
    parser.add_argument("--rate", type=float, default=200.0, help="open loop: requests/s")
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument(
        "--idle-workers", action="store_true", help="let the workers finish (no busy study)"
    )
    parser.add_argument(
        "--api-processes", type=int, default=1, help="serve --api-processes (default 1)"
    )
    parser.add_argument(
        "--worker-nice",
        type=int,
        default=None,
        help="serve --worker-nice: niceness added to the workers (serve's default: 10)",
    )
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.add_argument(
        "--py-spy",
        type=Path,
        metavar="FILE",
        help="profile the API process during the load with py-spy (collapsed stacks to FILE; "
        "summarise with bench/profile_summary.py); one API process only",
    )
    parser.add_argument(
        "--perf",
        type=Path,
        metavar="FILE",
        help="record the API process's native stacks with perf during the load (perf.data to "
        "FILE, its symbol report to FILE.txt; summarise with bench/profile_summary.py --perf)",
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    logging.getLogger("httpx").setLevel(logging.WARNING)
    with tempfile.TemporaryDirectory(prefix="drivetune-load-") as tmp:
        server = ServeProcess(
            Path(tmp),
            workers=2,
            args=["--api-processes", str(args.api_processes)]
            + ([] if args.worker_nice is None else ["--worker-nice", str(args.worker_nice)]),
            env={
                "DRIVETUNE_API_TOKEN": "",
                # one client holds every stream here; a browser holds a few
                "DRIVETUNE_SSE_MAX_STREAMS_PER_CLIENT": str(max(64, args.streams)),
                "DRIVETUNE_SSE_MAX_STREAMS": str(max(1000, args.streams)),
            },
        )
        url = server.start()
        log.info("server at %s; preparing studies", url)
        busy_runs = args.busy_runs or (40 if args.mode == "streams" else 4)
        try:
            ids = prepare(url, idle_workers=args.idle_workers, busy_runs=busy_runs)
            log.info("workers prepared (study %d); the load starts", ids["busy"])
            api = api_processes(server.pid, args.api_processes)
            load_before = _load_average()
            profiler = _start_py_spy(args.py_spy, api) if args.py_spy else None
            recorder = _start_perf(args.perf, api) if args.perf else None
            cpu_before = _cpu_seconds(api)
            if args.mode == "open":
                report = asyncio.run(run_open_loop(url, ids, args.rate, args.seconds))
            elif args.mode == "streams":
                report = asyncio.run(run_streams(url, ids, args.streams, args.rate, args.seconds))
            else:
                report = asyncio.run(run_load(url, ids, args.clients, args.seconds))
            cpu = _cpu_seconds(api) - cpu_before
            if profiler is not None:
                _stop_py_spy(profiler)
            if recorder is not None:
                _stop_perf(recorder, args.perf)
            report.update(
                mode=args.mode,
                busy_runs=busy_runs,
                idle_workers=args.idle_workers,
                api_processes=args.api_processes,
                worker_nice=args.worker_nice,
                load_before=load_before,
                load_after=_load_average(),
                api_cpu_ms_per_request=1000.0 * cpu / max(1, report["requests"]),
            )
        finally:
            code = server.stop()
            log.info("server stopped (exit code %d)", code)
    if args.json:
        json.dump(report, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print_report(report)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench.provenance import measured

    raise SystemExit(measured(main))
