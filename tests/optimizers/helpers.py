"""Test doubles shared by the optimiser tests: the public conformance suite's box, objective and
recording wrapper (:mod:`drivetune.optimizers.conformance`)."""

from __future__ import annotations

from drivetune.optimizers.conformance import BOX, TARGET, Recorder, wall_objective

__all__ = ["BOX", "TARGET", "Recorder", "wall_objective"]
