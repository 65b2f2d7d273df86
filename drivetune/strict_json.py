"""Strict JSON: what :func:`json.loads` lets through and no one means, refused with where it is.

Python's decoder accepts duplicate keys (the last one silently wins, so ``"runs":100000,
"runs":1`` is one run), lone UTF-16 surrogates (``"\\udfff"`` is not a character: it cannot be
encoded as UTF-8 to store or answer), nesting deep enough to exhaust a recursive serialiser (or
the decoder itself: a :class:`RecursionError`), and the constants ``NaN`` and ``Infinity``. One
decoder for every JSON text the service or a command reads from outside: the HTTP API's request
bodies (:mod:`drivetune.service.api.json_body`) and every file a command is given
(``--problem``, ``--spec``, ``--bench``, ``--baseline``; :func:`read_file`).
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

__all__ = ["MAX_DEPTH", "InvalidJson", "decode_utf8", "loads", "read_file"]

MAX_DEPTH = 32
"""Deepest nesting of arrays and objects accepted (a study needs 4)."""

_SURROGATE = re.compile("[\ud800-\udfff]")


class InvalidJson(ValueError):
    """JSON text refused; the message says what is wrong and where (a dotted path)."""


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    result: dict[str, Any] = {}
    for key, value in pairs:
        if key in result:
            raise InvalidJson(f"duplicate key {key!r} in an object")
        result[key] = value
    return result


def _no_constant(name: str) -> Any:
    raise InvalidJson(f"{name} is not allowed (JSON has no such number)")


def where(path: tuple[str | int, ...], whole: str = "the body") -> str:
    """A dotted path into a document, or ``whole`` for its top."""
    return ".".join(str(part) for part in path) or whole


def _check_tree(document: Any, whole: str) -> None:
    """Refuse lone surrogates in keys or strings and nesting beyond :data:`MAX_DEPTH`
    (iteratively: depth is bounded here, not by the interpreter's recursion)."""
    stack: list[tuple[Any, tuple[str | int, ...]]] = [(document, ())]
    while stack:
        node, path = stack.pop()
        if isinstance(node, str):
            if _SURROGATE.search(node):
                raise InvalidJson(f"{where(path, whole)}: a lone UTF-16 surrogate is not text")
            continue
        if not isinstance(node, dict | list):
            continue
        if len(path) >= MAX_DEPTH:
            raise InvalidJson(f"{where(path, whole)}: nested deeper than {MAX_DEPTH} levels")
        if isinstance(node, dict):
            for key, value in node.items():
                if _SURROGATE.search(key):
                    raise InvalidJson(
                        f"{where(path, whole)}: a key holds a lone UTF-16 surrogate, which is "
                        "not text"
                    )
                stack.append((value, (*path, key)))
        else:
            stack.extend((value, (*path, index)) for index, value in enumerate(node))


def decode_utf8(raw: bytes, whole: str = "the body") -> str:
    """The text of JSON bytes, which must be UTF-8 (RFC 8259 §8.1, for JSON exchanged between
    systems: a UTF-16 or UTF-32 text is refused too); a leading byte order mark is ignored, as
    the RFC lets a parser do (editors on Windows write one).

    Raises
    ------
    InvalidJson
        ``"<whole> is not UTF-8 text"``.
    """
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InvalidJson(f"{whole} is not UTF-8 text") from None
    if "\x00" in text[:2]:  # JSON begins with ASCII: a NUL beside it is UTF-16 or UTF-32
        raise InvalidJson(f"{whole} is not UTF-8 text (it looks like UTF-16 or UTF-32)")
    return text


def loads(text: str | bytes, *, constants: bool = False, whole: str = "the body") -> Any:
    """Decode JSON text, refusing what the module docstring lists.

    Parameters
    ----------
    text
        The JSON text (bytes as :func:`json.loads` decodes them: UTF-8, -16 or -32).
    constants
        Let ``NaN``, ``Infinity`` and ``-Infinity`` through (the HTTP API's models refuse them
        themselves, naming the field).
    whole
        How a message names the document's top (``"the body"``, a file's name).

    Raises
    ------
    json.JSONDecodeError
        The text is not JSON (or a number has more than 4,300 digits: :class:`ValueError`).
    InvalidJson
        Duplicate keys, a lone surrogate, nesting beyond :data:`MAX_DEPTH`, a constant.
    """
    try:
        document = json.loads(
            text,
            object_pairs_hook=_unique_keys,
            parse_constant=None if constants else _no_constant,
        )
    except RecursionError:
        raise InvalidJson(f"{whole} is nested deeper than {MAX_DEPTH} levels") from None
    _check_tree(document, whole)
    return document


def read_file(path: str | os.PathLike[str]) -> Any:
    """Read and strictly decode one JSON file.

    Raises
    ------
    InvalidJson
        Naming the file: unreadable, not UTF-8 text, not JSON (with the line and column), or
        refused by :func:`loads`.
    """
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise InvalidJson(f"cannot read {path}: {exc.strerror or exc}") from None
    text = decode_utf8(raw, whole=str(path))
    try:
        return loads(text, whole=str(path))
    except json.JSONDecodeError as exc:
        raise InvalidJson(
            f"{path} is not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})"
        ) from None
    except InvalidJson as exc:
        message = str(exc)  # named by its path inside the file, or by the file itself (``whole``)
        named = message.startswith((f"{path} is ", f"{path}: "))
        raise InvalidJson(message if named else f"{path}: {message}") from None
    except ValueError as exc:  # a number too long to convert
        raise InvalidJson(f"{path}: {exc}") from None
