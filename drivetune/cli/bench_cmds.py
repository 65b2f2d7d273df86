"""Benchmark subcommands: ``bench repeatability`` and ``bench gate`` (the CI regression gate).

``bench repeatability`` runs independent seeded runs of every optimiser at equal budgets on the
drive problem and prints the markdown table (or the JSON report with ``--json``); ``--out DIR``
also writes the JSON, the markdown and the PNG figures; ``--format ioh DIR`` writes the runs in
IOHprofiler's text format for IOHanalyzer. ``bench gate`` reruns the reduced
configuration of the committed baseline, prints every figure it compared and exits 1 when the
gate fails; ``--update`` writes a new baseline instead.
"""

from __future__ import annotations

import argparse
import logging
import tempfile
import time
from pathlib import Path
from typing import Any

from drivetune.cli.output import emit_json, format_table
from drivetune.cli.problem_file import add_problem_argument, load_problem
from drivetune.reports.repeatability.analysis import percent_label
from drivetune.reports.repeatability.benchmark import run_benchmark, write_json, write_outputs
from drivetune.reports.repeatability.gate import (
    DEFAULT_BASELINE,
    GateResult,
    compare_to_baseline,
    gate_config,
    load_baseline,
    make_baseline,
    rerun,
)
from drivetune.reports.repeatability.ioh import write_ioh
from drivetune.reports.repeatability.render import markdown
from drivetune.reports.repeatability.study import (
    DEFAULT_BUDGET,
    DEFAULT_OPTIMIZERS,
    DEFAULT_RUNS,
    DEFAULT_SEED,
    DEFAULT_STRUCTURES,
    BenchConfig,
)
from drivetune.strict_json import InvalidJson
from drivetune.strict_json import read_file as read_json_file

log = logging.getLogger(__name__)

EXIT_GATE_FAILED = 1
EXPORT_FORMATS: tuple[str, ...] = ("ioh",)
"""``--format FORMAT DIR``: ``ioh`` is IOHprofiler's .info/.dat layout (IOHanalyzer)."""


def _int_list(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(part) for part in text.split(",") if part.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected integers separated by commas: {text!r}"
        ) from None


def _name_list(text: str) -> tuple[str, ...]:
    return tuple(part.strip() for part in text.split(",") if part.strip())


def _reference_front(path: Path, problem: dict[str, Any] | None) -> tuple[tuple[float, ...], ...]:
    """Read ``--reference-front``: a JSON list of front points ``{"objectives": {...}}`` (a
    run's ``front``), or an object holding one under ``"front"`` (``GET /runs/{id}/front``)."""
    objectives = (problem or {}).get("objectives") or []
    if not objectives:
        raise ValueError("--reference-front: needs a --problem that names several objectives")
    try:
        data = read_json_file(path)
    except InvalidJson as exc:
        raise ValueError(f"--reference-front: {exc}") from None
    points: Any = data.get("front") if isinstance(data, dict) else data
    try:
        return tuple(tuple(float(p["objectives"][name]) for name in objectives) for p in points)
    except (TypeError, KeyError, ValueError):
        raise ValueError(
            f"--reference-front: {path} must hold a list of points "
            f'{{"objectives": {{{", ".join(map(repr, objectives))}}}}}'
        ) from None


def _output_directory(option: str, path: Path) -> None:
    """Create the directory ``option`` writes into, and check it takes a file, before any run:
    a bad path is refused at once instead of after the runs (which it would lose)."""
    from drivetune.cli import CliError

    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError as exc:
        raise CliError(f"{option}: cannot write to {path}: {exc.strerror or exc}") from None


def _cmd_repeatability(args: argparse.Namespace) -> int:
    problem = load_problem(args.problem) if args.problem is not None else None
    reference_front = (
        _reference_front(args.reference_front, problem) if args.reference_front else None
    )
    structures = args.structures
    if problem is not None:
        if structures is not None and tuple(structures) != (problem["structure"],):
            raise ValueError(
                f"--structures: {args.problem} is a problem of structure {problem['structure']}"
            )
        structures = (problem["structure"],)
    config = BenchConfig(
        structures=DEFAULT_STRUCTURES if structures is None else structures,
        problem=problem,
        reference_front=reference_front,
        optimizers=args.optimizers,
        runs=args.runs,
        budget=args.budget,
        seed=args.seed,
    )
    if args.format is not None and args.format[0] not in EXPORT_FORMATS:
        raise ValueError(
            f"--format: unknown format {args.format[0]!r} (known: {', '.join(EXPORT_FORMATS)})"
        )
    if args.out is not None:
        _output_directory("--out", args.out)
    if args.format is not None:
        _output_directory("--format", Path(args.format[1]))
    report = run_benchmark(config, progress=args.progress)
    if args.out is not None:
        for path in write_outputs(report, args.out):
            log.info("wrote %s", path)
    if args.format is not None:
        written = write_ioh(report, Path(args.format[1]))
        log.info("wrote %d IOHprofiler files into %s", len(written), args.format[1])
    if args.json:
        emit_json(report)
    else:
        print(markdown(report), end="")
    return 0


def _distribution_table(result: GateResult) -> str:
    rows = [
        [
            f"S{row['structure']}",
            row["optimizer"],
            f"{row['baseline_median']:.9f}",
            f"{row['current_median']:.9f}",
            round(row["a12"], 3),
            f"{row['relative_shift']:.2g}",
            row["p_value"],
            row["p_adjusted"],
            "yes" if row["identical"] else "no",
            row["verdict"],
        ]
        for row in result.distributions
    ]
    headers = [
        "cell",
        "optimiser",
        "baseline median J",
        "current median J",
        "A12(now, base)",
        "shift/median",
        "p",
        "p Holm",
        "identical",
        "verdict",
    ]
    return format_table(headers, rows)


