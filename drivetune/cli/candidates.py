"""``drivetune objective --candidates FILE.csv``: the file read in chunks, scored as it is read.

The CSV's header names the gains (any order, spaces around names allowed); each further line is
one candidate. Lines are parsed a chunk at a time by numpy's C reader; a chunk it refuses, or one
holding a non-finite value, sends the whole file to the row-by-row reader, whose message names
the line. Every line is read and checked before the first score is printed, so bad input prints
one error line and nothing on stdout.

How the work is spread (``threads`` engine threads):

- ``threads == 1``: this thread does everything in turn — read the file, score each chunk, write
  its scores. One core.
- ``threads > 1``: each chunk is scored on a pool of ``threads`` engine threads (one chunk per
  thread at a time, the compiled kernels release the GIL) while this thread reads the following
  chunks and, once the file is read, writes each chunk's scores as they arrive. So ``threads``
  engine threads plus this reader/writer thread share the cores.

Scores do not depend on the chunks or the threads (a candidate's arithmetic is its own), so the
output is byte for byte the same for every thread count.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import sys
import warnings
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import TextIO

import numpy as np

from drivetune.cli import CliError
from drivetune.cli.arguments import finite_number
from drivetune.engine import GAIN_NAMES, Problem, Scores
from drivetune.engine.errors import EngineError
from drivetune.engine.simulation import gain_matrix

#: Lines parsed per chunk. numpy's reader holds the GIL while it parses, so a chunk is kept
#: short (a few milliseconds) to let the engine threads through between chunks.
CHUNK_ROWS = 2048
#: The interpreter's thread switch interval while engine threads wait on this thread: a waiting
#: engine thread (between two kernel calls it needs the GIL) gets it within this many seconds
#: instead of Python's default 5 ms.
SWITCH_INTERVAL = 0.0005


class _RowByRow(Exception):
    """numpy refused a chunk (or it holds a non-finite value): read the file row by row."""


def gain_columns(path: str, header: list[str], structure: int) -> list[int]:
    """Column index of each gain in the CSV header; unknown, repeated or missing gains raise."""
    names = GAIN_NAMES[structure]
    repeated = [name for index, name in enumerate(header) if name in header[:index]]
    if repeated:
        raise CliError(f"{path}: column {repeated[0]!r} given twice")
    unknown = sorted(set(header) - set(names))
    missing = [n for n in names if n not in header]
    if unknown:
        raise CliError(
            f"{path}: unknown gain column {unknown[0]!r} for structure {structure} {names}"
        )
    if missing:
        raise CliError(f"{path}: missing gain column {missing[0]!r} for structure {structure}")
    return [header.index(n) for n in names]


def _fields(row: list[str]) -> list[str]:
    """A CSV row's fields, stripped, without the empty ones a trailing comma leaves."""
    fields = [field.strip() for field in row]
    while fields and not fields[-1]:
        fields.pop()
    return fields


def _open(path: str) -> TextIO:
    """The CSV file as text (UTF-8; a leading byte order mark, as editors write, dropped)."""
    return Path(path).open(newline="", encoding="utf-8-sig")


def read_by_row(path: str, structure: int) -> np.ndarray:
    """The CSV's candidates read with the csv module; a bad value raises naming its line."""
    try:
        with _open(path) as handle:
            reader = csv.reader(handle)
            header = _fields(next(reader, []))
            columns = gain_columns(path, header, structure)
            rows = []
            for raw in reader:
                row = _fields(raw)
                if not row or row[0].startswith("#"):  # a blank or comment line (as numpy's)
                    continue
                line = reader.line_num
                if len(row) != len(header):
                    raise CliError(
                        f"{path}: line {line}: {len(row)} values, the header names {len(header)}"
                    )
                try:
                    rows.append([finite_number(row[column]) for column in columns])
                except argparse.ArgumentTypeError as exc:
                    raise CliError(f"{path}: line {line}: {exc}") from None
    except OSError as exc:
        raise CliError(f"--candidates: cannot read {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise CliError(f"--candidates: {path} is not UTF-8 text") from None
    if not rows:
        raise CliError(f"{path}: no candidate rows")
    return np.array(rows)


def read_chunks(path: str, structure: int, rows: int | None = None) -> Iterator[np.ndarray]:
    """The CSV's candidates as ``(≤ rows, d)`` arrays in gain order, in file order (``rows``:
    :data:`CHUNK_ROWS` when not given, read at each call).

    Raises :class:`_RowByRow` when numpy's reader refuses a chunk, a chunk has the wrong number
    of columns or a non-finite value, or the file holds no candidate at all.
    """
    rows = CHUNK_ROWS if rows is None else rows
    try:
        with _open(path) as handle:
            header = _fields(next(csv.reader(handle), []))
            columns = gain_columns(path, header, structure)
            found = False
            while lines := list(itertools.islice(handle, rows)):
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")  # blank or comment lines only
                        values = np.loadtxt(lines, delimiter=",", ndmin=2, dtype=np.float64)
                except ValueError:
                    raise _RowByRow from None
                if values.shape[0] == 0:
                    continue
                if values.shape[1] != len(header) or not np.all(np.isfinite(values[:, columns])):
                    raise _RowByRow
                found = True
                yield np.ascontiguousarray(values[:, columns])
    except OSError as exc:
        raise CliError(f"--candidates: cannot read {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise CliError(f"--candidates: {path} is not UTF-8 text") from None
    if not found:
        raise _RowByRow


def read_candidates(path: str, structure: int) -> np.ndarray:
    """The CSV's candidates as one ``(n, d)`` array in gain order."""
    try:
        return np.concatenate(list(read_chunks(path, structure)))
    except _RowByRow:
        return read_by_row(path, structure)


def _chunks_of(X: np.ndarray, rows: int = CHUNK_ROWS) -> list[np.ndarray]:
    return [X[start : start + rows] for start in range(0, len(X), rows)]


def score_candidates(problem: Problem, path: str, threads: int) -> Iterator[Scores]:
    """Scores of the file's candidates, a chunk at a time in file order (see the module doc).

    Nothing is yielded before the whole file has been read and every gain checked; a bad gain
    is reported as for the whole file at once (its first offending gain in gain order).
    """
    structure = problem.structure
    if threads == 1:
        X = read_candidates(path, structure)
        gain_matrix(structure, X)
        for chunk in _chunks_of(X):
            yield problem.evaluate(chunk)
        return
    interval = sys.getswitchinterval()
    pool = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="drivetune-engine")
    futures: list[Future[Scores]] = []
    try:
        sys.setswitchinterval(SWITCH_INTERVAL)
        try:
            for chunk in read_chunks(path, structure):
                gain_matrix(structure, chunk)
                futures.append(pool.submit(problem.evaluate, chunk))
        except (_RowByRow, EngineError):
            for future in futures:
                future.cancel()
            X = read_candidates(path, structure)  # the row reader names a bad line
            gain_matrix(structure, X)  # the whole file's first bad gain
            futures = [pool.submit(problem.evaluate, chunk) for chunk in _chunks_of(X)]
        for future in futures:
            yield future.result()
    finally:
        for future in futures:
            future.cancel()
        pool.shutdown(wait=True)
        sys.setswitchinterval(interval)
