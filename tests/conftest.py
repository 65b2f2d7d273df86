"""Fixtures of every test package: the databases (:mod:`tests.helpers.databases`)."""

from __future__ import annotations

import os

pytest_plugins = ["tests.helpers.databases"]

# Starlette's in-process TestClient names its server "testserver" in every request's Host
# header; the API answers loopback names only by default (DRIVETUNE_ALLOWED_HOSTS). Tests that
# check the allow-list itself, or start a real serve, set the variable explicitly.
os.environ.setdefault("DRIVETUNE_ALLOWED_HOSTS", "localhost,127.0.0.1,::1,testserver")
