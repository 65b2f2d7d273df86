"""The ``drivetune`` command line: one console script, subcommands registered by modules.

Each module named in :data:`COMMAND_MODULES` exposes ``register(subparsers)`` and attaches a
handler with ``parser.set_defaults(handler=fn)``; a handler takes the parsed namespace and
returns an exit code. Bad input becomes one line on stderr and exit code 2, never a traceback.

A command line that names a command imports only the module registering it
(:data:`COMMANDS`), so ``drivetune objective`` does not pay for matplotlib, SQLAlchemy or the
web stack at start-up; ``drivetune --help`` and an unknown command import them all.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Sequence

#: Every top-level command and the module that registers it (a test keeps the two in step).
COMMANDS: dict[str, str] = {
    "simulate": "engine_cmds",
    "objective": "engine_cmds",
    "gains": "engine_cmds",
    "poles": "engine_cmds",
    "observer": "engine_cmds",
    "paper": "engine_cmds",
    "robustness": "engine_cmds",
    "figures": "figures_cmds",
    "serve": "serve_cmds",
    "study": "study_cmds",
    "worker": "jobs_cmds",
    "migrate": "jobs_cmds",
    "tune": "jobs_cmds",
    "bench": "bench_cmds",
    "export": "export_cmds",
    "check-optimizer": "optimizer_cmds",
    "verify": "verify_cmds",
    "reproduce": "reproduce_cmds",
    "bench-study": "testbench_cmds",
    "testbench": "testbench_cmds",
}

#: The command modules, in the order their commands appear in ``drivetune --help``.
COMMAND_MODULES: tuple[str, ...] = tuple(dict.fromkeys(COMMANDS.values()))

EXIT_USAGE = 2


class CliError(Exception):
    """A user error the CLI reports as one line and exit code 2."""


class OneLineArgumentParser(argparse.ArgumentParser):
    """An argument parser whose errors are a single line (no usage block) and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_USAGE)

    def parse_known_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        # the innermost command's parser parses first: it is the one that records itself
        parsed, extras = super().parse_known_args(args, namespace)
        if not hasattr(parsed, _COMMAND_PARSER):
            setattr(parsed, _COMMAND_PARSER, self)
        return parsed, extras

    def parse_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> argparse.Namespace:
        """argparse's, but an argument no parser knows is refused under the command's name
        (``drivetune study submit: error: unrecognized arguments: …``), not the program's."""
        parsed, extras = self.parse_known_args(args, namespace)
        command: OneLineArgumentParser = vars(parsed).pop(_COMMAND_PARSER, self)
        if extras:
            command.error(f"unrecognized arguments: {' '.join(extras)}")
        return parsed


_COMMAND_PARSER = "_command_parser"
"""The namespace attribute the innermost command's parser records itself in while parsing."""


def named_command(argv: Sequence[str]) -> str | None:
    """The command ``argv`` names (its first word that is not an option), if it is known."""
    word = next((token for token in argv if not token.startswith("-")), None)
    return word if word in COMMANDS else None


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The top-level parser: every subcommand, or only the module of the one ``argv`` names."""
    parser = OneLineArgumentParser(
        prog="drivetune",
        description="Tune speed controllers of two-mass drives (Kahsay et al., Energies 2026).",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    subparsers = parser.add_subparsers(
        dest="command", required=True, parser_class=OneLineArgumentParser
    )
    command = named_command(argv) if argv is not None else None
    modules = (COMMANDS[command],) if command is not None else COMMAND_MODULES
    for name in modules:
        importlib.import_module(f"{__name__}.{name}").register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None, *, exit_process: bool = False) -> int:
    """Run the CLI; return the process exit code.

    ``exit_process`` (the console script): a command registered with ``fast_exit=True`` — one that
    only computes and prints, leaving no file or connection to close — ends the process once its
    output is flushed, skipping the interpreter's teardown (about 0.3 s once numba is loaded).
    """
    arguments = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(arguments)
    args = parser.parse_args(arguments)
    code = _run(args)
    if exit_process and getattr(args, "fast_exit", False):
        _exit_now(code)
    return code


def run() -> None:
    """The ``drivetune`` console script and ``python -m drivetune``."""
    raise SystemExit(main(exit_process=True))


def _exit_now(code: int) -> None:
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # the reader went away, or the stream is closed
            pass
    os._exit(code)


_SCHEMA_OUT_OF_DATE = ("no such table", "no such column", "does not exist")
"""A driver's words for a database without the service's tables or columns (SQLite's; and
PostgreSQL's ``relation "studies" does not exist``, ``column … does not exist``)."""

_SQLITE_UNUSABLE = (
    "unable to open database file",
    "file is not a database",
    "database is locked",
    "attempt to write a readonly database",
    "disk i/o error",
)
"""SQLite's words for a database file it cannot use; its other operational errors (a syntax
error, ...) are faults of ours."""


def _database_fault(exc: Exception) -> str | None:
    """One line for a database a command cannot use — a URL that is not a database URL, a
    server that does not answer, a database without the service's tables — or None for any
    other error (a fault of ours, such as malformed SQL, stays an internal error)."""
    if not type(exc).__module__.startswith("sqlalchemy"):
        return None
    from sqlalchemy import exc as errors

    where = "--db (or DRIVETUNE_DATABASE_URL)"
    if isinstance(exc, errors.NoSuchModuleError) or (
        isinstance(exc, errors.ArgumentError) and "Could not parse SQLAlchemy URL" in str(exc)
    ):
        return f"{where}: not a database URL ({' '.join(str(exc).split())})"
    if not isinstance(exc, errors.OperationalError | errors.ProgrammingError):
        return None
    lines = str(exc.orig).strip().splitlines() or [type(exc.orig).__name__]
    cause = lines[0].strip()
    if any(words in cause for words in _SCHEMA_OUT_OF_DATE):
        return f"the database lacks drivetune's tables ({cause}): run drivetune migrate --db URL"
    if not isinstance(exc, errors.OperationalError):
        return None
    sqlite = type(exc.orig).__module__.startswith("sqlite3")
    if sqlite and not cause.lower().startswith(_SQLITE_UNUSABLE):
        return None
    return f"{where}: cannot use the database: {cause}"


def _run(args: argparse.Namespace) -> int:
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    try:
        return int(args.handler(args) or 0)
    except (CliError, ValueError) as exc:
        message = " ".join(str(exc).split())
        sys.stderr.write(f"drivetune {args.command}: error: {message}\n")
        return EXIT_USAGE
    except KeyboardInterrupt:
        sys.stderr.write(f"drivetune {args.command}: interrupted\n")
        return 130
    except BrokenPipeError:  # the reader went away (e.g. `| head`): not an error of ours
        sys.stderr.close()
        return 0
    except Exception as exc:  # no traceback reaches a user; -v logs it
        logging.getLogger("drivetune").debug("unexpected error", exc_info=True)
        database = _database_fault(exc)
        if database is not None:
            sys.stderr.write(f"drivetune {args.command}: error: {database}\n")
            return EXIT_USAGE
        sys.stderr.write(f"drivetune {args.command}: internal error: {type(exc).__name__}: {exc}\n")
        return 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
