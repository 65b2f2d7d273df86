"""Jobs subcommands: ``worker``, ``migrate`` and ``tune``.

``tune`` runs a whole study and prints it in the layout of the paper's Table 1 (one row per run:
gains, J, evaluations) followed by best/median/worst/mean/std of J and the preferred run. Without
``--db`` it runs in this process; with ``--db`` it stores the study through the queue and runs it
with an in-process worker, so the result is in the database afterwards. The same seed gives the
same output either way.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable
from typing import Any

from pydantic import ValidationError
from sqlalchemy import select
from sqlalchemy.engine import make_url

from drivetune.cli import CliError
from drivetune.cli.arguments import add_config_argument, config_text, integer_in
from drivetune.cli.output import emit_json, format_table
from drivetune.cli.problem_file import add_problem_argument, structure_of
from drivetune.engine.parameters import STRUCTURES
from drivetune.jobs import migrate
from drivetune.jobs.db import make_engine, read_session
from drivetune.jobs.executors import EXECUTORS, load_dask
from drivetune.jobs.models import Run, Study, StudyStatus
from drivetune.jobs.progress_bar import StudyProgressBar
from drivetune.jobs.queue import JobQueue
from drivetune.jobs.runner import (
    ProgressLike,
    RunCallback,
    execute_run,
    run_study_in_process,
    warm_up,
)
from drivetune.jobs.settings import get_settings
from drivetune.jobs.signals import install_signal_handlers, restore_signal_handlers
from drivetune.jobs.spec import StudySpec, first_field_error, parse_spec
from drivetune.jobs.submission import (
    InvalidProblem,
    InvalidSubmission,
    Submission,
    validate_submission,
)
from drivetune.jobs.summary import StudySummary
from drivetune.jobs.supervisor import run_workers
from drivetune.jobs.tune_report import STATISTICS, TuneReport, tune_report
from drivetune.jobs.worker import (
    Worker,
)
from drivetune.optimizers import REGISTRY, parse_config_overrides

log = logging.getLogger(__name__)

DEFAULT_BUDGET = 5000
"""Evaluations per run of ``drivetune tune`` when ``--budget`` is not given."""

_positive = integer_in(1)
_non_negative = integer_in(0)


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Attach ``worker``, ``migrate`` and ``tune``."""
    p = subparsers.add_parser("worker", help="run workers on a study database")
    p.add_argument("--db", help="database URL (default DRIVETUNE_DATABASE_URL)")
    p.add_argument(
        "--concurrency",
        type=_positive,
        help="worker processes (default 1); with --executor dask, runs in flight "
        "(default: the cluster's threads)",
    )
    p.add_argument(
        "--exit-when-idle", action="store_true", help="stop once no run is queued or running"
    )
    p.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help="compute runs here (local) or on a Dask cluster (dask: pip install 'drivetune[dask]')",
    )
    p.add_argument(
        "--scheduler", help="Dask scheduler address for --executor dask, tcp://HOST:8786"
    )
    p.set_defaults(handler=_cmd_worker)

    p = subparsers.add_parser("migrate", help="create or upgrade the study database schema")
    p.add_argument("--db", help="database URL (default DRIVETUNE_DATABASE_URL)")
    p.set_defaults(handler=_cmd_migrate)

    p = subparsers.add_parser(
        "tune",
        help="run a tuning study and print Table 1",
        description="Run a tuning study in this process and print Table 1. For the best gains "
        "use --optimizer auto (the recommended tuner: CMA-ES, then a bound-constrained "
        "L-BFGS-B polish); bioa, the paper's algorithm, is the default.",
    )
    p.add_argument(
        "--structure",
        type=int,
        choices=STRUCTURES,
        help="control structure (needed unless --problem gives it)",
    )
    add_problem_argument(p)
    p.add_argument(
        "--optimizer",
        choices=tuple(REGISTRY),
        default="bioa",
        help="optimiser (default bioa, the paper's); auto gives the best gains",
    )
    p.add_argument("--runs", type=_positive, default=12, help="independent runs (default 12)")
    p.add_argument(
        "--budget",
        type=_positive,
        default=DEFAULT_BUDGET,
        help=f"objective evaluations per run (default {DEFAULT_BUDGET})",
    )
    p.add_argument("--seed", type=_non_negative, default=0, help="study seed (default 0)")
    add_config_argument(p)
    p.add_argument("--name", help="a label stored with the study")
    p.add_argument("--db", help="store the study in this database and run it through the queue")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=_cmd_tune)


def _cmd_worker(args: argparse.Namespace) -> int:
    url = args.db or get_settings().database_url
    if args.executor == "local":
        if args.scheduler:
            raise CliError("--scheduler: only used with --executor dask")
        if not migrate.upgrade_when_reachable_unless_signalled(url):
            return 0
        return run_workers(url, args.concurrency or 1, exit_when_idle=args.exit_when_idle)
    if not args.scheduler:
        raise CliError("--executor dask needs --scheduler tcp://HOST:8786")
    dask = load_dask()  # lazy: dask is imported only here
    if not migrate.upgrade_when_reachable_unless_signalled(url):
        return 0
    exit_code: int = dask.run_dask_workers(
        url, args.scheduler, args.concurrency, exit_when_idle=args.exit_when_idle
    )
    return exit_code


