"""The garbage collector of a serving process: start-up objects frozen, young generation
collected every 10,000 allocations; apps built in a test process leave it alone."""

from __future__ import annotations

import gc
from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from drivetune.jobs.settings import JobSettings, get_settings
from drivetune.service.api import create_app
from drivetune.service.api.app import GC_YOUNG_THRESHOLD, create_app_from_environment
from drivetune.service.settings import ServiceSettings, get_service_settings


@pytest.fixture
def restored_collector() -> Iterator[None]:
    threshold = gc.get_threshold()
    yield
    gc.unfreeze()  # a test process must not keep what the test froze
    gc.set_threshold(*threshold)


def test_a_serving_app_tunes_the_collector_at_start_up(
    sqlite_url: str, restored_collector: None
) -> None:
    app = create_app(
        sqlite_url, job_settings=JobSettings(), service_settings=ServiceSettings(), tune_gc=True
    )
    assert gc.get_threshold()[0] != GC_YOUNG_THRESHOLD  # nothing happens before start-up
    with TestClient(app):
        assert gc.get_threshold()[0] == GC_YOUNG_THRESHOLD
        assert gc.get_freeze_count() > 10_000  # modules, classes, schemas, routes


def test_api_processes_that_serve_builds_tune_the_collector(
    sqlite_url: str, restored_collector: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("DRIVETUNE_DATABASE_URL", sqlite_url)
    get_settings.cache_clear()
    get_service_settings.cache_clear()
    try:
        with TestClient(create_app_from_environment()):
            assert gc.get_threshold()[0] == GC_YOUNG_THRESHOLD
    finally:
        get_settings.cache_clear()
        get_service_settings.cache_clear()


def test_other_apps_leave_the_collector_alone(sqlite_url: str, restored_collector: None) -> None:
    threshold, frozen = gc.get_threshold(), gc.get_freeze_count()
    app = create_app(sqlite_url, job_settings=JobSettings(), service_settings=ServiceSettings())
    with TestClient(app):
        assert gc.get_threshold() == threshold
        assert gc.get_freeze_count() == frozen
