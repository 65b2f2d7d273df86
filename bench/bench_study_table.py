"""The table of ``bench/results/bench_study.txt`` over all its runs: every seed of every method.

``bench/bench_study.py`` runs print one line per study (``  <method> seed N: … true J +x.xx %
vs the optimum; experiments N, refused N, measured unsafe N, true peaks over the limits N; …``)
under a ``bench X (…)`` line; several runs (more seeds of one method) are concatenated into the
results file. This reads them all and prints one row per bench, structure and method: the
seeds, the median and worst true J relative to the bench's optimum, the experiments, the gate's
refusals, the measured unsafe trials and the experiments whose true peaks exceeded the limits.
It measures nothing itself.

    .venv/bin/python bench/bench_study_table.py [bench/results/bench_study*.txt ...]
"""

from __future__ import annotations

import re
import statistics
import sys
from collections import defaultdict
from pathlib import Path

_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
sys.path.insert(0, str(_HERE.parent))

BENCH = re.compile(r"^bench (\w+) \((.*?), noise σ [^;)]*(?:; structure (\d+))?\)")
STUDY = re.compile(
    r"^  (bench study|cmaes|tpe) seed (\d+): .* true J ([+-]\d+\.\d+)% vs the optimum; "
    r"experiments (\d+), refused (\d+), measured unsafe (\d+), true peaks over the limits (\d+)"
)
OPTIMUM = re.compile(
    r"^  optimum \{.*\}: true J (\d+\.\d+) .*noise-free: engine \S+, simulator \S+ "
    r"\(([+-]\d+\.\d+)%\)"
)
MODEL = re.compile(r"^  model's optimum \(seed (\d+)\) \{.*\}: true J \S+ \(([+-]\d+\.\d+)%\)")

Key = tuple[str, str]
"""A bench and a structure."""


def main() -> None:
    paths = [Path(p) for p in sys.argv[1:]] or [_HERE / "results" / "bench_study.txt"]
    rows: dict[tuple[str, str, str], dict[int, tuple[float, int, int, int, int]]] = defaultdict(
        dict
    )
    names: dict[str, str] = {}
    optima: dict[Key, tuple[float, float]] = {}
    models: dict[Key, dict[int, float]] = defaultdict(dict)
    bench, structure = "", "1"
    lines = [line for path in paths for line in path.read_text(encoding="utf-8").splitlines()]
    for line in lines:
        if found := BENCH.match(line):
            bench, structure = found.group(1), found.group(3) or "1"  # older runs: S1
            names[bench] = found.group(2)
        elif found := STUDY.match(line):
            method, seed = found.group(1), int(found.group(2))
            gap, *counts = (float(found.group(3)), *map(int, found.groups()[3:]))
            rows[(bench, structure, method)][seed] = (gap, *counts)  # type: ignore[assignment]
        elif found := OPTIMUM.match(line):
            optima[(bench, structure)] = (float(found.group(1)), float(found.group(2)))
        elif found := MODEL.match(line):
            models[(bench, structure)][int(found.group(1))] = float(found.group(2))
    print(f"from {', '.join(path.name for path in paths)}")
    print("--8<-- [start:studies]")
    print(
        "| bench | structure | method | seeds | true J vs the bench's optimum: median (worst) | "
        "experiments (median) | refused by the gate | measured unsafe | true peaks over the "
        "limits |\n|---|---|---|---|---|---|---|---|---|"
    )
    for (bench, structure, method), seeds in sorted(rows.items(), key=_order):
        gaps = [v[0] for v in seeds.values()]
        total = [sum(v[i] for v in seeds.values()) for i in (2, 3, 4)]
        print(
            f"| {bench}: {names[bench]} | {structure} | {method} | "
            f"{len(seeds)} ({min(seeds)}–{max(seeds)}) | "
            f"{statistics.median(gaps):+.2f} % ({max(gaps):+.2f} %) | "
            f"{statistics.median(v[1] for v in seeds.values()):g} | {total[0]} | {total[1]} | "
            f"{total[2]} |"
        )
    print("--8<-- [end:studies]")
    print()
    print("--8<-- [start:benches]")
    print(
        "| bench | structure | the bench's optimum: true J | its J on the simulator, noise-free, "
        "vs the engine | the model's optimum vs the bench's: median (range) over seeds |\n"
        "|---|---|---|---|---|"
    )
    for key in sorted(optima, key=lambda key: (key[1], key[0])):
        J, simulator = optima[key]
        gaps = list(models[key].values()) or [float("nan")]
        print(
            f"| {key[0]} | {key[1]} | {J:.6f} | {simulator:+.2f} % | "
            f"{statistics.median(gaps):+.2f} % ({min(gaps):+.2f} % to {max(gaps):+.2f} %) |"
        )
    print("--8<-- [end:benches]")


def _order(item: tuple[tuple[str, str, str], object]) -> tuple[str, str, int]:
    bench, structure, method = item[0]
    return structure, bench, METHODS.index(method)


METHODS = ("bench study", "cmaes", "tpe")


if __name__ == "__main__":
    from bench.provenance import measured

    raise SystemExit(measured(main))
