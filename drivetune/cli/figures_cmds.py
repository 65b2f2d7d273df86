"""``drivetune figures``: the paper's figures for a stored study or for given gains."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import cast

from sqlalchemy import select
from sqlalchemy.orm import selectinload

from drivetune.cli import CliError
from drivetune.cli.engine_cmds import parse_gains
from drivetune.engine.parameters import STRUCTURES, measure_of
from drivetune.jobs.db import make_engine, read_session
from drivetune.jobs.models import Run, RunStatus, Study
from drivetune.reports.figures import RunFigureData, StudyFigureData, gain_figures, study_figures


def load_study_figure_data(db_url: str | None, study_id: int) -> StudyFigureData:
    """The succeeded runs of a stored study, with their histories."""
    engine = make_engine(db_url, create=False)
    try:
        with read_session(engine) as session:
            study = session.get(Study, study_id)
            if study is None:
                raise CliError(f"--study: no study {study_id} in the database")
            runs = session.scalars(
                select(Run)
                .where(Run.study_id == study_id, Run.status == RunStatus.SUCCEEDED.value)
                .options(selectinload(Run.history))
                .order_by(Run.index)
            ).all()
            return StudyFigureData(
                study_id=study.id,
                structure=study.structure,
                optimizer=study.optimizer,
                preferred_index=study.preferred_run_index,
                measure=measure_of(study.problem),
                runs=[
                    RunFigureData(
                        index=run.index,
                        gains=dict(run.gains or {}),
                        J=float(cast(float, run.J)),  # succeeded runs only
                        metrics=dict(run.metrics or {}),
                        history=[(h.iteration, h.nfev, h.best_f) for h in run.history],
                    )
                    for run in runs
                ],
            )
    finally:
        engine.dispose()


def _cmd_figures(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if (args.study is None) == (args.structure is None):
        raise CliError("give either --study ID or --structure S with --gains")
    if args.study is not None:
        study = load_study_figure_data(args.db, args.study)
        if not study.runs:
            raise CliError(f"--study: study {args.study} has no succeeded runs yet")
        paths = study_figures(study, out)
    else:
        if args.gains is None:
            raise CliError("--gains: required with --structure")
        paths = gain_figures(args.structure, parse_gains(args.gains), out)
    for path in paths:
        print(path)
    return 0


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Attach ``figures``."""
    p = subparsers.add_parser("figures", help="the paper's figures as PNG and SVG files")
    p.add_argument("--study", type=int, help="a stored study's id")
    p.add_argument("--db", help="database URL (default: DRIVETUNE_DATABASE_URL)")
    p.add_argument("--structure", type=int, choices=STRUCTURES)
    p.add_argument("--gains", help="e.g. kp=30,ki=155.1082,k1=0.1748,k4=0.00057")
    p.add_argument("--out", default="figures", help="output directory")
    p.set_defaults(handler=_cmd_figures)