def _print_gate(result: GateResult, seconds: float) -> None:
    print("J distributions, current rerun against the baseline:")
    print(_distribution_table(result))
    if result.smallest_p is not None:
        print(
            f"exact two-sided Mann-Whitney; smallest reachable p after Holm over "
            f"{len(result.distributions)} cells: {result.smallest_p:.2g}"
        )
    throughput = result.throughput
    if throughput:
        print(
            f"throughput: {throughput['ratio']:.4g} kernel evaluations (batch 32) per reference "
            f"call; baseline {throughput['baseline_ratio']:.4g}, floor {throughput['floor']:.4g}"
        )
    if result.determinism:
        broken = result.determinism["broken"]
        print(
            f"determinism: {result.determinism['cells'] - len(broken)} of "
            f"{result.determinism['cells']} cells reproduce run 0 bit for bit"
        )
    for note in result.notes:
        print(f"note: {note}")
    for failure in result.failures:
        print(f"FAIL: {failure}")
    verdict = "passed" if result.passed else f"FAILED ({len(result.failures)} reasons)"
    print(f"bench gate {verdict} in {seconds:.0f} s")


def _cmd_gate(args: argparse.Namespace) -> int:
    if args.update:
        config = gate_config()
        current = rerun(config, progress=args.progress)
        command = "scripts/bench-gate --update"
        baseline = make_baseline(current, command=command)
        args.baseline.parent.mkdir(parents=True, exist_ok=True)
        write_json(baseline, args.baseline)
        print(
            f"wrote {args.baseline}: {_describe(config)}; throughput ratio "
            f"{baseline['throughput']['ratio']:.4g}, floor {baseline['throughput']['floor']:.4g}"
        )
        return 0
    baseline = load_baseline(args.baseline)
    config = BenchConfig.from_json_dict(baseline["report"]["config"])
    print(f"bench gate: {_describe(config)} against {args.baseline}", flush=True)
    start = time.perf_counter()
    current = rerun(config, progress=args.progress)
    result = compare_to_baseline(baseline, current)
    seconds = time.perf_counter() - start
    if args.json:
        emit_json(result.to_json_dict())
    else:
        _print_gate(result, seconds)
    return 0 if result.passed else EXIT_GATE_FAILED


def _describe(config: BenchConfig) -> str:
    targets = ", ".join(percent_label(t) for t in config.tolerances)
    return (
        f"structures {','.join(map(str, config.structures))} × {','.join(config.optimizers)} × "
        f"{config.runs} runs × {config.budget} evaluations, seed {config.seed} (targets {targets})"
    )


def _progress_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr (default: when stderr is a terminal)",
    )


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Attach ``bench repeatability`` and ``bench gate``."""
    bench = subparsers.add_parser("bench", help="benchmarks of the optimisers and the engine")
    commands = bench.add_subparsers(dest="bench_command", required=True, parser_class=type(bench))
    study = commands.add_parser(
        "repeatability",
        help="independent seeded runs of every optimiser at equal budgets, with statistics",
    )
    study.add_argument(
        "--structures",
        type=_int_list,
        default=None,
        help="control structures, e.g. 1,3 (default); with --problem, its structure",
    )
    add_problem_argument(study)
    study.add_argument(
        "--reference-front",
        type=Path,
        default=None,
        help="with a multi-objective --problem: a JSON front (a run's front, or GET "
        "/runs/{id}/front) to score every run's front by IGD+ against",
    )
    study.add_argument(
        "--optimizers",
        type=_name_list,
        default=DEFAULT_OPTIMIZERS,
        help="optimisers (registry names or NAME:PRESET, e.g. bioa:paper); the first is the "
        f"reference of the tests (default {','.join(DEFAULT_OPTIMIZERS)})",
    )
    study.add_argument("--runs", type=int, default=DEFAULT_RUNS, help="runs per cell (12)")
    study.add_argument(
        "--budget",
        type=int,
        default=DEFAULT_BUDGET,
        help=f"objective evaluations per run ({DEFAULT_BUDGET})",
    )
    study.add_argument("--seed", type=int, default=DEFAULT_SEED, help="root seed (0)")
    study.add_argument(
        "--out", type=Path, default=None, help="write JSON, markdown and PNGs into this directory"
    )
    study.add_argument(
        "--format",
        nargs=2,
        metavar=("FORMAT", "DIR"),
        default=None,
        help="also write the runs in FORMAT into DIR: 'ioh' is IOHprofiler's .info/.dat layout, "
        "loadable in IOHanalyzer",
    )
    study.add_argument("--json", action="store_true", help="print the JSON report")
    _progress_argument(study)
    study.set_defaults(handler=_cmd_repeatability)
    gate = commands.add_parser("gate", help="the CI regression gate against the baseline")
    gate.add_argument(
        "--baseline", type=Path, default=DEFAULT_BASELINE, help=f"(default {DEFAULT_BASELINE})"
    )
    gate.add_argument("--update", action="store_true", help="write a new baseline instead")
    gate.add_argument("--json", action="store_true", help="print the verdict as JSON")
    _progress_argument(gate)
    gate.set_defaults(handler=_cmd_gate)
