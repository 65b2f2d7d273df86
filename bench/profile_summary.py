"""Summarise a profile of the API: py-spy's collapsed stacks, or perf's native symbols.

py-spy (``record --format raw``) sees Python frames. Each sample is charged to one layer, the
first that matches walking from the innermost frame outwards (a ``json.loads`` called by an
SQLAlchemy result processor counts as JSON decoding, not as SQLAlchemy), and the threads are
split into the event loop and the pool threads (routes, session ends). Samples of a pool thread
waiting for work, or of the event loop inside uvloop with no Python frame above, are idle and
left out.

perf (``perf report --stdio --no-children -g none --sort dso,sym`` of ``perf record -e
cpu-clock``) sees native code, including what py-spy cannot: the cyclic garbage collector,
float parsing, the kernel (thread wake-ups), SQLite itself.

    .venv/bin/python bench/load.py --mode closed --idle-workers --py-spy /tmp/serve.txt
    .venv/bin/python bench/profile_summary.py /tmp/serve.txt
    .venv/bin/python bench/load.py --mode closed --idle-workers --perf /tmp/serve.perf
    .venv/bin/python bench/profile_summary.py --perf /tmp/serve.perf.txt
    py-spy record --format raw -r 250 -o /tmp/api.txt -- .venv/bin/python bench/api_cpu.py
    .venv/bin/python bench/profile_summary.py /tmp/api.txt --exclude _find_and_load
"""

from __future__ import annotations

import argparse
import re
import sys
from collections import Counter
from pathlib import Path

_FRAME = re.compile(r"^(?P<func>.*) \((?P<file>[^():]*)(?::(?P<line>\d+))?\)$")

#: Layers a sample is charged to: (label, file regex, function regex), tried on each frame from
#: the innermost outwards; the first match wins.
LAYERS: tuple[tuple[str, str, str], ...] = (
    ("JSON decoding (stored JSON columns)", r"^json/", r"."),
    ("logging", r"^logging/", r"."),
    ("pydantic (validation, model_dump_json)", r"^pydantic", r"."),
    ("sqlite3 driver calls (execute, fetch, commit)", r"^sqlalchemy/engine/", r"."),
    ("SQLAlchemy ORM (entities, identity map, loading)", r"^sqlalchemy/orm/", r"."),
    ("SQLAlchemy core (statements, results, pool)", r"^sqlalchemy/", r"."),
    ("drivetune (views, queries, deps, middleware)", r"^drivetune/", r"."),
    ("FastAPI (routing, dependencies, parameters)", r"^fastapi/", r"."),
    ("Starlette (requests, responses, middleware)", r"^starlette/", r"."),
    ("uvicorn + httptools (HTTP)", r"^uvicorn/", r"."),
    ("anyio/asyncio/threading (thread hops, tasks)", r"^(anyio|asyncio|threading|queue|con)", r"."),
)
_DRIVER_CALLS = re.compile(
    r"do_execute|do_commit|do_rollback|_on_begin|CursorFetchStrategy\.fetch|_fetchall_impl"
)


def _parse(frame: str) -> tuple[str, str]:
    match = _FRAME.match(frame)
    if match is None:
        return frame, ""
    return match["func"], match["file"]


def _idle(frames: list[tuple[str, str]]) -> bool:
    """A pool thread waiting for work (``Queue.get`` -> ``Condition.wait``) or the event loop
    with nothing of Python's above ``Runner.run`` (uvloop runs and waits in C)."""
    if not frames:
        return True
    leaf = frames[-1][0]
    if leaf in {"Condition.wait", "Condition._is_owned"}:
        return any(func == "Queue.get" for func, _ in frames)
    return leaf == "Runner.run"


def _package(file: str) -> str:
    """A short name for where a file belongs (two path parts for the libraries that matter)."""
    parts = file.split("/")
    if not file:
        return "?"
    if parts[0] in {"sqlalchemy", "drivetune", "fastapi", "starlette", "anyio"} and len(parts) > 2:
        return "/".join(parts[:2])
    if parts[0].startswith("<frozen"):
        return "importlib"
    return parts[0].removesuffix(".py")


def _layer(frames: list[tuple[str, str]]) -> str:
    for func, file in reversed(frames):
        if file.startswith("sqlalchemy/") and _DRIVER_CALLS.search(func):
            return LAYERS[3][0]
        for label, file_re, _ in LAYERS:
            if label == LAYERS[3][0]:
                continue
            if re.search(file_re, file):
                return label
    return "other"


def _stacks(
    lines: list[str], only: str | None, exclude: str | None
) -> list[tuple[list[tuple[str, str]], int]]:
    stacks = []
    for raw in lines:
        stack_text, _, count_text = raw.rstrip("\n").rpartition(" ")
        if not stack_text:
            continue
        if (only is not None and only not in stack_text) or (exclude and exclude in stack_text):
            continue
        frames = [_parse(f) for f in stack_text.split(";")]
        frames = [f for f in frames if not f[0].startswith(("process ", "thread ("))]
        stacks.append((frames, int(count_text)))
    return stacks


