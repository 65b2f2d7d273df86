"""The CLI reference page, written from the ``drivetune`` argparse parser itself."""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterator

from drivetune.cli import build_parser

#: Width of the generated help text (argparse reads it from ``COLUMNS``).
HELP_WIDTH = 100


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:  # argparse keeps its subparsers here and nowhere public
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _walk(
    parser: argparse.ArgumentParser, words: tuple[str, ...]
) -> Iterator[tuple[tuple[str, ...], argparse.ArgumentParser]]:
    yield words, parser
    for name, child in _subcommands(parser).items():
        yield from _walk(child, (*words, name))


def cli_reference_markdown() -> str:
    """Markdown of every ``drivetune`` command and subcommand: its ``--help`` text."""
    previous = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(HELP_WIDTH)
    try:
        parser = build_parser()
        lines = [
            "# CLI reference",
            "",
            "Every command of `drivetune` with its `--help`, generated from the parser when the",
            "site is built. Bad input prints one line naming the option and exits with code 2.",
            "",
        ]
        for words, command in _walk(parser, ("drivetune",)):
            level = "#" * min(len(words) + 1, 4)
            lines += [f"{level} `{' '.join(words)}`", "", "```text", command.format_help(), "```"]
            lines.append("")
        return "\n".join(lines)
    finally:
        if previous is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = previous
