"""Engine subcommands: ``simulate``, ``objective``, ``gains``, ``poles``, ``observer``, ``paper``.

Cheap synchronous analysis straight on the engine (no database). Every command prints a readable
table, or JSON with ``--json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math
import sys
from typing import Any

import numpy as np

from drivetune.cli.arguments import engine_field, finite_number, integer_in
from drivetune.cli.candidates import score_candidates
from drivetune.cli.output import ScoresJsonWriter, emit_json, format_table
from drivetune.cli.problem_file import add_problem_argument, structure_of
from drivetune.engine import (
    GAIN_NAMES,
    EngineError,
    Observer,
    Problem,
    evaluate_gains,
    gains_vector,
    metrics_by_inertia,
    observer_tradeoff,
    pole_placement_gains,
    stability_sweep,
)
from drivetune.engine.paper import SELECTED_RUN, TABLE1
from drivetune.engine.parameters import STRUCTURES, STRUCTURES_TEXT, idle_loop_option
from drivetune.jobs.thread_limit import MAX_ENGINE_THREADS
from drivetune.jobs.threads import engine_threads

log = logging.getLogger(__name__)


class _Error(ValueError):
    pass


def parse_gains(text: str) -> dict[str, float]:
    """Parse ``kp=30,ki=155.1`` into a mapping; a malformed item or number raises naming it."""
    gains: dict[str, float] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise _Error(f"--gains: expected name=value, got {item!r}")
        if name in gains:
            raise _Error(f"{name}: given twice")
        try:
            number = float(value)
        except ValueError:
            raise _Error(f"{name}: not a number: {value.strip()!r}") from None
        if not math.isfinite(number):
            raise _Error(f"{name}: must be finite, got {value.strip()!r}")
        gains[name] = number
    if not gains:
        raise _Error("--gains: no gains given")
    return gains


def _structure(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be {STRUCTURES_TEXT}, got {text!r}") from None
    if value not in STRUCTURES:
        raise argparse.ArgumentTypeError(f"must be {STRUCTURES_TEXT}, got {text!r}")
    return value


def check_loop_options(structure: int, args: argparse.Namespace) -> None:
    """Refuse a loop option that would do nothing: ``--delay`` (Structure 3's F(s)) on another
    structure, ``--observer-omega`` where ``--ideal-feedback`` runs no observer."""
    idle = idle_loop_option(
        structure,
        delay=args.delay,
        ideal_feedback=getattr(args, "ideal_feedback", False),
        observer_given=args.observer_omega is not None,
    )
    if idle is not None:
        option, why = idle
        raise _Error(f"{_LOOP_OPTIONS[option]}: {why}")


_LOOP_OPTIONS = {"delay": "--delay", "observer": "--observer-omega"}
"""The options of :func:`~drivetune.engine.parameters.idle_loop_option`'s answers."""


def _loop_arguments(parser: argparse.ArgumentParser, *, with_problem: bool = False) -> None:
    """Loop options, None when not given (:func:`check_loop_options`); ``with_problem``: they
    override ``--problem``'s."""
    overrides = " (overrides --problem)" if with_problem else ""
    parser.add_argument(
        "--delay",
        choices=("lag", "transport"),
        help="Structure 3's F(s): first-order lag (default) or transport delay" + overrides,
    )
    parser.add_argument(
        "--ideal-feedback",
        action="store_true",
        help="feed true torsional-torque derivatives instead of the observer's" + overrides,
    )
    parser.add_argument(
        "--observer-omega",
        type=finite_number,
        help="observer bandwidth ωo (1/s, default 90)" + overrides,
    )
    parser.add_argument("--json", action="store_true", help="print JSON")
    if with_problem:
        add_problem_argument(parser)


def _rounded(values: np.ndarray) -> list[float]:
    return [float(v) for v in values]


_SCENARIO_FLAGS = {
    "t_end": "horizon",
    "wref": "wref",
    "load": "load",
    "load_time": "load_time",
    "noise": "noise_sigma",
    "seed": "noise_seed",
}
"""``simulate``'s scenario options and the :class:`Scenario` fields they set."""


def _cmd_simulate(args: argparse.Namespace) -> int:
    problem = _problem(args)
    given = {
        field: getattr(args, flag)
        for flag, field in _SCENARIO_FLAGS.items()
        if getattr(args, flag) is not None
    }
    scenario = dataclasses.replace(problem.scenario, **given)
    if args.load_time is not None:  # asked for a load step that would never act
        scenario.refuse_idle_load_step("--load-time")
    elif scenario.load != 0.0 and not scenario.load_step_in_horizon:  # a horizon cut short
        log.info(
            "the load step at %g s is after the horizon %g s: this response has no load step",
            scenario.load_time, scenario.horizon,
        )  # fmt: skip
    response = problem.simulate(
        parse_gains(args.gains), t2_scales=(args.t2_scale,), scenario=scenario
    )
    metrics = metrics_by_inertia(response, ("response",))["response"]
    if args.json:
        emit_json(
            {
                "structure": problem.structure,
                "gains": response.gains,
                "t2_scale": args.t2_scale,
                "t": _rounded(response.t),
                "omega_motor": _rounded(response.omega_motor[0]),
                "omega_load": _rounded(response.omega_load[0]),
                "torque_motor": _rounded(response.torque_motor[0]),
                "torque_shaft": _rounded(response.torque_shaft[0]),
                "torque_shaft_estimate": _rounded(response.torque_shaft_estimate[0]),
                "metrics": metrics,
            }
        )
        return 0
    print(f"Structure {problem.structure}, T2 = {args.t2_scale:g}·T2n, ωr = {scenario.wref:g} p.u.")
    print(format_table(["metric", "value"], [[k, v] for k, v in metrics.items()]))
    return 0


def _problem(args: argparse.Namespace) -> Problem:
    """The problem of ``--structure`` or ``--problem``, with the loop options given overriding."""
    structure, data = structure_of(args)
    problem = Problem.from_dict(data) if data is not None else Problem(structure=structure)
    check_loop_options(problem.structure, args)
    if problem.ideal_feedback and args.observer_omega is not None:
        raise _Error("--observer-omega: the problem has ideal_feedback, so no observer runs")
    changes: dict[str, Any] = {}
    if args.observer_omega is not None:
        changes["observer"] = dataclasses.replace(problem.observer, omega=args.observer_omega)
    if args.delay is not None:
        changes["delay"] = args.delay
    if args.ideal_feedback:
        changes["ideal_feedback"] = True
    return problem.with_changes(**changes) if changes else problem


def _cmd_objective(args: argparse.Namespace) -> int:
    if (args.gains is None) == (args.candidates is None):
        raise _Error("give exactly one of --gains or --candidates")
    problem = _problem(args)
    if args.gains is not None:
        scored = problem.evaluate(gains_vector(problem.structure, parse_gains(args.gains))[None, :])
        J, stable = float(scored.J[0]), bool(scored.stable[0])
        if args.json:
            emit_json({"J": J, "stable": stable})
        else:
            print(f"J = {J:.6f}  stable = {stable}")
        return 0
    threads = args.threads if args.threads is not None else engine_threads()
    batches = score_candidates(problem, args.candidates, threads)
    if args.json:
        writer = ScoresJsonWriter()
        for scores in batches:
            writer.write(scores.J, scores.stable)
        writer.close()
        return 0
    every = list(batches)
    pairs = zip(
        np.concatenate([b.J for b in every]).tolist(),
        np.concatenate([b.stable for b in every]).tolist(),
        strict=True,
    )
    rows = [[i + 1, j, s] for i, (j, s) in enumerate(pairs)]
    print(format_table(["row", "J", "stable"], rows))
    return 0


def _cmd_gains(args: argparse.Namespace) -> int:
    gains = pole_placement_gains(args.structure, args.omega, args.xi, t2_scale=args.t2_scale)
    if args.json:
        emit_json({"structure": args.structure, "omega": args.omega, "xi": args.xi, "gains": gains})
    else:
        print(
            f"Pole placement, Structure {args.structure}, "
            f"ωrf = {args.omega:g} 1/s, ξr = {args.xi:g}"
        )
        print(format_table(["gain", "value"], [[k, v] for k, v in gains.items()]))
    return 0


def _cmd_poles(args: argparse.Namespace) -> int:
    if args.steps < 1:
        raise _Error(f"--steps: must be at least 1, got {args.steps}")
    if args.t2_from <= 0 or args.t2_to <= 0:
        raise _Error("--t2-from/--t2-to: must be > 0")
    check_loop_options(args.structure, args)
    scales = tuple(float(s) for s in np.linspace(args.t2_from, args.t2_to, args.steps))
    sweep = stability_sweep(
        args.structure,
        parse_gains(args.gains),
        t2_scales=scales,
        observer=Observer(omega=90.0 if args.observer_omega is None else args.observer_omega),
        delay=args.delay or "lag",
        ideal_feedback=args.ideal_feedback,
    )
    if args.json:
        emit_json(sweep.to_dict())
        return 0
    rows = []
    for index, scale in enumerate(sweep.t2_scales):
        poles = " ".join(f"{re:.2f}{im:+.2f}j" for re, im in sweep.reduced.poles[index])
        rows.append(
            [
                scale,
                poles,
                sweep.full_loop.max_abs_eigenvalue[index],
                sweep.full_loop.min_damping[index],
                sweep.full_loop.stable[index],
            ]
        )
    print(
        format_table(
            ["T2/T2n", "reduced poles (eq. 6/7)", "max |z| full loop", "min damping", "stable"],
            rows,
        )
    )
    return 0


def _cmd_observer(args: argparse.Namespace) -> int:
    if args.steps < 1:
        raise _Error(f"--steps: must be at least 1, got {args.steps}")
    if args.omega_from <= 0 or args.omega_to <= 0:
        raise _Error("--omega-from/--omega-to: must be > 0")
    rows = observer_tradeoff(
        np.linspace(args.omega_from, args.omega_to, args.steps),
        rng=np.random.default_rng(args.seed),
        noise_sigma=args.noise,
    )
    if args.json:
        emit_json(rows)
    else:
        print(
            format_table(
                ["ωo (1/s)", "settling time (s)", "RMS error of m̂s"],
                [[r["omega"], r["settling_time"], r["rms_error"]] for r in rows],
            )
        )
    return 0


def paper_report() -> dict[str, Any]:
    """The paper's evaluation: Table 1's gains under eq. (23), their metrics and stability."""
    report: dict[str, Any] = {"pole_placement": {}, "table1": {}}
    for structure in (1, 3):
        report["pole_placement"][structure] = pole_placement_gains(structure, 30.0, 0.7)
        problem = Problem(structure=structure)
        rows = []
        for run, gains in enumerate(TABLE1[structure], start=1):
            evaluation = evaluate_gains(problem, [gains[n] for n in problem.gain_names]).to_dict()
            rows.append(
                {
                    "run": run,
                    **{k: evaluation[k] for k in ("gains", "J", "stable", "metrics")},
                    "stability": {k: evaluation["stability"][k] for k in ("stable", "min_damping")},
                }
            )
        report["table1"][structure] = rows
    return report


def _cmd_paper(args: argparse.Namespace) -> int:
    report = paper_report()
    if args.json:
        emit_json(report)
        return 0
    for structure, rows in report["table1"].items():
        names = GAIN_NAMES[structure]
        print(
            f"\nTable 1, Structure {structure}: the paper's 12 BiOA runs under eq. (23)"
            f" (run {SELECTED_RUN} was the paper's choice)"
        )
        table = []
        for row in rows:
            m1, m5 = row["metrics"]["T2n"], row["metrics"]["5T2n"]
            table.append(
                [
                    row["run"],
                    *(row["gains"][n] for n in names),
                    row["J"],
                    m1["rmse_track"],
                    m1["itae_track"],
                    m5["rmse_track"],
                    row["stability"]["min_damping"],
                    row["stability"]["stable"],
                ]
            )
        print(
            format_table(
                ["run", *names, "J", "RMSE T2n", "ITAE T2n", "RMSE 5T2n", "min ζ", "stable"], table
            )
        )
    print("\nPole placement at ωrf = 30 1/s, ξr = 0.7 (eqs. 9-16):")
    for structure, gains in report["pole_placement"].items():
        print(f"  Structure {structure}: " + ", ".join(f"{k} = {v:.6g}" for k, v in gains.items()))
    return 0


_STRUCTURE_HELP = f"control structure {STRUCTURES_TEXT} (needed unless --problem gives it)"


def grid_axis(text: str) -> tuple[float, ...]:
    """Parse ``low:high:count`` (``count`` ≥ 1 evenly spaced values) or one number."""
    parts = text.split(":")
    try:
        if len(parts) == 1:
            values: tuple[float, ...] = (float(parts[0]),)
        elif len(parts) == 3 and parts[2].strip().isdigit() and 1 <= int(parts[2]) <= 100:
            low, high, count = float(parts[0]), float(parts[1]), int(parts[2])
            values = tuple(float(v) for v in np.linspace(low, high, count))
        else:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected low:high:count (count 1 to 100) or a number, got {text!r}"
        ) from None
    if not all(math.isfinite(v) and v > 0.0 for v in values):
        raise argparse.ArgumentTypeError(f"values must be finite and > 0, got {text!r}")
    return values


