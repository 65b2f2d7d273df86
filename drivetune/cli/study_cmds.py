"""``drivetune study …``: submit, show, watch, list runs, rank and compare studies on a server."""

from __future__ import annotations

import argparse
import logging
import os
import sys
from typing import Any

from tqdm import tqdm

from drivetune.cli import CliError
from drivetune.cli.arguments import (
    add_config_argument,
    config_text,
    finite_number,
    integer_in,
    json_object_file,
)
from drivetune.cli.output import emit_json, format_table
from drivetune.engine.parameters import STRUCTURES
from drivetune.jobs.models import RunStatus, StudyStatus

DEFAULT_SERVER = "http://127.0.0.1:8000"
SUMMARY_KEYS = ("count", "best", "median", "mean", "worst", "std")


def _client(args: argparse.Namespace) -> Any:
    from drivetune.client import ApiClient

    logging.getLogger("httpx").setLevel(logging.WARNING)  # no line per request
    return ApiClient(args.server, token=args.token)


def _call(args: argparse.Namespace, work: Any) -> Any:
    from drivetune.client import ApiError

    try:
        with _client(args) as client:
            return work(client)
    except ApiError as exc:
        raise CliError(str(exc)) from None


_positive = integer_in(1)


_SPEC_FLAGS = {
    "structure": "--structure",
    "optimizer": "--optimizer",
    "config": "--config",
    "max_evals": "--max-evals",
    "runs": "--runs",
    "seed": "--seed",
    "name": "--name",
}
"""The flags that build a study spec, which ``--spec FILE`` gives whole."""


def _spec(args: argparse.Namespace) -> dict[str, Any]:
    if args.spec is not None:
        given = [flag for key, flag in _SPEC_FLAGS.items() if getattr(args, key) is not None]
        if given:
            raise CliError(
                f"--spec: the file is the whole study spec; {', '.join(given)} would be "
                "ignored (put it in the file, or give the flags without --spec)"
            )
        return json_object_file("--spec", args.spec)
    if args.structure is None or args.max_evals is None:
        raise CliError("give --spec FILE, or at least --structure and --max-evals")
    from drivetune.optimizers import parse_config_overrides

    optimizer = args.optimizer or "bioa"
    spec = {
        "problem": {"structure": args.structure},
        "optimizer": {
            "name": optimizer,
            "config": parse_config_overrides(config_text(args.config), optimizer),
        },
        "budget": {"max_evals": args.max_evals},
        "runs": 12 if args.runs is None else args.runs,
        "seed": 0 if args.seed is None else args.seed,
    }
    if args.name:
        spec["name"] = args.name
    return spec


def _best_text(measure: str, best: float | None) -> str:
    """``", best J 0.35"``, or for a multi-objective study ``", hypervolume 0.047"`` (its best:
    the largest); empty without a value."""
    if best is None:
        return ""
    return f", best J {best:.6g}" if measure == "J" else f", {measure} {best:.6g}"


def _study_line(study: dict[str, Any]) -> str:
    progress = study["progress"]
    summary = study.get("summary") or {}
    return (
        f"study {study['id']} {study['status']}: structure {study['structure']}, "
        f"{study['optimizer']}, {progress['runs_finished']}/{progress['runs_total']} runs, "
        f"{progress['fraction']:.0%} of evaluations"
        + _best_text(summary.get("measure", "J"), summary.get("best"))
    )


def _print_study(study: dict[str, Any]) -> None:
    print(_study_line(study))
    summary = study.get("summary")
    if summary:
        print(format_table(list(SUMMARY_KEYS), [[summary.get(k) for k in SUMMARY_KEYS]]))
    for key in ("best_run", "preferred_run"):
        ref = study.get(key)
        if ref:
            ordered = sorted((ref["gains"] or {}).items(), key=lambda item: _gain_order(item[0]))
            gains = ", ".join(f"{k}={v:.6g}" for k, v in ordered)
            label = key.replace("_", " ")
            number = ref["index"] + 1  # from 1, as export --run, tune and Table 1 number runs
            print(f"{label}: run {number} (id {ref['id']}), J {ref['J']:.6g}, {gains}")


