"""The heartbeat timer the worker's run lease and a bench computation's lease share."""

from __future__ import annotations

import threading

from drivetune.jobs.repeating import repeating


def test_it_beats_while_the_body_runs_and_joins_its_thread() -> None:
    beats = threading.Semaphore(0)
    with repeating(0.001, beats.release, "test-beat"):
        for _ in range(3):
            assert beats.acquire(timeout=10)  # three beats arrive while the body runs
    assert not any(t.name == "test-beat" for t in threading.enumerate())


def test_an_action_that_returns_false_ends_the_beats() -> None:
    calls: list[int] = []
    stopped = threading.Event()

    def once() -> bool:
        calls.append(1)
        stopped.set()
        return False

    with repeating(0.001, once, "test-once"):
        assert stopped.wait(timeout=10)
        for thread in threading.enumerate():
            if thread.name == "test-once":
                thread.join(timeout=10)  # it ends by itself, before the body does
                assert not thread.is_alive()
    assert calls == [1]
