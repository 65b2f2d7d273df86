"""Tests of drivetune.engine (the reference implementation lives in testsupport/reference.py)."""