def _cmd_robustness(args: argparse.Namespace) -> int:
    from drivetune.engine.robustness import robustness_map

    problem = _problem(args)
    gains = gains_vector(problem.structure, parse_gains(args.gains))
    try:
        mapped = robustness_map(problem, gains, args.inertia, args.tc)
    except EngineError as exc:
        if exc.field != "tc":
            raise
        raise _Error(f"--tc: {exc.detail}") from None
    if args.json:
        emit_json(mapped.to_dict())
        return 0
    names = list(mapped.limits)
    rows = []
    for i, inertia in enumerate(mapped.inertia):
        for j, factor in enumerate(mapped.tc_factor):
            row: list[Any] = [
                inertia, factor, float(mapped.J[i, j]), bool(mapped.stable[i, j]),
                bool(mapped.feasible[i, j]),
            ]  # fmt: skip
            for name in names:
                value = float(mapped.limits[name][i, j])
                row.append(f"{value:.4g}{' !' if mapped.broken(name)[i, j] else ''}")
            rows.append(row)
    print(
        f"Structure {problem.structure}, J per plant and every limit over inertia × Tc "
        f"(! breaks the problem's limit)"
    )
    print(format_table(["inertia", "Tc factor", "J", "stable", "feasible", *names], rows))
    return 0


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Attach the engine subcommands."""
    # one function: argparse wiring, a block a subcommand in the order they are added
    p = subparsers.add_parser(
        "simulate",
        help="one closed-loop response for given gains",
        description="One closed-loop response for given gains, on the paper's drive or on the "
        "drive of --problem FILE.json; the scenario options given override its scenario.",
    )
    p.add_argument("--structure", type=_structure, help=_STRUCTURE_HELP)
    p.add_argument("--gains", required=True, help="e.g. kp=30,ki=155.1082,k1=0.1748,k4=0.00057")
    p.add_argument("--wref", type=finite_number, help="reference speed step (p.u., default 1)")
    p.add_argument(
        "--t2-scale", type=finite_number, default=1.0, help="load inertia as a multiple of T2n"
    )
    p.add_argument("--load", type=finite_number, help="load torque step (p.u., default 1)")
    p.add_argument("--load-time", type=finite_number, help="time of the load step (s, default 1)")
    p.add_argument(
        "--noise", type=finite_number, help="σ of Gaussian noise on measured ω1 (p.u., default 0)"
    )
    p.add_argument("--seed", type=integer_in(0), help="noise seed (default 0)")
    p.add_argument("--t-end", type=finite_number, help="horizon (s, default 2)")
    _loop_arguments(p, with_problem=True)
    p.set_defaults(handler=_cmd_simulate, fast_exit=True)

    p = subparsers.add_parser(
        "robustness",
        help="J and every limit of given gains over an inertia × Tc grid",
        description="The robustness map of one gain set (issue 21): its per-plant score "
        "0.8·(mean|ωr − ω2| + mean|ω1 − ω2|) + 0.2·mean|me − mL|, stability and every limit "
        "(peak |me|, |ms|, overshoot, settling, time at the limit, minimum damping) at each "
        "load inertia × shaft Tc factor, on the drive of --problem FILE.json (its limits mark "
        "failures).",
    )
    p.add_argument("--structure", type=_structure, help=_STRUCTURE_HELP)
    p.add_argument("--gains", required=True, help="e.g. kp=30,ki=155.1082,k1=0.1748,k4=0.00057")
    p.add_argument(
        "--inertia", type=grid_axis, default=(1.0, 3.0, 6.0, 10.0),
        help="load inertias (multiples of T2n) as low:high:count, default 1,3,6,10",
    )  # fmt: skip
    p.add_argument(
        "--tc", type=grid_axis,
        help="shaft Tc factors (of the problem's Tc) as low:high:count, default 0.5,1,2 "
        "(1 alone with --ideal-feedback, whose map is over inertia alone)",
    )  # fmt: skip
    _loop_arguments(p, with_problem=True)
    p.set_defaults(handler=_cmd_robustness, fast_exit=True)

    p = subparsers.add_parser(
        "objective",
        help="score gains under eq. (23)",
        description="Score gains under eq. (23) on the paper's problem or on --problem FILE.json.",
    )
    p.add_argument("--structure", type=_structure, help=_STRUCTURE_HELP)
    p.add_argument("--gains", help="one gain set")
    p.add_argument(
        "--candidates", help="CSV file whose header names the gains; one row per candidate"
    )
    p.add_argument(
        "--threads",
        type=integer_in(1, MAX_ENGINE_THREADS),
        default=None,
        help="threads for --candidates (default: DRIVETUNE_ENGINE_THREADS, else all cores)",
    )
    _loop_arguments(p, with_problem=True)
    p.set_defaults(handler=_cmd_objective, fast_exit=True)

    p = subparsers.add_parser("gains", help="pole-placement gains (eqs. 9-16)")
    p.add_argument("--structure", type=_structure, required=True)
    p.add_argument("--omega", type=finite_number, default=30.0, help="ωrf (1/s)")
    p.add_argument("--xi", type=finite_number, default=0.7, help="ξr")
    p.add_argument("--t2-scale", type=finite_number, default=1.0)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=_cmd_gains, fast_exit=True)

    p = subparsers.add_parser(
        "poles", help="reduced poles and full-loop eigenvalues over a T2 sweep"
    )
    p.add_argument("--structure", type=_structure, required=True)
    p.add_argument("--gains", required=True)
    p.add_argument("--t2-from", type=finite_number, default=1.0)
    p.add_argument("--t2-to", type=finite_number, default=5.0)
    p.add_argument("--steps", type=int, default=9)
    _loop_arguments(p)
    p.set_defaults(handler=_cmd_poles, fast_exit=True)

    p = subparsers.add_parser("observer", help="observer settling time vs noise over ωo (Fig. 6d)")
    p.add_argument("--omega-from", type=finite_number, default=30.0)
    p.add_argument("--omega-to", type=finite_number, default=300.0)
    p.add_argument("--steps", type=int, default=10)
    p.add_argument(
        "--noise",
        type=engine_field("scenario.noise_sigma"),
        default=0.02,
        help="σ of the speed-measurement noise (p.u.)",
    )
    p.add_argument("--seed", type=integer_in(0), default=0)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=_cmd_observer, fast_exit=True)

    p = subparsers.add_parser("paper", help="the paper's evaluation: Table 1 under eq. (23)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=_cmd_paper, fast_exit=True)


if __name__ == "__main__":  # pragma: no cover
    sys.exit("use the drivetune command")
