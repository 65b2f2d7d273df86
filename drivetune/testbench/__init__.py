"""The simulated test bench: a drive in continuous time, for people without a bench of their own.

A second implementation of the drive, written apart from :mod:`drivetune.engine` and importing
nothing of it (``tests/test_layering.py`` enforces this), so that tuning checked on it is checked
against physics the tuner did not compute. The plant is integrated with
``scipy.integrate.solve_ivp`` between samples and carries what the tuning model may lack or get
wrong (MODEL.md section 13): parameter mismatch, shaft damping, viscous and Coulomb friction,
encoder quantisation, a computation delay of whole samples, a current-loop lag and measurement
noise. The controller it runs is the one ``drivetune export --format python`` writes.

- :mod:`.drive` — :class:`~.drive.BenchDrive`, the bench's parameters (a JSON file);
- :mod:`.experiment` — :class:`~.experiment.Experiment`, what one trial runs;
- :mod:`.simulate` — :func:`~.simulate.run_experiment`, one closed-loop experiment → traces;
- :mod:`.controller` — loading an exported Python controller.
"""

from __future__ import annotations

from drivetune.testbench.controller import Controller, load_controller
from drivetune.testbench.drive import BenchDrive, TestbenchError
from drivetune.testbench.experiment import Experiment
from drivetune.testbench.simulate import Recording, run_experiment

__all__ = [
    "BenchDrive",
    "Controller",
    "Experiment",
    "Recording",
    "TestbenchError",
    "load_controller",
    "run_experiment",
]
