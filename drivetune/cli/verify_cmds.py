"""``drivetune verify --plant-fmu plant.fmu``: the exported controller with the user's plant FMU.

The controller is named as for ``drivetune export`` (``--structure S --gains …`` or ``--study
ID [--run N]``); the plant FMU is stepped through fmpy with the exported controller in the loop
and the engine's prediction for the same gains runs beside it
(:func:`drivetune.export.plant_fmu.verify_plant_fmu`). Prints the paper's metrics of both, the
torque limit and the largest differences; ``--csv FILE`` writes both responses; with
``--tolerance`` the exit code is 1 when a difference exceeds it.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from drivetune.cli import CliError
from drivetune.cli.arguments import non_negative_number, positive_number
from drivetune.cli.export_cmds import add_controller_arguments, controller_from_args


def _parameter(text: str) -> tuple[str, float]:
    name, sep, value = (s.strip() for s in text.partition("="))
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not sep or not name or not math.isfinite(number):
        raise argparse.ArgumentTypeError(f"expected NAME=NUMBER, got {text!r}")
    return name, number


def _cmd_verify(args: argparse.Namespace) -> int:
    from drivetune.export.plant_fmu import PlantVariables, verify_plant_fmu
    from drivetune.export.verify import VerificationError

    description = controller_from_args(args)
    variables = PlantVariables.parse(args.plant_vars)
    try:
        result = verify_plant_fmu(
            description,
            Path(args.plant_fmu),
            t2_scale=args.t2_scale,
            variables=variables,
            parameters=dict(args.plant_param or []),
            controller=args.controller,
            noise_sigma=args.noise,
            noise_seed=args.noise_seed,
        )
    except VerificationError as exc:
        raise CliError(f"--plant-fmu: {' '.join(str(exc).split())}") from None
    for line in result.lines():
        print(line)
    if args.csv:
        try:
            Path(args.csv).write_text(result.to_csv())
        except OSError as exc:
            raise CliError(f"--csv: cannot write {args.csv}: {exc.strerror}") from None
        print(f"responses: {args.csv}")
    if args.tolerance is None:
        return 0
    worst = max(result.max_abs.values())
    within = math.isfinite(worst) and worst <= args.tolerance
    print(f"{'within' if within else 'OUTSIDE'} the tolerance {args.tolerance:g} p.u.")
    return 0 if within else 1


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Attach ``verify``."""
    p = subparsers.add_parser(
        "verify",
        help="the exported controller in closed loop with a plant FMU, next to the engine",
    )
    p.add_argument("--plant-fmu", required=True, help="an FMI 2.0 co-simulation FMU of the plant")
    add_controller_arguments(p)
    p.add_argument(
        "--plant-vars",
        default="",
        help="the FMU's variable names, e.g. me=tau,w1=speed (roles me, mL, w1, w2, ms; "
        "default the role names)",
    )
    p.add_argument(
        "--plant-param",
        type=_parameter,
        action="append",
        help="a Real parameter of the FMU set before initialisation, NAME=VALUE (repeatable)",
    )
    p.add_argument(
        "--controller",
        choices=("python", "c", "fmu"),
        default="python",
        help="the export in the loop (default python; c and fmu compile it)",
    )
    p.add_argument(
        "--t2-scale",
        type=positive_number,
        default=1.0,
        help="the inertia of the engine's prediction, T2 = scale*T2n (default 1)",
    )
    p.add_argument(
        "--noise", type=non_negative_number, default=0.0, help="noise sigma on w1 (p.u.)"
    )
    p.add_argument("--noise-seed", type=int, default=0, help="the noise's seed (default 0)")
    p.add_argument("--csv", help="write both responses to this CSV file")
    p.add_argument(
        "--tolerance",
        type=non_negative_number,
        help="exit 1 when |plant FMU - engine| exceeds this (p.u.) anywhere",
    )
    p.set_defaults(handler=_cmd_verify)
