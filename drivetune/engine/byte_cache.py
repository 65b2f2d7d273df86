"""Per-process caches of the engine's arrays, bounded by bytes rather than entries (issue 27).

``functools.lru_cache(maxsize=64)`` of whole signal arrays let one process hold 64 scenarios
of up to 2·10^6 samples (≈64-80 MB each at two or three inertias: ≈3 GB per worker). These
caches are ``cachetools.LRUCache`` instances sized by the ``nbytes`` of what they hold: least
recently used entries are evicted to stay within the budget, and a value larger than the whole
budget is returned without being kept. The lock makes them safe for the API's route threads,
which share the engine (a miss computes outside the lock; values are deterministic functions of
their arguments, so a race only computes one twice).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any, ParamSpec, TypeVar

import cachetools
import numpy as np

P = ParamSpec("P")
R = TypeVar("R")

__all__ = ["byte_bounded_cache", "value_bytes"]


def value_bytes(value: Any) -> int:
    """Bytes of the arrays in ``value``: an array's ``nbytes``, summed over a tuple; else 0."""
    if isinstance(value, np.ndarray):
        return int(value.nbytes)
    if isinstance(value, tuple):
        return sum(value_bytes(item) for item in value)
    return 0


def byte_bounded_cache(
    max_bytes: int,
) -> Callable[[Callable[P, R]], cachetools._cached_wrapper_info[P, R]]:
    """Cache a function's array results in an LRU of at most ``max_bytes`` (per process).

    The decorated function has ``cache`` (the ``LRUCache``: ``currsize`` and ``maxsize`` in
    bytes), ``cache_info()`` and ``cache_clear()``.
    """
    cache: cachetools.LRUCache[Any, Any] = cachetools.LRUCache(max_bytes, getsizeof=value_bytes)
    return cachetools.cached(cache, lock=threading.Lock(), info=True)
