"""Argument types shared by the subcommands."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import Any


def integer_in(minimum: int, maximum: int | None = None) -> Callable[[str], int]:
    """An argparse type: a whole number ``>= minimum`` (and ``<= maximum`` when given)."""
    bounds = f"in [{minimum}, {maximum}]" if maximum is not None else f">= {minimum}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < minimum or (maximum is not None and value > maximum):
            raise argparse.ArgumentTypeError(f"must be {bounds}, got {value}")
        return value

    return parse


def finite_number(text: str) -> float:
    """An argparse type (and the CSV readers' cell parser): a finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def non_negative_number(text: str) -> float:
    """An argparse type: a finite number >= 0 (a noise level, a tolerance)."""
    value = finite_number(text)
    if value < 0.0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def positive_number(text: str) -> float:
    """An argparse type: a finite number > 0 (a time to wait, a rate)."""
    value = finite_number(text)
    if value <= 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def engine_field(name: str) -> Callable[[str], float]:
    """An argparse type: a number inside the engine's range of ``name``
    (:data:`drivetune.engine.parameters.FIELD_RANGES`, the rule a problem file meets too)."""

    def parse(text: str) -> float:
        from drivetune.engine.errors import EngineError
        from drivetune.engine.parameters import check_range

        try:
            return check_range(name, finite_number(text))
        except EngineError as exc:
            raise argparse.ArgumentTypeError(f"{exc.detail} ({name})") from None

    return parse


def json_file(option: str, path: str) -> Any:
    """Read the JSON file given to ``option`` as strictly as an HTTP body is
    (:func:`drivetune.strict_json.read_file`); a refusal is one :class:`~drivetune.cli.CliError`
    line naming the option, the file and the fault."""
    from drivetune.cli import CliError
    from drivetune.strict_json import InvalidJson, read_file

    try:
        return read_file(path)
    except InvalidJson as exc:
        raise CliError(f"{option}: {exc}") from None


def json_object_file(option: str, path: str) -> dict[str, Any]:
    """:func:`json_file` for a file that must hold one JSON object (a study or bench spec)."""
    from drivetune.cli import CliError

    document = json_file(option, path)
    if not isinstance(document, dict):
        raise CliError(f"{option}: {path} must hold a JSON object")
    return document


def add_config_argument(parser: argparse.ArgumentParser) -> None:
    """``--config KEY=VALUE[,...]``: the optimiser's configuration; it may be given more than
    once (every occurrence counts; read them with :func:`config_text`)."""
    parser.add_argument(
        "--config",
        action="append",
        metavar="KEY=VALUE[,...]",
        help="optimiser configuration, e.g. population=30 (may be repeated; a key given twice "
        "is refused)",
    )


def config_text(occurrences: list[str] | None) -> str:
    """Every ``--config`` given, as one comma-separated text for
    :func:`drivetune.optimizers.parse_config_overrides` (which refuses a repeated key)."""
    return ",".join(occurrences or [])
