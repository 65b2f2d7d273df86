"""Where and when a benchmark's figures were measured: the one header every benchmark writes.

Every benchmark calls :func:`header` before its figures and :func:`footer` after them, so its
output says, in one shared form that ``docsite/results_pages.py`` lifts onto the results page:

- the machine: vendor, model name, family/model and the microarchitecture they mean (the
  vendors' family/model ranges of :mod:`drivetune.host`, not a guess from feature flags), the
  widest vector extension, the hypervisor, the cores this process may use and the CPU LLVM
  compiles for;
- the vector width the engine's kernel was *actually* compiled to, read from the compiled
  code (packed-double FMAs counted by register: zmm = 512-bit, ymm = 256-bit) — only for
  benchmarks of the engine (``kernel=True``; a fresh compile takes a few seconds);
- the load: the load average before (header) and after (footer), and whether the machine was
  shared — said only when the load says so: before, a load average above half the cores; after,
  the load average less the benchmark's own CPUs (its processes' CPU time over its wall time,
  :func:`own_cpus`) above half the cores;
- the commit (and whether the tree had uncommitted changes), the date and the command.

    if __name__ == "__main__":  # in every bench/*.py
        sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
        from bench.provenance import measured

        raise SystemExit(measured(main, kernel=True))  # kernel=True: benchmarks of the engine
"""

from __future__ import annotations

import functools
import os
import platform
import re
import resource
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from datetime import UTC, datetime
from pathlib import Path

from drivetune.host import cpu_info, microarchitecture

ROOT = Path(__file__).resolve().parents[1]

#: The first line of the block (``docsite.results_pages.PROVENANCE_MARK``).
MARK = "# provenance:"


def vector_extensions(flags: set[str]) -> str:
    """The widest vector extension the CPU reports."""
    if "avx512f" in flags:
        return "AVX-512 (avx512f" + (", avx512vl)" if "avx512vl" in flags else ")")
    if "avx2" in flags:
        return "AVX2 + FMA, no AVX-512" if "fma" in flags else "AVX2, no AVX-512"
    if "avx" in flags:
        return "AVX, no AVX2"
    return "SSE only"


def hypervisor() -> str:
    """The hypervisor (``lscpu``'s "Hypervisor vendor"), "none" on bare metal."""
    flags = set(cpu_info().get("flags", "").split())
    if "hypervisor" not in flags:
        return "none (bare metal)"
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        out = ""
    match = re.search(r"Hypervisor vendor:\s*(.+)", out)
    return f"{match.group(1).strip()}" if match else "a hypervisor (vendor not reported)"


def usable_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def llvm_cpu() -> str:
    """The CPU name LLVM (numba) compiles for, e.g. ``znver4``."""
    try:
        import llvmlite.binding as llvm

        return str(llvm.get_host_cpu_name())
    except Exception:  # pragma: no cover - llvmlite is a dependency of the engine
        return "unknown"


def machine_lines() -> list[str]:
    """The machine, described as the header prints it."""
    info = cpu_info()
    vendor = info.get("vendor_id", "")
    family = int(info.get("cpu family", "0") or 0)
    model = int(info.get("model", "0") or 0)
    flags = set(info.get("flags", "").split())
    name = info.get("model name", platform.processor() or "unknown CPU")
    arch = microarchitecture(vendor, family, model)
    return [
        f"machine: {name} ({vendor or '?'}, family {family} model {model} = {arch})",
        f"vector extensions: {vector_extensions(flags)}; LLVM target CPU {llvm_cpu()}",
        f"cores: {usable_cores()} usable; hypervisor: {hypervisor()}",
    ]


def packed_fma_registers(assembly: Sequence[str]) -> dict[str, int]:
    """Packed-double FMAs by register width in assembly text (zmm 512, ymm 256, xmm 128 bit)."""
    counts: Counter[str] = Counter()
    for asm in assembly:
        for line in asm.splitlines():
            match = re.match(r"\s*vfn?m(add|sub)\d+pd\s+.*?([xyz]mm)", line)
            if match:
                counts[match.group(2)] += 1
    return {reg: counts.get(reg, 0) for reg in ("zmm", "ymm", "xmm")}


def vector_width(counts: dict[str, int]) -> str:
    """The width the FMAs of ``counts`` use: "512-bit (zmm)" and the like."""
    for reg, bits in (("zmm", 512), ("ymm", 256), ("xmm", 128)):
        if counts[reg]:
            return f"{bits}-bit ({reg})"
    return "no packed FMAs found"


@functools.lru_cache(maxsize=1)
def kernel_assembly() -> tuple[str, ...]:
    """The assembly of a fresh (uncached) compile of the engine's kernel, run on the default
    problem, with the target features the engine gives numba on this host."""
    sys.path.insert(0, str(ROOT))
    from numba import njit

    from drivetune.engine import Problem, kernels
    from drivetune.engine.simulation import gain_matrix, run_batch

    fresh = njit(nogil=True, fastmath=kernels.FLOAT_FLAGS)(kernels.closed_loop.py_func)
    problem = Problem(structure=1)
    X = gain_matrix(1, problem.bounds_array.mean(axis=1)[None, :])
    original = kernels.closed_loop
    kernels.closed_loop = fresh
    try:
        run_batch(1, X, **problem.loop_arguments)
    finally:
        kernels.closed_loop = original
    return tuple(fresh.inspect_asm().values())