def _output(args: argparse.Namespace, payload: Any, show: Any) -> int:
    """Print ``payload`` as JSON with ``--json``, else with ``show(payload)``."""
    if args.json:
        emit_json(payload)
    else:
        show(payload)
    return 0


def _cmd_submit(args: argparse.Namespace) -> int:
    spec = _spec(args)
    study = _call(args, lambda c: c.submit(spec, idempotency_key=args.idempotency_key))
    if args.watch:
        args.study_id = study["id"]
        return _cmd_watch(args)

    def show(created: dict[str, Any]) -> None:
        print(_study_line(created))
        print(f"follow it with: drivetune study watch {created['id']} --server {args.server}")

    return _output(args, study, show)


def _cmd_show(args: argparse.Namespace) -> int:
    return _output(args, _call(args, lambda c: c.study(args.study_id)), _print_study)


def _progress_line(event: dict[str, Any]) -> str:
    measure = event.get("measure", "J")
    key, pick = ("best_J", min) if measure == "J" else ("hypervolume", max)
    best = [r[key] for r in event["runs"] if r.get(key) is not None]
    running = sum(1 for r in event["runs"] if r["status"] == RunStatus.RUNNING)
    total = event["evaluations_total"] or 1
    return (
        f"study {event['study_id']} {event['status']}: {event['runs_finished']}/"
        f"{event['runs_total']} runs finished, {running} running, "
        f"{event['evaluations_done'] / total:.0%} of evaluations"
        + _best_text(measure, pick(best) if best else None)
    )


def _cmd_watch(args: argparse.Namespace) -> int:
    live = sys.stderr.isatty() and not args.json

    def follow(client: Any) -> dict[str, Any]:
        outcome: dict[str, Any] = {}
        # in a terminal: a bar over the study's objective evaluations; otherwise one line per event
        bar = tqdm(total=0, unit="eval", file=sys.stderr, disable=not live, dynamic_ncols=True)
        try:
            for event in client.events(args.study_id):
                data = event.json()
                if event.event == "progress":
                    if args.json:
                        emit_json({"event": "progress", **data})
                    elif live:
                        bar.total = data["evaluations_total"] or 0
                        bar.n = data["evaluations_done"]
                        bar.set_description_str(_progress_line(data), refresh=False)
                        bar.refresh()
                    else:
                        print(_progress_line(data), flush=True)
                elif event.event == "end":
                    outcome = data
                    break
        finally:
            bar.close()
        return outcome

    outcome = _call(args, follow)
    if args.json:
        emit_json({"event": "end", **outcome})
    else:
        _print_study(_call(args, lambda c: c.study(args.study_id)))
    return 0 if outcome.get("status") == StudyStatus.SUCCEEDED else 1


def _cmd_runs(args: argparse.Namespace) -> int:
    runs = _call(args, lambda c: c.runs(args.study_id))
    if args.json:
        emit_json(runs)
        return 0
    names = sorted({n for r in runs for n in (r["gains"] or {})}, key=_gain_order)
    rows = []
    for run in runs:
        gains = run["gains"] or {}
        nominal = (run["metrics"] or {}).get("T2n") or {}
        rows.append(
            [run["index"] + 1, run["status"], *(gains.get(n) for n in names), run["J"]]
            + [run["nfev"]]
            + [nominal.get("rmse_track"), nominal.get("itae_track"), run["stable"]]
        )
    headers = ["run", "status", *names, "J", "nfev", "RMSE T2n", "ITAE T2n", "stable"]
    print(format_table(headers, rows))
    return 0


def _gain_order(name: str) -> int:
    order = ("kp", "ki", "k1", "k4", "k7", "td")
    return order.index(name) if name in order else len(order)


def _cmd_leaderboard(args: argparse.Namespace) -> int:
    board = _call(
        args,
        lambda c: c.leaderboard(
            args.structure, problem=args.problem, optimizer=args.optimizer, limit=args.limit
        ),
    )
    if args.json:
        emit_json(board)
        return 0
    entries = board["entries"]
    names = sorted({n for e in entries for n in (e["gains"] or {})}, key=_gain_order)
    print(f"Structure {board['structure']}, problem {board['problem_hash'][:12]}…")
    rows = [
        [e["rank"], e["study_id"], e["optimizer"], e["run_index"] + 1, e["J"], e["feasible"]]
        + [(e["gains"] or {}).get(n) for n in names]
        for e in entries
    ]
    print(format_table(["rank", "study", "optimizer", "run", "J", "feasible", *names], rows))
    return 0