def summarise(lines: list[str], only: str | None, exclude: str | None, top: int) -> str:
    """The report of one py-spy profile, as text."""
    stacks = _stacks(lines, only, exclude)
    idle = sum(count for frames, count in stacks if _idle(frames))
    stacks = [(frames, count) for frames, count in stacks if not _idle(frames)]
    total = sum(count for _, count in stacks)
    if total == 0:
        return "no samples\n"
    roles: Counter[str] = Counter()
    layers: Counter[str] = Counter()
    packages: Counter[str] = Counter()
    functions: Counter[str] = Counter()
    for frames, count in stacks:
        pool = frames[0][0].endswith("_bootstrap")
        roles["pool threads (routes, session ends)" if pool else "event loop"] += count
        layers[_layer(frames)] += count
        func, file = frames[-1]
        packages[_package(file)] += count
        functions[f"{func} ({file})"] += count
    head = f"py-spy samples {total}"
    if only:
        head += f", stacks containing {only!r}"
    if exclude:
        head += f", without stacks containing {exclude!r}"
    out = [head, f"left out as idle: {idle} samples (pool threads waiting, uvloop in C)"]
    out.append("\nby thread")
    out += [f"  {share(n, total)}  {role}" for role, n in roles.most_common()]
    out.append("\nby layer (innermost matching frame)")
    out += [f"  {share(n, total)}  {label}" for label, n in layers.most_common()]
    out.append("\nself time by package")
    out += [f"  {share(n, total)}  {name}" for name, n in packages.most_common(top)]
    out.append("\nself time by function")
    out += [f"  {share(n, total)}  {name}" for name, n in functions.most_common(top)]
    return "\n".join(out) + "\n"


#: Groups of native symbols of a perf report: (label, dso regex, symbol regex).
NATIVE: tuple[tuple[str, str, str], ...] = (
    ("kernel (syscalls, thread wake-ups, scheduling)", r"kernel", r"."),
    ("cyclic garbage collector", r"libpython", r"^(gc_|visit_|\w+_traverse$|PyObject_GC_|_PyGC)"),
    (
        "float parsing (JSON numbers)",
        r"libpython",
        r"^(_Py_dg_|_Py_set_387|mult|multadd|diff|"
        r"lshift|Balloc|Bfree|s2b|PyOS_string_to_double|PyFloat_FromString|i2b|pow5mult|"
        r"cmp|quorem|sulp|ulp|b2d|d2b|ratio)$",
    ),
    ("json C scanner", r"_json", r"."),
    ("pydantic-core", r"pydantic_core", r"."),
    ("SQLite", r"sqlite3", r"."),
    ("memory allocation", r"libpython|libc", r"(Malloc|Free|malloc|free|Realloc)"),
    ("interpreter (eval loop, attribute and dict lookups, calls)", r"libpython", r"."),
    ("libc", r"libc", r"."),
)
_PERF_LINE = re.compile(r"^\s*(?P<share>[\d.]+)%\s+(?P<dso>\S+)\s+\[[.k]\]\s+(?P<sym>\S+)")


def summarise_perf(lines: list[str], top: int) -> str:
    """Native time by group from ``perf report --stdio --no-children -g none --sort dso,sym``."""
    groups: Counter[str] = Counter()
    symbols: list[tuple[float, str]] = []
    for line in lines:
        match = _PERF_LINE.match(line)
        if match is None:
            continue
        value, dso, sym = float(match["share"]), match["dso"], match["sym"]
        symbols.append((value, f"{sym} ({dso})"))
        for label, dso_re, sym_re in NATIVE:
            if re.search(dso_re, dso) and re.search(sym_re, sym):
                groups[label] += value
                break
        else:
            groups["other libraries"] += value
    total = sum(groups.values())
    out = [f"perf cpu-clock samples, {total:.1f} % of the process listed"]
    out += [f"  {value:5.1f} %  {label}" for label, value in groups.most_common()]
    out.append("\ntop symbols")
    out += [f"  {value:5.1f} %  {name}" for value, name in sorted(symbols, reverse=True)[:top]]
    return "\n".join(out) + "\n"


def share(n: int, total: int) -> str:
    """``n`` as a percentage of ``total``, right-aligned."""
    return f"{100.0 * n / total:5.1f} %"


def main(argv: list[str] | None = None) -> int:
    """Print the summary of a profile."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("profile", type=Path, help="py-spy raw output, or perf report text")
    parser.add_argument("--perf", action="store_true", help="the file is a perf report")
    parser.add_argument("--only", help="keep only stacks with a frame containing this text")
    parser.add_argument("--exclude", help="drop stacks with a frame containing this text")
    parser.add_argument("--top", type=int, default=20)
    args = parser.parse_args(argv)
    lines = args.profile.read_text().splitlines()
    if args.perf:
        sys.stdout.write(summarise_perf(lines, args.top))
    else:
        sys.stdout.write(summarise(lines, args.only, args.exclude, args.top))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench.provenance import measured

    raise SystemExit(measured(main))
