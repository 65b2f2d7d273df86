"""``drivetune export``: the tuned controller as JSON, C99, Python or an FMI 2.0 FMU, optionally
verified.

The gains come from the command line (``--structure S --gains …``, on the structure's default
problem) or from a stored run (``--study ID [--run N] [--db URL]``, on its study's problem; the
preferred run unless ``--run`` names another, numbered from 1 as in Table 1). ``--verify`` runs
the exported implementation in closed loop with the engine's exact plant and compares it with
the engine's own loop, without and with measurement noise (:mod:`drivetune.export.verify`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drivetune.cli import CliError
from drivetune.cli.arguments import integer_in
from drivetune.cli.engine_cmds import check_loop_options, parse_gains
from drivetune.engine.parameters import STRUCTURES
from drivetune.export import (
    FORMATS,
    REALS,
    ControllerDescription,
    checked_by,
    render,
    write_files,
)

#: The noise of the second verification scenario (σ on the measured ω1, p.u.; seed 0).
VERIFY_NOISE = 0.002

_positive = integer_in(1)


def _seconds(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None


def _from_gains(args: argparse.Namespace) -> ControllerDescription:
    from drivetune.engine import Observer, Problem
    from drivetune.export import describe_controller

    if args.gains is None:
        raise CliError("--gains: required with --structure")
    if args.run is not None or args.db is not None:
        raise CliError("--run/--db: only with --study")
    problem = Problem(
        structure=args.structure,
        observer=Observer(omega=args.observer_omega),
        delay=args.delay,
    )
    return describe_controller(
        args.structure, parse_gains(args.gains), problem=problem, Ts=args.ts, observer=args.observer
    )


def _from_study(args: argparse.Namespace) -> ControllerDescription:
    from drivetune.jobs.db import make_engine, read_session
    from drivetune.jobs.errors import RunNotFound, StudyNotFound
    from drivetune.jobs.stored_controllers import (
        RunNotFinished,
        run_controller,
        study_run_by_number,
    )

    if args.gains is not None or args.delay is not None or args.observer_omega is not None:
        raise CliError("--gains/--delay/--observer-omega: not with --study (its problem decides)")
    engine = make_engine(args.db, create=False)
    try:
        with read_session(engine) as session:
            try:
                study, run = study_run_by_number(session, args.study, args.run)
                return run_controller(study, run, Ts=args.ts, observer=args.observer)
            except (StudyNotFound, RunNotFound, RunNotFinished) as exc:
                raise CliError(f"--study: {exc}") from None
    finally:
        engine.dispose()


def controller_from_args(args: argparse.Namespace) -> ControllerDescription:
    """The controller the arguments of :func:`add_controller_arguments` name."""
    if (args.study is None) == (args.structure is None):
        raise CliError("give either --study ID or --structure S with --gains")
    if args.structure is not None:
        check_loop_options(args.structure, args)
        if args.delay is None:
            args.delay = "lag"
        if args.observer_omega is None:
            args.observer_omega = 90.0
        description = _from_gains(args)
    else:
        description = _from_study(args)
    if description.warning is not None:
        sys.stderr.write(f"drivetune {args.command}: warning: {description.warning}\n")
    return description


def _cmd_export(args: argparse.Namespace) -> int:
    if args.real is not None and args.format != "c":  # as the HTTP route (422)
        raise CliError("--float: only with --format c (the other exports are in double)")
    args.real = args.real or "double"
    description = controller_from_args(args)
    files = render(description, args.format, args.real)
    out = Path(args.out)
    try:
        for path in write_files(out, files, args.format):
            print(path)
    except OSError as exc:
        raise CliError(f"--out: cannot write to {out}: {exc.strerror}") from None
    if not args.verify:
        return 0
    return _verify(description, args)


def _verify(description: ControllerDescription, args: argparse.Namespace) -> int:
    from drivetune.export.verify import VerificationError, verify

    implementations = checked_by(args.format, args.real)
    passed = True
    for noise in (0.0, VERIFY_NOISE):
        try:
            result = verify(description, implementations=implementations, noise_sigma=noise)
        except VerificationError as exc:
            raise CliError(" ".join(str(exc).split())) from None
        print(f"verify, measurement noise sigma = {noise:g} p.u.:")
        for line in result.lines():
            print(f"  {line}")
        passed = passed and result.passed
    print("verification passed" if passed else "verification FAILED")
    return 0 if passed else 1


def add_controller_arguments(p: argparse.ArgumentParser) -> None:
    """The gains (``--structure --gains`` or ``--study [--run]``), ``--ts`` and ``--observer``."""
    p.add_argument("--structure", type=int, choices=STRUCTURES, help="with --gains")
    p.add_argument("--gains", help="e.g. kp=30,ki=155.1082,k1=0.1748,k4=0.00057")
    p.add_argument(
        "--delay",
        choices=("lag", "transport"),
        help="with --gains: Structure 3's F(s), first-order lag (default) or transport delay",
    )
    p.add_argument(
        "--observer-omega", type=float, help="with --gains: observer bandwidth (1/s, default 90)"
    )
    p.add_argument("--study", type=_positive, help="a stored study's id")
    p.add_argument(
        "--run",
        type=_positive,
        help="the study's run number, from 1 as in Table 1 (default: the preferred run)",
    )
    p.add_argument("--db", help="database URL (default DRIVETUNE_DATABASE_URL)")
    p.add_argument(
        "--ts", type=_seconds, help="the drive's sample time in s (default: the problem's)"
    )
    p.add_argument(
        "--observer",
        choices=("zoh", "euler"),
        help="observer discretisation (default: the problem's, exact ZOH unless it says Euler)",
    )


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Attach ``export``."""
    p = subparsers.add_parser(
        "export", help="the tuned controller and observer as JSON, C99, Python or an FMU"
    )
    add_controller_arguments(p)
    p.add_argument("--format", choices=FORMATS, required=True)
    p.add_argument(
        "--float",
        dest="real",
        choices=REALS,
        help="C arithmetic, with --format c (default double)",
    )
    p.add_argument("--out", default=".", help="output directory (default: the current one)")
    p.add_argument(
        "--verify",
        action="store_true",
        help="run the export in closed loop and compare it with the engine (c: the compiled "
        "C at --float; fmu: its sources built by fmpy and co-simulated; json, python: the "
        "Python reference of the same coefficients)",
    )
    p.set_defaults(handler=_cmd_export)
