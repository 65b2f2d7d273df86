"""Optimiser plugins the tests install: a working example and broken ones."""
