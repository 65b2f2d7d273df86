"""Objective evaluations per second: the compiled engine against this machine's limit and two
baselines, at every batch size, on one thread and on all cores.

Default problem: Structure 1, two inertias × 2 s at 2 kHz = 8,000 controller steps (lane-samples)
per evaluation. Sections of the output:

1. the machine: CPU, its vector width (host features) and nominal pipes, a measured clock and
   measured per-instruction costs, and the kernel's limit: FMA, add, load and store counts per
   vector of lanes and sample, counted in the compiled loops, against the pipes and ports;
2. what LLVM emits for the kernel (zmm = 512-bit, ymm = 256-bit packed FMAs; on AVX-512 hosts
   the engine asks for 512-bit vectors, and the A/B against LLVM's default 256-bit preference
   runs two child processes in turn on the same candidates, ``NUMBA_CPU_FEATURES`` = the plain
   host features in the second; the paired ratio's median and quartiles are printed);
3. block sizes at a large batch (how ``DEFAULT_BLOCK`` was chosen);
4. kernel only (``run_batch``) and with the linear growth test (``Problem.evaluate``) at batch
   1, 32, 256, 4,096 and 100,000, threads 1 and all: wall-clock rate and rate per CPU-second
   (the machine is shared: CPU time is what the work costs, wall time what a user waits);
5. baselines: a plain numpy loop over the same ZOH matrices (``bench/numpy_loop.py``, the fair
   "written by hand" one) and ``solve_ivp`` between samples (``testsupport/reference.py``);
6. ``drivetune objective --candidates FILE.csv --json`` end to end with 100,000 candidates,
   ``--threads 1`` and all cores, the start-up and the parts of the work, and Amdahl's bound.

Rates are medians of ``--repeats``; ratios are taken within this one run. The load average is
printed before and after.

    .venv/bin/python bench/engine.py [--repeats 5] [--quick] [--json] [--loops]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
# bench/ must not be on the path: bench/queue.py would shadow the standard library's queue
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != BENCH]
sys.path.insert(0, str(ROOT))


def _bench_module(name: str):
    spec = importlib.util.spec_from_file_location(f"bench_{name}", BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


import numpy as np  # noqa: E402
from numba import config as numba_config  # noqa: E402
from numba import njit  # noqa: E402

from drivetune.cli.candidates import CHUNK_ROWS  # noqa: E402
from drivetune.engine import Problem  # noqa: E402
from drivetune.engine.blocks import DEFAULT_BLOCK  # noqa: E402
from drivetune.engine.simulation import gain_matrix, run_batch  # noqa: E402
from drivetune.host import cpu_info, microarchitecture, zen5_full_width  # noqa: E402
from drivetune.jobs.threads import available_cores  # noqa: E402
from testsupport.reference import reference_objective  # noqa: E402

numpy_objective = _bench_module("numpy_loop").numpy_objective
import bench.provenance as provenance  # noqa: E402

BATCHES = (1, 32, 256, 4096, 100_000)


class Stage(NamedTuple):
    """One vectorised loop of the Structure 1 kernel, found in the loops compiled on this host.

    A stage is recognised by its arithmetic per vector of lanes — FMA/multiply and add counts,
    which register allocation does not change (the loads do: constants that do not fit the
    register file become memory operands, 16 registers at AVX2, 32 at AVX-512) — and its
    instruction counts, loads and stores included, are then read from the loop compiled here
    (:func:`compiled_stages`). ``per`` is how often the loop runs per sample; ``share`` the
    part of the loop one candidate-inertia lane costs (the eq. (23) loop runs over candidates
    and serves both inertias: 0.5).
    """

    name: str
    per: str
    fma: int  # FMA and multiply per vector of lanes: the FMA pipes
    add: int  # add, subtract, min, max: the FP add pipes
    logic: int  # and (|x|), compare, blend: any FP pipe (a tie-break only)
    share: float = 1.0


STAGES = (
    Stage("controller (eqs. 2-3)", "every sample", 5, 6, 0),
    Stage("peak |w1| + |w2|", "every 8th sample", 0, 2, 4),
    Stage("tail max |me|", "last 5% of samples", 0, 1, 3),
    Stage("eq. (23) terms", "every sample", 0, 12, 6, share=0.5),
    Stage("observer (eq. 17)", "every sample", 24, 0, 0),
    Stage("plant (eq. 1)", "every sample", 12, 3, 0),
)
COUNT_KEYS = ("fma", "add", "logic", "loads", "stores")


def compiled_stages(
    loops: list[tuple[str, dict[str, int]]], doubles: int
) -> list[tuple[Stage, str, dict[str, float]]]:
    """Each stage with the compiled loop that computes it and that loop's counts per vector.

    Only full-width loops count (their step a multiple of ``doubles`` lanes; the narrower ones
    are remainders). A stage's loop is the one with its FMA and add counts per vector, the
    nearest logic count breaking ties; a stage with no such loop raises (the kernel changed:
    update ``STAGES``).
    """
    candidates = []
    for label, counts in loops:
        step = counts.get("step", 0)
        if step == 0 or step % doubles:
            continue
        vectors = step // doubles
        candidates.append((label, {key: counts.get(key, 0) / vectors for key in COUNT_KEYS}))
    found = []
    for stage in STAGES:
        matches = [
            (abs(per_vector["logic"] - stage.logic), label, per_vector)
            for label, per_vector in candidates
            if per_vector["fma"] == stage.fma and per_vector["add"] == stage.add
        ]
        if not matches:
            raise LookupError(f"no compiled loop has the arithmetic of {stage.name!r}")
        _, label, per_vector = min(matches, key=lambda match: match[0])
        found.append(
            (stage, label, {key: stage.share * value for key, value in per_vector.items()})
        )
    return found


_STAGE_WEIGHT = {"every sample": 1.0, "every 8th sample": 1 / 8, "last 5% of samples": 0.05}


def load_average() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def cpu_name() -> str:
    return cpu_info().get("model name", "unknown")


def host_features() -> set[str]:
    import llvmlite.binding as llvm

    return {f[1:] for f in llvm.get_host_cpu_features().flatten().split(",") if f[:1] == "+"}


class Core(NamedTuple):
    """A core's nominal vector instructions per cycle at the compiled vector width (vendor
    optimisation guides)."""

    name: str
    doubles: int  # vector width the kernel is compiled for, in doubles
    fma_pipes: float  # FMA and multiply instructions per cycle
    add_pipes: float  # FP add/min/max (0: on the FMA pipes)
    fp_pipes: float  # every FP vector pipe (logic, compare and blend run on any)
    loads: float  # vector loads per cycle
    stores: float  # vector stores per cycle

    def describe(self) -> str:
        bits = 64 * self.doubles
        adds = f"{self.add_pipes:g} FP adds" if self.add_pipes else "FP adds on the FMA pipes"
        return (
            f"{bits}-bit instructions per cycle: {self.fma_pipes:g} FMA/multiply, {adds}, "
            f"{self.loads:g} loads, {self.stores:g} stores"
        )


def core_resources(info: dict[str, str], features: set[str], code_bits: int) -> Core:
    """The nominal resources of this host's core for vector code ``code_bits`` wide.

    The core is named from its vendor, family and model (``drivetune.host``'s table), not
    guessed from feature flags. Zen 3 and Zen 4 have two 256-bit FMA pipes, two 256-bit FP add
    pipes, two 256-bit loads and one 256-bit store per cycle; Zen 4 runs a 512-bit instruction
    as two halves, so at 512 bits each resource retires half as many instructions. Zen 5 with
    the 512-bit datapath (the server and desktop parts, ``drivetune.host.ZEN5_FP512``) has two FMA
    and two FP add pipes 512 bits wide, and its data cache serves two 512-bit loads and one
    512-bit store per cycle, or four loads and two stores of up to 256 bits (AMD's Zen 5
    software optimisation guide, pub. 58455). Other cores are assumed to be like Zen 4 (and
    say so).
    """
    vendor, family = info.get("vendor_id", ""), int(info.get("cpu family", "0") or 0)
    model = int(info.get("model", "0") or 0)
    arch = microarchitecture(vendor, family, model)
    doubles = code_bits // 64
    amd = vendor == "AuthenticAMD"
    if amd and family == 26 and zen5_full_width(model):
        wide = code_bits > 256
        return Core(arch, doubles, 2, 2, 4, 2 if wide else 4, 1 if wide else 2)
    halves = 2 if code_bits > 256 else 1
    known = amd and ("Zen 3" in arch or "Zen 4" in arch)
    name = arch if known else f"{arch}: resources assumed"
    return Core(name, doubles, 2 / halves, 2 / halves, 4 / halves, 2 / halves, 1 / halves)


@njit(fastmath={"contract"})
def _dependent_fma_chain(count, a, b, c):  # pragma: no cover - timed only
    for _ in range(count):
        a = a * b + c
    return a


def measured_clock_ghz() -> float:
    """Clock from a chain of dependent FMAs (4 cycles each on Skylake-SP and later cores and on
    Zen 3 and later)."""
    _dependent_fma_chain(10, 1.0, 0.999, 1e-3)
    count = 20_000_000
    best = float("inf")
    for _ in range(5):
        start = time.thread_time()
        _dependent_fma_chain(count, 1.0, 0.999, 1e-3)
        best = min(best, time.thread_time() - start)
    return 4.0 * count / best / 1e9


@njit(fastmath={"contract"})
def _fma_throughput(A, reps, c0, c1):  # pragma: no cover - timed only
    for _ in range(reps):  # 8 independent FMA chains per element, 1 load and 1 store
        for i in range(A.size):
            x = A[i]
            a = x * c0 + c1
            b = x * c1 + c0
            c = x * c0 + c0
            d = x * c1 + c1
            for _ in range(6):
                a = a * c0 + c1
                b = b * c1 + c0
                c = c * c0 + c1
                d = d * c1 + c0
            A[i] = (a + b) + (c + d)


@njit
def _load_throughput(A, B, C, D, E, F, out, reps):  # pragma: no cover - timed only
    for _ in range(reps):  # 6 loads, 1 store, 5 adds per element
        for i in range(out.size):
            out[i] = ((A[i] + B[i]) + (C[i] + D[i])) + (E[i] + F[i])


@njit
def _store_throughput(A, B, C, D, reps):  # pragma: no cover - timed only
    for r in range(reps):  # 4 stores per element, nothing read
        v = r * 1.0
        for i in range(A.size):
            A[i] = v
            B[i] = v
            C[i] = v
            D[i] = v


def _aligned(n: int, offset: int) -> np.ndarray:
    raw = np.zeros(n + 16)
    start = (-raw.ctypes.data % 64) // 8 + offset // 8
    return raw[start : start + n]


def measured_vector_costs(clock_ghz: float, doubles: int) -> dict[str, float]:
    """Cycles per vector instruction in L1-resident loops on this core (best of 5)."""
    n, reps = 512, 20_000
    vectors = n // doubles * reps

    def best(f, *args) -> float:
        f(*args)
        times = []
        for _ in range(5):
            start = time.thread_time()
            f(*args)
            times.append(time.thread_time() - start)
        return min(times) * clock_ghz * 1e9 / vectors

    streams = [_aligned(n, 0) + 1.0 for _ in range(7)]
    split = [_aligned(n, 16) for _ in range(4)]
    return {
        "fma": best(_fma_throughput, streams[0] * 0 + 0.5, reps, 0.999, 1e-3) / 28,
        "load": best(_load_throughput, *streams, reps) / 6,
        "store": best(_store_throughput, *streams[:4], reps) / 4,
        "store_split": best(_store_throughput, *split, reps) / 4,
    }


def kernel_limit(
    clock_ghz: float, core: Core, steps: int, stages: list[tuple[Stage, str, dict[str, float]]]
) -> dict:
    """The Structure 1 kernel's bound on ``core``: cycles per vector-sample on each resource,
    from the counts of the loops compiled here (:func:`compiled_stages`)."""
    totals = {key: 0.0 for key in COUNT_KEYS}
    for stage, _label, counts in stages:
        for key in totals:
            totals[key] += _STAGE_WEIGHT[stage.per] * counts[key]
    fp = totals["fma"] + totals["add"] + totals["logic"]
    cycles = {
        "FMA pipes": (totals["fma"] + (0 if core.add_pipes else totals["add"])) / core.fma_pipes,
        "FP add pipes": totals["add"] / core.add_pipes if core.add_pipes else 0.0,
        "all FP pipes": fp / core.fp_pipes,
        "load ports": totals["loads"] / core.loads,
        "store port": totals["stores"] / core.stores,
    }
    binding = max(cycles, key=cycles.__getitem__)
    vector_samples = 2 * steps / core.doubles
    per_eval = vector_samples * cycles[binding]
    return {
        "totals": totals,
        "cycles": cycles,
        "binding": binding,
        "vector_samples": vector_samples,
        "cycles_per_eval": per_eval,
        "limit": clock_ghz * 1e9 / per_eval,
        "fma_limit": clock_ghz * 1e9 / (vector_samples * cycles["FMA pipes"]),
    }


def vectorised_loops() -> list[tuple[str, dict[str, int]]]:
    """Each single-block vector loop of a fresh compile: its vector instruction counts."""
    found = []
    for asm in provenance.kernel_assembly():
        lines = asm.splitlines()
        labels = {
            line.rstrip(":"): i for i, line in enumerate(lines) if re.match(r"^\.LBB\S+:$", line)
        }
        for end, line in enumerate(lines):
            jump = re.match(r"\s+j\w+\s+(\.LBB\S+)$", line)
            if not jump or labels.get(jump.group(1), end) >= end:
                continue
            body = [b.strip() for b in lines[labels[jump.group(1)] + 1 : end + 1]]
            body = [b for b in body if b and not b.startswith(".")]
            if any(re.match(r"j\w+\s", b) for b in body[:-1]):
                continue
            if sum("mm" in b for b in body) < 4 or not any(re.search(r"[yz]mm", b) for b in body):
                continue
            counts: Counter[str] = Counter()
            for b in body:
                op = b.split()[0]
                step = re.match(r"addq\s+\$(\d+), %r", b)
                if step:
                    counts["step"] = int(step.group(1))
                if not op.startswith("v"):
                    continue
                if re.match(r"v(mov|maskmov)\w*\s+%[xyz]mm\d+, .*\(", b):
                    counts["stores"] += 1
                    continue
                if "(" in b:
                    counts["loads"] += 1
                if re.match(r"vfn?m(add|sub)|vmul", op):
                    counts["fma"] += 1
                elif re.match(r"v(add|sub|max|min)[ps]d", op):
                    counts["add"] += 1
                elif re.match(r"v(and|or|xor|cmp|blend)", op):
                    counts["logic"] += 1
            found.append((jump.group(1), dict(counts)))
    return found


def rates(evaluate, batch: int, repeats: int, rng: np.random.Generator, problem: Problem) -> dict:
    """Median wall and CPU rates of ``evaluate(X)`` at ``batch`` candidates."""
    lo, hi = problem.bounds_array.T
    X = rng.uniform(lo, hi, size=(batch, lo.size))
    evaluate(X)  # compile / warm up
    calls = max(1, 4096 // batch)
    wall, cpu = [], []
    for _ in range(repeats):
        w, c = time.perf_counter(), time.process_time()
        for _ in range(calls):
            evaluate(X)
        wall.append(batch * calls / (time.perf_counter() - w))
        cpu.append(batch * calls / (time.process_time() - c))
    return {"wall": statistics.median(wall), "cpu": statistics.median(cpu)}


def kernel_only(problem: Problem, threads: int, block: int | None = None):
    def run(X: np.ndarray) -> None:
        run_batch(
            problem.structure,
            gain_matrix(problem.structure, X),
            **problem.loop_arguments,
            threads=threads,
            block=block,
        )

    return run


def with_growth_test(problem: Problem, threads: int, block: int | None = None):
    return lambda X: problem.evaluate(X, threads=threads, block=block)


def width_rates(batch: int, rounds: int) -> list[tuple[float, float]] | None:
    """Kernel-only CPU rates of the engine's 512-bit preference and LLVM's default, paired.

    Each round runs two children, in turn, on the same candidates (seed 0): one as the engine
    sets numba's target (512-bit vectors preferred on AVX-512 hosts) and one whose
    ``NUMBA_CPU_FEATURES`` is the plain host feature list, so ``drivetune.engine.kernels``
    leaves the target alone (LLVM's default, 256 bits on AMD's and Intel's AVX-512 targets);
    each variant has its own numba cache, compiled once. Returns ``(engine, llvm_default)``
    CPU rates per round, or None if a child fails.
    """
    import llvmlite.binding as llvm

    code = (
        "import importlib.util, json, sys\n"
        f"spec = importlib.util.spec_from_file_location('bench_engine', {__file__!r})\n"
        "engine = importlib.util.module_from_spec(spec); spec.loader.exec_module(engine)\n"
        "import numpy as np\n"
        "p = engine.Problem(structure=1)\n"
        f"r = engine.rates(engine.kernel_only(p, 1), {batch}, 3, np.random.default_rng(0), p)\n"
        "print(json.dumps(r))\n"
    )
    features = llvm.get_host_cpu_features().flatten()
    pairs = []
    with tempfile.TemporaryDirectory() as engine_cache, tempfile.TemporaryDirectory() as plain:
        variants = (
            {"NUMBA_CACHE_DIR": engine_cache},
            {"NUMBA_CPU_FEATURES": features, "NUMBA_CACHE_DIR": plain},
        )
        base = {k: v for k, v in os.environ.items() if k != "NUMBA_CPU_FEATURES"}
        for _ in range(rounds):
            pair = []
            for variant in variants:
                result = subprocess.run(
                    [sys.executable, "-c", code],
                    env={**base, **variant},
                    capture_output=True,
                    text=True,
                    check=False,
                )
                if result.returncode != 0:
                    return None
                pair.append(json.loads(result.stdout.strip().splitlines()[-1])["cpu"])
            pairs.append((pair[0], pair[1]))
    return pairs


def _child_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def cli_end_to_end(threads_all: int, rng: np.random.Generator, repeats: int) -> dict:
    """``python -m drivetune objective --candidates`` (100,000 rows) per setting: the best wall
    time of ``repeats`` runs and that run's CPU time, the start-up alone (a ``--gains`` run), and
    the parts of the work measured in this process (read, score on one thread, write)."""
    problem = Problem(structure=1)
    lo, hi = problem.bounds_array.T
    X = rng.uniform(lo, hi, size=(100_000, lo.size))
    result: dict = {"candidates": len(X)}
    command = [sys.executable, "-m", "drivetune", "objective", "--structure", "1", "--json"]
    with tempfile.TemporaryDirectory() as folder:
        csv_path = Path(folder) / "candidates.csv"
        np.savetxt(csv_path, X, delimiter=",", header="kp,ki,k1,k4", comments="", fmt="%.17g")
        settings = {
            "start_up": ["--gains", "kp=30,ki=155.1082,k1=0.1748,k4=0.00057"],
            "threads_1": ["--candidates", str(csv_path), "--threads", "1"],
            "threads_all": ["--candidates", str(csv_path), "--threads", str(threads_all)],
        }
        outputs = {}
        for _ in range(repeats):  # interleaved, so a burst of other work hits every setting
            for label, extra in settings.items():
                out_path = Path(folder) / f"{label}.json"
                with out_path.open("w") as out:
                    begin, cpu = time.perf_counter(), _child_cpu()
                    subprocess.run([*command, *extra], stdout=out, check=True)
                    wall, cpu = time.perf_counter() - begin, _child_cpu() - cpu
                if wall < result.get(label, float("inf")):
                    result[label], result[f"{label}_cpu"] = wall, cpu
                outputs[label] = out_path.read_bytes()
        result["identical_output"] = outputs["threads_1"] == outputs["threads_all"]
        result["parts_cpu"] = _cli_parts(problem, str(csv_path))
    n = result["candidates"]
    for label in ("threads_1", "threads_all"):
        result[f"{label}_evals_per_s"] = n / result[label]
        result[f"{label}_evals_per_s_after_start_up"] = n / (result[label] - result["start_up"])
    result["speedup"] = result["threads_1"] / result["threads_all"]
    result["speedup_after_start_up"] = (result["threads_1"] - result["start_up"]) / (
        result["threads_all"] - result["start_up"]
    )
    # Amdahl: the start-up is serial; the rest (read, score, write) can at best spread over
    # every core (the first chunk's read and the last chunk's write cannot overlap anything).
    serial, work = result["start_up"], result["threads_1"] - result["start_up"]
    result["amdahl_end_to_end"] = result["threads_1"] / (serial + work / threads_all)
    # T1 / (S + W / c) = 1.8 with T1 = S + W  =>  S = W (1 - 1.8 / c) / 0.8
    result["start_up_for_1_8"] = max(0.0, work * (1 - 1.8 / threads_all) / 0.8)
    return result


def _cli_parts(problem: Problem, path: str) -> dict[str, float]:
    """CPU seconds of the CLI's three parts, in this process: read the file, score it on one
    thread, write the JSON (to /dev/null)."""
    from drivetune.cli import candidates
    from drivetune.cli.output import ScoresJsonWriter

    start = time.process_time()
    X = candidates.read_candidates(path, 1)
    read = time.process_time() - start
    problem.evaluate(X[:256])  # warm
    start = time.process_time()
    scores = [problem.evaluate(chunk) for chunk in candidates._chunks_of(X)]
    score = time.process_time() - start
    stdout = sys.stdout
    with open(os.devnull, "w") as sink:
        sys.stdout = sink
        try:
            start = time.process_time()
            writer = ScoresJsonWriter()
            for batch in scores:
                writer.write(batch.J, batch.stable)
            writer.close()
            write = time.process_time() - start
        finally:
            sys.stdout = stdout
    return {"read": read, "score": score, "write": write}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--reference-evals", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="skip the 256-bit child and the CLI")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument(
        "--loops", action="store_true", help="print each vectorised loop's instruction counts"
    )
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    cores = available_cores()
    report: dict = {"load_average_before": load_average(), "cpu": cpu_name(), "cores": cores}
    log = (lambda *a: None) if args.json else print

    # 1. the machine and the limit
    info, features = cpu_info(), host_features()
    registers = provenance.packed_fma_registers(provenance.kernel_assembly())
    code_bits = 512 if registers["zmm"] else 256 if registers["ymm"] else 128
    core = core_resources(info, features, code_bits)
    doubles = core.doubles
    clock = measured_clock_ghz()
    costs = measured_vector_costs(clock, doubles)
    steps = Problem(structure=1).scenario.steps
    loops = vectorised_loops()
    stages = compiled_stages(loops, doubles)
    limit = kernel_limit(clock, core, steps, stages)
    report["machine"] = {
        "core": core._asdict(),
        "family_model": f"{info.get('cpu family')}/{info.get('model')}",
        "vector_doubles": doubles,
        "avx512": "avx512f" in features,
        "clock_ghz": clock,
        "measured_cycles_per_vector_op": costs,
        "kernel": limit,
    }
    for line in provenance.machine_lines():
        log(line[0].upper() + line[1:])
    log(f"  {provenance.load_line('at the start', os.getloadavg())}")
    log(f"  clock ≈ {clock:.2f} GHz (dependent FMA chain, 4-cycle latency)")
    log(f"  per core (nominal, {core.name}), {core.describe()}")
    log(
        f"  measured during this run, cycles per {64 * doubles}-bit instruction in L1-resident "
        f"loops (nominal {1 / core.fma_pipes:.2f}, {1 / core.loads:.2f}, {1 / core.stores:.2f}): "
        f"FMA {costs['fma']:.2f}, load {costs['load']:.2f}, store {costs['store']:.2f} "
        f"({costs['store_split']:.2f} when it splits a cache line; the kernel's arrays are "
        "aligned)"
    )
    totals = limit["totals"]
    log(
        f"  Structure 1 kernel per {64 * doubles}-bit vector of lanes, counted in the loops "
        "compiled here (a fresh compile; each stage's loop found by its FMA and add counts): "
        f"FMA/multiply {totals['fma']:.1f}, add/sub/min/max "
        f"{totals['add']:.1f}, and/compare/blend {totals['logic']:.1f}, loads "
        f"{totals['loads']:.1f}, stores {totals['stores']:.1f}"
    )
    for stage, label, counts in stages:
        log(
            f"    {stage.name:<22} {stage.per:<19} FMA {counts['fma']:>4g}  add "
            f"{counts['add']:>3g}  logic {counts['logic']:>3g}  loads {counts['loads']:>5g}  "
            f"stores {counts['stores']:>4g}  ({label})"
        )
    log(
        "  cycles per vector-sample: "
        + ", ".join(f"{name} {value:.1f}" for name, value in limit["cycles"].items())
        + f" -> the {limit['binding']} bind"
        + (
            " (the store port does not: the fissioned loops keep their states in L1)"
            if limit["binding"] != "stores"
            else " (the fissioned loops' states stay in L1, so the store port is the limit)"
        )
    )
    log(
        f"  estimated limit, one core: {limit['vector_samples']:,.0f} vector-samples × "
        f"{limit['cycles'][limit['binding']]:.1f} cycles = {limit['cycles_per_eval']:,.0f} "
        f"cycles per evaluation -> {limit['limit']:,.0f} evaluations/s "
        f"(FMA pipes alone: {limit['fma_limit']:,.0f}/s)"
    )
    if args.loops:
        log("  vectorised loops of a fresh compile (per iteration; step = lanes advanced):")
        for label, counts in loops:
            log(f"    {label:<11} {counts}")

    # 2. vector width
    report["kernel_packed_fma"] = registers
    report["numba_cpu_features_set"] = numba_config.CPU_FEATURES is not None
    target = (
        "with -prefer-256-bit, i.e. 512-bit preferred"
        if report["numba_cpu_features_set"]
        else "LLVM default"
    )
    log(
        f"\nThe kernel as compiled here (numba target features {target}): "
        f"{provenance.vector_width(registers)}; packed FMAs zmm {registers['zmm']}, "
        f"ymm {registers['ymm']}, xmm {registers['xmm']}"
    )
    problem = Problem(structure=1)
    if "avx512f" not in features:
        log(
            "  no AVX-512 on this CPU: 256-bit vectors are the widest, and "
            "target.prefer_512_bit_vectors() leaves numba's target alone"
        )
    elif not args.quick:
        pairs = width_rates(256, max(args.repeats, 3))
        if pairs is not None:
            engine_width = statistics.median(p[0] for p in pairs)
            llvm_default = statistics.median(p[1] for p in pairs)
            ratios = sorted(p[0] / p[1] for p in pairs)
            q1, q3 = (float(q) for q in np.percentile(ratios, [25, 75]))
            report["vector_width_experiment"] = {
                "engine": engine_width,
                "llvm_default": llvm_default,
                "ratios": ratios,
            }
            log(
                f"  kernel only, batch 256, per CPU-second, {len(pairs)} rounds of two child "
                f"processes in turn on the same candidates: 512-bit preferred (the engine's "
                f"choice) {engine_width:,.0f}, LLVM's default (256-bit) {llvm_default:,.0f}; "
                f"paired ratio median {statistics.median(ratios):.2f}x "
                f"(quartiles {q1:.2f}-{q3:.2f})"
            )

    # 3. block sizes
    log(
        f"\nBlock sizes at batch 16,384, one thread, with the growth test (per CPU-second; "
        f"default {DEFAULT_BLOCK}):"
    )
    report["blocks"] = {}
    for block in (32, 64, 128, 256, 512, 1024, 16384):
        r = rates(
            with_growth_test(problem, 1, block), 16384, max(1, args.repeats // 2), rng, problem
        )
        report["blocks"][block] = r
        log(f"  block {block:>6}: {r['cpu']:>9,.0f}")

    # 4. the table
    report["table"] = []
    log(f"\nEvaluations/s, Structure 1 (wall clock | per CPU-second), median of {args.repeats}:")
    log(f"  {'batch':>7}  {'threads':>7}  {'kernel only':>21}  {'with growth test':>21}")
    for batch in BATCHES:
        repeats = args.repeats if batch < 100_000 else max(1, min(3, args.repeats))
        for threads in sorted({1, cores}):
            k = rates(kernel_only(problem, threads), batch, repeats, rng, problem)
            g = rates(with_growth_test(problem, threads), batch, repeats, rng, problem)
            row = {"batch": batch, "threads": threads, "kernel": k, "with_growth_test": g}
            report["table"].append(row)
            log(
                f"  {batch:>7}  {threads:>7}  {k['wall']:>9,.0f} | {k['cpu']:>9,.0f}"
                f"  {g['wall']:>9,.0f} | {g['cpu']:>9,.0f}"
            )

    def table_rate(batch: int, threads: int, mode: str, clock_kind: str) -> float:
        for row in report["table"]:
            if row["batch"] == batch and row["threads"] == threads:
                return row[mode][clock_kind]
        raise KeyError(batch)

    one_core = max(table_rate(b, 1, "with_growth_test", "cpu") for b in (256, 4096, 100_000))
    log(
        f"  best one-thread rate at batch >= 256 with the growth test: {one_core:,.0f}/CPU-s"
        f" = {one_core / limit['limit']:.0%} of the kernel's limit above"
    )
    if cores > 1:
        for batch in (4096, 100_000):
            scale = table_rate(batch, cores, "with_growth_test", "wall") / table_rate(
                batch, 1, "with_growth_test", "wall"
            )
            log(f"  {cores} threads / 1 thread, batch {batch:,}, wall clock: {scale:.2f}x")

    # 5. baselines
    log("\nBaselines (same objective, kernel-only figures for comparison):")
    report["numpy_loop"] = {}
    for batch in (1, 32, 256):
        lo, hi = problem.bounds_array.T
        X = rng.uniform(lo, hi, size=(batch, lo.size))
        raw = numpy_objective(problem, X)
        out = run_batch(
            1,
            gain_matrix(1, X),
            **problem.loop_arguments,
        )
        engine_raw = sum(w * out.sums[:, c] for c, w in enumerate(problem.weights.as_tuple()))
        engine_raw = engine_raw / problem.scenario.steps
        finite = np.isfinite(engine_raw) & (np.abs(engine_raw) < 1e3)
        agreement = float(np.max(np.abs(raw[finite] - engine_raw[finite]), initial=0.0))
        start = time.process_time()
        numpy_objective(problem, X)
        rate = batch / (time.process_time() - start)
        kernel = table_rate(batch, 1, "kernel", "cpu")
        report["numpy_loop"][batch] = {
            "cpu": rate,
            "max_abs_diff": agreement,
            "ratio": kernel / rate,
        }
        log(
            f"  plain numpy loop over the same ZOH matrices, batch {batch:>3}: {rate:>9,.1f}/CPU-s"
            f"  (kernel {kernel / rate:,.0f}x; |ΔJ| ≤ {agreement:.1e})"
        )
    X = rng.uniform(*problem.bounds_array.T, size=(args.reference_evals, 4))
    start = time.process_time()
    for x in X:
        reference_objective(1, dict(zip(problem.gain_names, x, strict=True)), problem.scenario)
    ivp = args.reference_evals / (time.process_time() - start)
    kernel_32 = table_rate(32, 1, "kernel", "cpu")
    report["solve_ivp"] = {"cpu": ivp, "ratio_at_32": kernel_32 / ivp}
    log(
        f"  solve_ivp between samples (testsupport/reference.py): {ivp:,.2f}/CPU-s"
        f"  (kernel at batch 32: {kernel_32 / ivp:,.0f}x)"
    )

    # 6. the CLI
    if not args.quick:
        cli = cli_end_to_end(cores, rng, repeats=3)
        report["cli"] = cli
        parts = cli["parts_cpu"]
        log(
            "\n`drivetune objective --structure 1 --candidates FILE.csv --json` (100,000 rows,"
            " output to a file; best wall time of 3 interleaved runs, with that run's CPU time):"
        )
        log(
            "  --threads 1 runs everything on one thread, in turn: read the file, score each "
            "chunk, write the JSON."
        )
        log(
            f"  --threads {cores} scores {CHUNK_ROWS:,}-row chunks on {cores} engine"
            " threads while the main thread reads the next chunks and then writes the scores"
            f" as they arrive: {cores} engine threads + 1 reader/writer thread."
        )
        log(
            f"  start-up (interpreter, numpy, numba and its cached kernels; one"
            f" --gains call): {cli['start_up']:.2f} s wall, {cli['start_up_cpu']:.2f} s CPU"
        )
        log(
            f"  the rest, measured in-process (CPU): read {parts['read']:.2f} s, score on one"
            f" thread {parts['score']:.2f} s, write {parts['write']:.2f} s"
        )
        log(
            f"  --threads 1: {cli['threads_1']:.2f} s wall ({cli['threads_1_cpu']:.2f} s CPU) ="
            f" {cli['threads_1_evals_per_s']:,.0f}/s"
            f" ({cli['threads_1_evals_per_s_after_start_up']:,.0f}/s after start-up)"
        )
        log(
            f"  --threads {cores}: {cli['threads_all']:.2f} s wall ({cli['threads_all_cpu']:.2f}"
            f" s CPU) = {cli['threads_all_evals_per_s']:,.0f}/s"
            f" ({cli['threads_all_evals_per_s_after_start_up']:,.0f}/s after start-up)"
        )
        log(
            f"  speed-up: {cli['speedup']:.2f}x end to end, {cli['speedup_after_start_up']:.2f}x"
            f" after start-up; identical output: {cli['identical_output']}"
        )
        log(
            f"  Amdahl, with the start-up serial and the rest spread perfectly over {cores}"
            f" cores: at most {cli['amdahl_end_to_end']:.2f}x end to end ({cores:.2f}x after"
            f" start-up); 1.8x end to end would need a start-up of at most"
            f" {cli['start_up_for_1_8']:.2f} s"
        )

    report["load_average_after"] = load_average()
    log(f"\nLoad average after: {report['load_average_after']}")
    if args.json:
        print(json.dumps(report))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench.provenance import measured

    raise SystemExit(measured(main, kernel=True))