def _point_row(point: dict[str, Any], names: list[str], gains: list[str]) -> list[Any]:
    return [*(point["objectives"][n] for n in names), *(point["gains"][g] for g in gains)]


def _cmd_front(args: argparse.Namespace) -> int:
    front = _call(args, lambda c: c.get(f"/studies/{args.study_id}/front", within=args.within))
    if args.json:
        emit_json(front)
        return 0
    names = front["objectives"]
    kept = [p for p in front["points"] if p["non_dominated"]]
    kept.sort(key=lambda p: p["objectives"][names[0]])
    gains = sorted({g for p in kept for g in p["gains"]}, key=_gain_order)
    print(
        f"{len(front['points'])} points, {len(kept)} non-dominated in the union; hypervolume "
        f"{front['hypervolume']} against {front['reference_point']}"
    )
    headers = ["point", *names, *gains]
    rows = [[i + 1, *_point_row(p, names, gains)] for i, p in enumerate(kept)]
    print(format_table(headers, rows))
    for label, point in (
        ("recommended", front["recommended"]),
        ("best within", front["best_within"]),
    ):
        if point is not None:
            print(f"{label}: " + format_table(headers[1:], [_point_row(point, names, gains)]))
        elif label == "best within" and args.within is not None:
            print(f"best within: no point has aggregate <= {args.within}")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    if len(set(args.study_ids)) != len(args.study_ids) or len(args.study_ids) < 2:
        raise CliError("study_ids: give two or more distinct study ids to compare")
    from drivetune.reports.stats import better_label

    result = _call(args, lambda c: c.compare(args.study_ids, tolerance=args.tolerance))
    if args.json:
        emit_json(result)
        return 0
    measure = result.get("measure", "J")
    success = "J <=" if measure == "J" else f"{measure} >="
    print(
        f"best {measure} seen {result['best_seen']}; success: {success} "
        f"{result['success_threshold']} (tolerance {result['tolerance']:g})"
        + ("" if result["same_problem"] else "; note: the studies have different problems")
    )
    print(
        format_table(
            ["study", "optimizer", *SUMMARY_KEYS, "success"],
            [
                [s["study_id"], s["optimizer"], *(s[k] for k in SUMMARY_KEYS), s["success_rate"]]
                for s in result["studies"]
            ],
        )
    )
    print("\nMann–Whitney U (two-sided), Holm-adjusted; Vargha–Delaney A12 (< 0.5 favours a)")
    print(
        format_table(
            ["a", "b", "U", "p", "p Holm", "A12", "effect", better_label(measure)],
            [
                [p["a"], p["b"], p["u"], p["p_value"], p["p_holm"], p["a12"], p["magnitude"]]
                + [p["better"]]
                for p in result["pairs"]
            ],
        )
    )
    return 0


def _cmd_list(args: argparse.Namespace) -> int:
    page = _call(
        args,
        lambda c: c.get(
            "/studies",
            status=args.status,
            structure=args.structure,
            optimizer=args.optimizer,
            limit=args.limit,
        ),
    )
    if args.json:
        emit_json(page)
        return 0
    rows = [
        [s["id"], s["name"], s["status"], s["structure"], s["optimizer"], s["n_runs"]]
        + [s["max_evals"], s["progress"]["fraction"], *_best_columns(s["summary"])]
        for s in page["items"]
    ]
    headers = ["id", "name", "status", "structure", "optimizer", "runs", "max_evals", "done"]
    print(format_table([*headers, "best J", "best hypervolume"], rows))
    return 0


def _best_columns(summary: dict[str, Any] | None) -> list[float | None]:
    """A listed study's best J, or its best hypervolume (multi-objective): one of the two."""
    summary = summary or {}
    best = summary.get("best")
    return [None, best] if summary.get("measure") == "hypervolume" else [best, None]