def _cmd_migrate(args: argparse.Namespace) -> int:
    url = args.db or get_settings().database_url
    migrate.upgrade(url)
    log.info("database at revision %s", migrate.head_revision())
    return 0


def tune_submission(args: argparse.Namespace) -> Submission:
    """Build and validate the study of ``drivetune tune`` from its arguments; the engine
    describes its problem once, in :func:`validate_submission`."""
    structure, problem = structure_of(args, describe=False)
    try:
        spec = _checked_spec(args, structure, problem)
        return validate_submission(spec, get_settings())
    except ValidationError as exc:  # a number beyond the service's limits: name the option
        raise CliError(_option_error(exc)) from None
    except InvalidProblem as exc:
        if args.problem is None:
            raise
        raise CliError(f"--problem: {args.problem}: {exc}") from None
    except InvalidSubmission as exc:  # e.g. a budget below one population
        option = _TUNE_OPTIONS.get(exc.field)
        if option is None:
            raise
        raise CliError(f"{option}: {exc.detail}") from None


_TUNE_OPTIONS = {
    "budget.max_evals": "--budget",
    "runs": "--runs",
    "seed": "--seed",
    "name": "--name",
    "optimizer.config": "--config",
}
"""The spec fields ``tune`` sets from its options, for naming the option a refusal is about."""


def _option_error(exc: ValidationError) -> str:
    """The first refusal of a spec built from ``tune``'s options, naming the option (the value
    is not echoed: it can be 10,000 characters long)."""
    first = first_field_error(exc)
    option = _TUNE_OPTIONS.get(first.field, first.field or "the study")
    more = f" (and {exc.error_count() - 1} more)" if exc.error_count() > 1 else ""
    return f"{option}: {first.detail}{more}"


def _checked_spec(args: argparse.Namespace, structure: int, problem: Any) -> StudySpec:
    return parse_spec(
        {
            "problem": problem if problem is not None else {"structure": structure},
            "optimizer": {
                "name": args.optimizer,
                "config": parse_config_overrides(config_text(args.config), args.optimizer),
            },
            "budget": {"max_evals": args.budget},
            "runs": args.runs,
            "seed": args.seed,
            "name": args.name,
        }
    )


def _cmd_tune(args: argparse.Namespace) -> int:
    if args.db:  # a URL that is no database URL: refused before the progress bar starts
        make_url(args.db)
    submission = tune_submission(args)
    spec = submission.spec
    with StudyProgressBar(spec) as bar:
        if args.db:
            report = _tune_through_queue(submission, args.db, bar.callback_for)
        else:
            result = run_study_in_process(spec, progress=bar.update, info=submission.info)
            report = tune_report(result.runs, result.summary)
    if args.json:
        emit_json(report.to_dict())
    else:
        sys.stdout.write(format_report(report) + "\n")
    return 0


def _tune_through_queue(
    submission: Submission, url: str, callback_for: Callable[[int], RunCallback]
) -> TuneReport:
    migrate.upgrade(url)
    engine = make_engine(url)
    try:
        queue = JobQueue(engine)
        study_id = queue.enqueue(submission.spec, info=submission.info).study_id
        log.info("study %d stored in %s", study_id, engine.url.render_as_string())

        def execute(spec_: Any, index: int, callback: RunCallback | None) -> Any:
            report = callback_for(index)

            def both(progress: ProgressLike) -> bool | None:
                report(progress)
                return callback(progress) if callback is not None else None

            return execute_run(spec_, index, both)

        worker = Worker(queue, execute=execute, study_ids=(study_id,))
        previous = install_signal_handlers(worker.request_stop)
        try:
            warm_up()
            worker.run(exit_when_idle=True)
        finally:
            restore_signal_handlers(previous)
        if worker.stop.is_set():
            raise KeyboardInterrupt
        return stored_report(engine, study_id)
    finally:
        engine.dispose()


def stored_report(engine: Any, study_id: int) -> TuneReport:
    """Read a stored study's runs and summary as the ``tune`` report."""
    with read_session(engine) as session:
        study = session.get(Study, study_id)
        if study is None:
            raise ValueError(f"study {study_id} does not exist")
        runs = session.execute(
            select(Run).where(Run.study_id == study_id).order_by(Run.index)
        ).scalars()
        if study.status != StudyStatus.SUCCEEDED:
            raise ValueError(f"study {study_id} ended {study.status}; see its runs' errors")
        return tune_report(runs, StudySummary.from_dict(study.summary or {}))


def format_report(report: TuneReport) -> str:
    """Render a study as the paper's Table 1 plus its J statistics and preferred run."""
    runs = report.runs
    names = list(runs[0].gains) if runs else []
    headers = ["run", *names, "J", "nfev"]
    rows = [[r.index + 1, *(r.gains[n] for n in names), r.J, r.nfev] for r in runs]
    summary = report.summary
    stats = format_table(
        ["statistic", summary.measure],
        [[key, summary.statistic(key)] for key in STATISTICS],
    )
    preferred = summary.preferred_run_index
    chosen = (
        f"preferred run: {preferred + 1} (rule {summary.selection.rule}, "
        f"tolerance {summary.selection.tolerance})"
        if preferred is not None
        else "preferred run: none"
    )
    return "\n\n".join([format_table(headers, rows), stats, chosen])