def kernel_lines() -> list[str]:
    """The kernel's compiled vector width, read from its compiled code."""
    counts = packed_fma_registers(kernel_assembly())
    return [
        f"kernel compiled to: {vector_width(counts)} vectors — packed-double FMAs in the "
        f"compiled closed loop: zmm {counts['zmm']}, ymm {counts['ymm']}, xmm {counts['xmm']}"
    ]


OUTPUTS = ":(exclude)bench/results"
"""The pathspec of the benchmarks' outputs, which do not make a tree dirty."""


def commit(root: Path = ROOT) -> str:
    """The commit of the tree, with "+ uncommitted changes" when it has them.

    Changes under ``bench/results/`` do not count: they are the outputs, not what is measured
    (``scripts/bench-all`` rewrites one output after another, and every benchmark after the
    first would otherwise be marked). That includes the bench study's cache of optima,
    ``bench_study_optima.json``, which ``bench/bench_study.py`` writes and reads back: a hand
    edit of it would go unmarked.
    """
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short=12", "HEAD"],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", ".", OUTPUTS],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,  # a git that refused the pathspec must not pass for a clean tree
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown (git could not say: not a checkout, or no git)"
    return f"{head} + uncommitted changes" if dirty else head


def load_average() -> tuple[float, float, float]:
    """The 1, 5 and 15 minute load averages."""
    return os.getloadavg()


def load_line(when: str, load: tuple[float, float, float], own: float = 0.0) -> str:
    """The load average, and whether the machine was shared — only when the load says so.

    ``own`` is the CPUs the benchmark itself kept busy (:func:`own_cpus`): a benchmark that runs
    two threads on two cores raises the load average to 2 by itself, which is not sharing.
    """
    cores = usable_cores()
    values = " ".join(f"{v:.2f}" for v in load)
    others = max(0.0, load[0] - own)
    busy = others > 0.5 * cores
    mine = f"; this benchmark's own processes {own:.2f} CPUs" if own else ""
    verdict = (
        f"shared: other work was running, 1-minute load {load[0]:.2f} on {cores} cores{mine}"
        if busy
        else f"quiet: 1-minute load {load[0]:.2f} on {cores} cores{mine}"
    )
    return f"load average {when}: {values} ({verdict})"


def cpu_seconds() -> float:
    """CPU time (user + system) of this process and of its children that have ended."""
    total = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        usage = resource.getrusage(who)
        total += usage.ru_utime + usage.ru_stime
    return total


def own_cpus(cpu_start: float, wall_start: float) -> float:
    """The CPUs the benchmark kept busy on average since ``cpu_start``/``wall_start``."""
    wall = time.monotonic() - wall_start
    return (cpu_seconds() - cpu_start) / wall if wall > 0 else 0.0


def header(command: str | None = None, *, kernel: bool = False) -> str:
    """The provenance block a benchmark prints before its figures."""
    argv = command or " ".join([".venv/bin/python", *_relative(sys.argv)])
    load = load_average()  # before the kernel's compile, which takes a while
    lines = [
        f"{MARK} {argv}",
        f"date: {datetime.now(UTC):%Y-%m-%d %H:%M} UTC; commit {commit()}",
        *machine_lines(),
    ]
    if kernel:
        lines += kernel_lines()
    lines.append(load_line("before", load))
    return "\n".join([lines[0], *(f"#   {line}" for line in lines[1:])])


def footer(own: float = 0.0) -> str:
    """The line a benchmark prints after its figures: the load while it ran, less its own."""
    return f"# {load_line('after', load_average(), own)}"


def _relative(argv: list[str]) -> list[str]:
    out = []
    for arg in argv:
        path = Path(arg)
        if path.is_absolute() and ROOT in path.parents:
            arg = str(path.relative_to(ROOT))
        out.append(arg)
    return out


def measured(main: Callable[[], int | None], *, kernel: bool = False) -> int:
    """Run a benchmark's ``main`` between its :func:`header` and :func:`footer`.

    Both go to stdout with the figures, or to stderr when the benchmark prints JSON
    (``--json``); returns ``main``'s exit code.
    """
    out = sys.stderr if "--json" in sys.argv else sys.stdout
    print(header(kernel=kernel), file=out, flush=True)
    cpu_start, wall_start = cpu_seconds(), time.monotonic()
    code = main()
    print(footer(own_cpus(cpu_start, wall_start)), file=out, flush=True)
    return int(code or 0)


if __name__ == "__main__":
    print(header("bench/provenance.py", kernel=True))
    print(footer())
