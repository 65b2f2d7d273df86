"""Cutting a batch of candidates into cache-sized blocks and running the blocks on threads.

The compiled kernels release the GIL, so blocks on a :class:`~concurrent.futures.ThreadPoolExecutor`
run on as many cores as there are threads. The pool lives for one call only: nothing survives
into a forked child, and concurrent callers (the API's route threads) never share a pool or a
numba threading layer. Every candidate's arithmetic is independent of the block it lands in, so
results do not depend on the block size or the thread count (``tests/engine/test_blocks.py``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

from drivetune.engine.errors import EngineError

#: Candidates per block by default: the states of a block of 128 candidates × 2 inertias stay in
#: L1/L2, so the rate holds at any batch size (block sizes measured by ``bench/engine.py``).
DEFAULT_BLOCK = 128
#: Smallest block worth a thread of its own when a batch is cut to keep every thread busy.
MIN_BLOCK = 32


def check_threads(threads: int) -> int:
    """Validate a thread count: a whole number ``>= 1``."""
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise EngineError("threads", f"must be a whole number >= 1, got {threads!r}")
    return threads


def check_block(block: int | None) -> int:
    """Validate a block size (``None``: :data:`DEFAULT_BLOCK`)."""
    if block is None:
        return DEFAULT_BLOCK
    if isinstance(block, bool) or not isinstance(block, int) or block < 1:
        raise EngineError("block", f"must be a whole number >= 1, got {block!r}")
    return block


def block_ranges(n: int, block: int, threads: int) -> list[tuple[int, int]]:
    """``[start, stop)`` ranges covering ``0 … n − 1``: blocks of at most ``block`` candidates,
    of near-equal size, and at least ``threads`` of them when each still has ``MIN_BLOCK``."""
    count = max(math.ceil(n / block), min(threads, n // MIN_BLOCK), 1)
    base, extra = divmod(n, count)
    bounds = [0]
    for index in range(count):
        bounds.append(bounds[-1] + base + (1 if index < extra else 0))
    return list(zip(bounds[:-1], bounds[1:], strict=True))


def run_blocks(
    task: Callable[[int, int], None], ranges: list[tuple[int, int]], threads: int
) -> None:
    """Call ``task(start, stop)`` for every range, on up to ``threads`` threads.

    ``task`` must write only its own range of the outputs. Exceptions propagate to the caller.
    """
    if threads == 1 or len(ranges) == 1:
        for start, stop in ranges:
            task(start, stop)
        return
    with ThreadPoolExecutor(max_workers=min(threads, len(ranges))) as pool:
        for future in [pool.submit(task, start, stop) for start, stop in ranges]:
            future.result()