def _cmd_cancel(args: argparse.Namespace) -> int:
    study = _call(args, lambda c: c.cancel(args.study_id))
    return _output(args, study, lambda s: print(_study_line(s)))


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--server",
        default=os.environ.get("DRIVETUNE_SERVER", DEFAULT_SERVER),
        help=f"API base URL (default DRIVETUNE_SERVER or {DEFAULT_SERVER})",
    )
    parser.add_argument(
        "--token",
        default=os.environ.get("DRIVETUNE_API_TOKEN") or None,
        help="bearer token for writes (default DRIVETUNE_API_TOKEN)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON")


_EXIT = "(exit 0 if it succeeded, 1 if it failed or was cancelled)"
"""How a followed study's end is told to a script (``watch``, ``submit --watch``)."""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Attach ``study`` and its subcommands."""
    study = subparsers.add_parser("study", help="submit, watch and compare studies on a server")
    commands = study.add_subparsers(dest="study_command", required=True, parser_class=type(study))

    p = commands.add_parser(
        "submit",
        help="submit a study",
        description="Submit a study to a server. For the best gains use --optimizer auto (the "
        "recommended tuner: CMA-ES, then a bound-constrained L-BFGS-B polish); bioa, the "
        "paper's algorithm, is the default.",
    )
    p.add_argument("--spec", help="JSON file with the whole study spec")
    p.add_argument("--structure", type=int, choices=STRUCTURES)
    p.add_argument(
        "--optimizer",
        help="optimiser name (default bioa, the paper's); auto gives the best gains",
    )
    add_config_argument(p)
    p.add_argument("--max-evals", "--budget", type=_positive, help="evaluation budget per run")
    p.add_argument("--runs", type=_positive, help="independent runs (default 12)")
    p.add_argument("--seed", type=int, help="the study's seed (default 0)")
    p.add_argument("--name")
    p.add_argument("--idempotency-key", help="retrying with the same key returns the same study")
    p.add_argument("--watch", action="store_true", help=f"follow the study until it ends {_EXIT}")
    _common(p)
    p.set_defaults(handler=_cmd_submit)

    for name, handler, text in (
        ("show", _cmd_show, "show a study"),
        ("watch", _cmd_watch, f"follow a study's progress until it ends {_EXIT}"),
        ("runs", _cmd_runs, "list a study's runs (Table 1 layout)"),
        ("cancel", _cmd_cancel, "cancel a study"),
    ):
        p = commands.add_parser(name, help=text)
        p.add_argument("study_id", type=_positive)
        _common(p)
        p.set_defaults(handler=handler)

    p = commands.add_parser("list", help="list studies, newest first")
    p.add_argument("--status", choices=tuple(s.value for s in StudyStatus))
    p.add_argument("--structure", type=int, choices=STRUCTURES)
    p.add_argument("--optimizer")
    p.add_argument("--limit", type=_positive, default=50)
    _common(p)
    p.set_defaults(handler=_cmd_list)

    p = commands.add_parser("leaderboard", help="best runs across studies of one problem")
    p.add_argument("--structure", type=int, choices=STRUCTURES, required=True)
    p.add_argument("--problem", help="problem hash (default: the paper's problem)")
    p.add_argument("--optimizer")
    p.add_argument("--limit", type=_positive, default=20)
    _common(p)
    p.set_defaults(handler=_cmd_leaderboard)

    p = commands.add_parser(
        "front",
        help="a multi-objective study's Pareto front, its recommended point and the best J "
        "within a worst case",
    )
    p.add_argument("study_id", type=_positive)
    p.add_argument(
        "--within",
        type=finite_number,
        help="also the best nominal J whose worst case (aggregate) is at most this",
    )
    _common(p)
    p.set_defaults(handler=_cmd_front)

    p = commands.add_parser("compare", help="statistics and tests between studies")
    p.add_argument("study_ids", type=_positive, nargs="+")
    p.add_argument("--tolerance", type=float, default=0.01, help="relative success band")
    _common(p)
    p.set_defaults(handler=_cmd_compare)
