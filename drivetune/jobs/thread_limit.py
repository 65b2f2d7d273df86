"""The largest engine thread count accepted (:mod:`.threads` and :mod:`.thread_settings`)."""

from __future__ import annotations

#: Largest accepted thread count (a typo such as 10000 is refused rather than obeyed).
MAX_ENGINE_THREADS = 1024
