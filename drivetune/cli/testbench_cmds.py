"""``drivetune bench-study create|status`` and ``drivetune testbench``: bench studies from the
terminal, and the simulated bench as a bench client."""

from __future__ import annotations

import argparse
import logging
import sys
from typing import Any

from drivetune.cli import CliError
from drivetune.cli.arguments import integer_in, json_object_file, positive_number
from drivetune.cli.output import emit_json
from drivetune.cli.study_cmds import _call, _common
from drivetune.engine.parameters import STRUCTURES

_positive = integer_in(1)


def _create_body(args: argparse.Namespace) -> dict[str, Any]:
    if args.spec is not None:
        body = json_object_file("--spec", args.spec)
        return body
    if args.structure is None or args.torque_peak is None or args.shaft_torque_peak is None:
        raise CliError("give --spec FILE, or --structure, --torque-peak and --shaft-torque-peak")
    return {
        "problem": {"structure": args.structure},
        "experiment": {
            "Ts": args.ts,
            "horizon": args.horizon,
            "wref": args.wref,
            "load": args.load,
            "load_time": args.load_time,
        },
        "limits": {"torque_peak": args.torque_peak, "shaft_torque_peak": args.shaft_torque_peak},
        "max_experiments": args.max_experiments,
        "seed": args.seed,
    }


def _status_lines(study: dict[str, Any]) -> list[str]:
    lines = [
        f"bench study {study['id']} {study['status']}: {study['reason'] or ''}".rstrip(),
        f"experiments {study['experiments_used']}/{study['max_experiments']}, refused by the "
        f"gate {study['refused']}, unsafe {study['unsafe']}",
    ]
    for trial in study["trials"]:
        measured = trial["measured"] or {}
        J = measured.get("J")
        lines.append(
            f"  {trial['number']:>3} {trial['kind']:<12} {trial['status']:<9} predicted J "
            f"{trial['predicted']['J']:.6g}, measured J "
            + (f"{J:.6g}" if J is not None else "-")
            + (f"  [{trial['refusal']}]" if trial["refusal"] else "")
        )
    best = study["recommendation"]
    if best:
        gains = ", ".join(f"{k} {v:.6g}" for k, v in best["gains"].items())
        lines.append(f"recommended (trial {best['trial_id']}, measured J {best['J']:.6g}): {gains}")
    return lines


def _cmd_create(args: argparse.Namespace) -> int:
    study = _call(args, lambda client: client.create_bench_study(_create_body(args)))
    if args.json:
        emit_json(study)
    else:
        print(
            f"bench study {study['id']} created; bench token (shown once): {study['bench_token']}"
        )
        model = study["model"]
        if model["J"] is None:  # a worker tunes the model after creation (docs/bench-studies.md)
            print(
                "model: a worker is tuning it; follow the study with drivetune bench-study "
                f"status {study['id']}"
            )
        else:
            print(f"model optimum: {model['gains']} (model J {model['J']:.6g})")
    return 0


def _cmd_status(args: argparse.Namespace) -> int:
    study = _call(args, lambda client: client.bench_study(args.study_id))
    if args.json:
        emit_json(study)
    else:
        print("\n".join(_status_lines(study)))
    return 0


def _cmd_testbench(args: argparse.Namespace) -> int:
    from drivetune.testbench import BenchDrive, TestbenchError
    from drivetune.testbench.client import BenchClient, BenchClientError

    logging.getLogger("httpx").setLevel(logging.WARNING)
    try:
        drive = BenchDrive.from_file(args.bench)
    except TestbenchError as exc:
        raise CliError(f"--bench: {exc}") from None

    def progress(line: str) -> None:
        print(line, flush=True)

    try:
        with BenchClient(
            args.server,
            args.study,
            args.token,
            drive,
            client_id=args.client_id,
            seed=args.seed,
        ) as client:
            trials = client.run(poll_seconds=args.poll_seconds, progress=progress)
    except BenchClientError as exc:
        raise CliError(str(exc)) from None
    sys.stdout.write(f"ran {len(trials)} trial(s)\n")
    return 0


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Attach ``bench-study`` (create, status) and ``testbench``."""
    group = subparsers.add_parser("bench-study", help="tune on a bench: create and follow a study")
    commands = group.add_subparsers(
        dest="bench_study_command", required=True, parser_class=type(group)
    )
    p = commands.add_parser("create", help="create a bench study (prints its bench token once)")
    p.add_argument("--spec", help="JSON file with the whole creation body")
    p.add_argument("--structure", type=int, choices=STRUCTURES)
    p.add_argument("--ts", type=float, default=0.5e-3, help="sample time (s), default 0.5 ms")
    p.add_argument("--horizon", type=float, default=2.0, help="experiment length (s)")
    p.add_argument("--wref", type=float, default=1.0, help="speed reference step (p.u.)")
    p.add_argument("--load", type=float, default=1.0, help="load torque step (p.u.)")
    p.add_argument("--load-time", type=float, default=1.0, help="load step instant (s)")
    p.add_argument("--torque-peak", type=float, help="limit on the peak |me| (p.u.)")
    p.add_argument("--shaft-torque-peak", type=float, help="limit on the peak |ms| (p.u.)")
    p.add_argument("--max-experiments", type=_positive, default=12)
    p.add_argument("--seed", type=int, default=0)
    _common(p)
    p.set_defaults(handler=_cmd_create)

    p = commands.add_parser("status", help="show a bench study and its trials")
    p.add_argument("study_id", type=_positive)
    _common(p)
    p.set_defaults(handler=_cmd_status)

    p = subparsers.add_parser(
        "testbench",
        help="run a bench study's trials on the simulated bench",
        description="A bench client: suggest, run the trial's exported controller on the "
        "simulated drive of --bench, report the traces, until the study is done.",
    )
    p.add_argument("--server", required=True, help="the service's base URL")
    p.add_argument("--study", type=_positive, required=True, help="bench study id")
    p.add_argument("--token", required=True, help="the study's bench token")
    p.add_argument("--bench", required=True, help="JSON file of the simulated drive")
    p.add_argument("--client-id", default="testbench", help="this bench's name in the leases")
    p.add_argument("--seed", type=integer_in(0), default=0, help="seed of the measurement noise")
    p.add_argument(
        "--poll-seconds",
        type=positive_number,
        default=1.0,
        help="wait between polls while the study computes (s, default 1)",
    )
    p.set_defaults(handler=_cmd_testbench)
