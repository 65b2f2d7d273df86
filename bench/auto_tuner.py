"""Fixed-budget quality of the recommended tuner (``auto``) against its peers on drive problems.

``--suite paper`` (the default) holds the problems ``auto`` was first designed on: the paper's
default on Structures 1, 2 and 3, and five variants. ``--suite design`` and ``--suite held-out``
are the first two parts of the held-out suite, 18 variants fixed before ``auto`` was redesigned:
every structure, Structure 3 with lag and with transport delay, other plants, observer
bandwidths, noise on the measured speed, squared errors, other scenarios, narrow and wide boxes.
``auto`` was tuned on the design part only; the held-out part was first run with ``auto`` once
its design was frozen. ``--suite fresh`` is a third part of 12 variants (the bench's
imperfections among them), fixed before ``auto``'s later changes, which were chosen on the first
two parts; ``--suite fourth`` (tenth session), ``--suite fifth`` (eleventh: limits among them)
and ``--suite sixth`` (eleventh: all with limits) were each fixed before ``auto`` was run on
them; ``--suite suite`` runs all six parts.

For every problem and every optimiser (registered names, or ``tpe``: Optuna's TPE sampler at
its defaults, a benchmark-only peer), runs ``--runs``
independent seeded runs at each budget (a separate run per budget: ``auto`` plans its phases
from the budget) and prints the worst and median gap ``J / J_best − 1``, how many runs lie
within 0.1 % and 0.01 % of ``J_best`` and how many beyond 5 % (far off). Run seeds are
``SeedSequence(--seed).spawn(--runs)``, the seeds ``drivetune tune --seed`` gives its runs.
Every problem is scored as the service's runs score it (:func:`study_objective`): under its
``"limits"``, feasibility first, and the gaps are of the ranking value (an infeasible run's
``offset + violation`` lies above every feasible J: a gap beyond 100 %).

``J_best`` is the best J known for the problem: the lowest of a set of long reference runs
(``cmaes`` and ``de`` at ``--reference-budget`` evaluations, several seeds) and of every run of
the table. The reference runs are listed with their J, so the best known value can be checked.

With ``auto`` and all of :data:`PEERS` among the optimisers, a last table judges ``auto``'s
targets at every budget (see :func:`verdict`). TPE's cost per trial grows with its trials, so
``--tpe-runs`` can give it fewer runs (its first seeds) at the larger budgets, or none: a worst
gap of fewer runs is no worse, so that only makes ``auto``'s worst-gap target stricter; a
budget without TPE runs judges ``auto`` against the other peers.
Runs are spread over ``--jobs`` worker processes; results do not depend on it.

Examples
--------
    .venv/bin/python bench/auto_tuner.py --jobs 2 | tee bench/results/auto_tuner.txt
    .venv/bin/python bench/auto_tuner.py --suite fresh --optimizers auto,cmaes,tpe,de \
        --jobs 2 --reference-budget 5000 --tpe-runs 12 0 | tee bench/results/auto_suite_fresh.txt
    .venv/bin/python bench/auto_tuner.py --suite design --budgets 100 --optimizers auto,cmaes \
        --runs 36 --seed 1 --reference-budget 5000 --config auto:small_budget_per_dim=0
    .venv/bin/python bench/auto_tuner.py --problems s1,s3 --budgets 300 --runs 12
    .venv/bin/python bench/auto_tuner.py --optimizers auto --config global_fraction=0.5
"""

from __future__ import annotations

import sys
from pathlib import Path

# Run as a script, this directory comes first on sys.path, where bench/queue.py would shadow the
# standard library's queue module (concurrent.futures needs the real one).
if sys.path and Path(sys.path[0]).resolve() == Path(__file__).resolve().parent:
    del sys.path[0]

import argparse
import os
import platform
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import Any

import numpy as np

from drivetune.engine import Problem
from drivetune.jobs.chunks import chunked_objective, ranking_offset
from drivetune.optimizers import Budget, Constrained, minimize, parse_config_overrides
from drivetune.optimizers.driver import Objective

PAPER: dict[str, tuple[str, dict[str, Any]]] = {
    "s1": ("Structure 1, the paper's problem", {"structure": 1}),
    "s3": ("Structure 3, the paper's problem", {"structure": 3}),
    "s2": ("Structure 2, the paper's problem", {"structure": 2}),
    "s1-plant": (
        "Structure 1, heavier load and softer shaft (T2n 0.57 s, Tc 0.005 s)",
        {"structure": 1, "plant": {"T2n": 0.57, "Tc": 0.005}},
    ),
    "s1-narrow": (
        "Structure 1, narrow box (kp 10-25, ki 100-200, k1 0-0.3, k4 ±0.01)",
        {
            "structure": 1,
            "bounds": {"kp": [10, 25], "ki": [100, 200], "k1": [0, 0.3], "k4": [-0.01, 0.01]},
        },
    ),
    "s3-wide": (
        "Structure 3, wide box (kp 0-60, ki 0-600, k1 ±1, k7 ±0.02, td 0.001-0.4)",
        {
            "structure": 3,
            "bounds": {
                "kp": [0, 60],
                "ki": [0, 600],
                "k1": [-1, 1],
                "k7": [-0.02, 0.02],
                "td": [0.001, 0.4],
            },
        },
    ),
    "s3-scenario": (
        "Structure 3, half-speed step, half load at 0.5 s, 1.5 s horizon",
        {
            "structure": 3,
            "scenario": {"wref": 0.5, "load": 0.5, "load_time": 0.5, "horizon": 1.5},
        },
    ),
}
"""The problems ``auto`` was designed on: the paper's, and the first variants."""

_WIDE = {"kp": [0, 60], "ki": [0, 600], "k1": [-1, 1]}
"""A wide box's common gains: twice the default widths."""

DESIGN: dict[str, tuple[str, dict[str, Any]]] = {
    "s2-light": (
        "Structure 2, light drive (T1 0.1 s, T2n 0.15 s, Tc 0.0015 s)",
        {"structure": 2, "plant": {"T1": 0.1, "T2n": 0.15, "Tc": 0.0015}},
    ),
    "s3-transport": (
        "Structure 3, transport delay",
        {"structure": 3, "delay": "transport"},
    ),
    "s1-observer-slow": (
        "Structure 1, slow observer (omega 45 rad/s)",
        {"structure": 1, "observer": {"omega": 45.0}},
    ),
    "s1-noise": (
        "Structure 1, noise sigma 0.01 p.u. on the measured speed",
        {"structure": 1, "scenario": {"noise_sigma": 0.01}},
    ),
    "s3-squared": ("Structure 3, squared errors", {"structure": 3, "error": "squared"}),
    "s2-scenario": (
        "Structure 2, 0.25 p.u. reference step, half load at 0.6 s, 1.2 s horizon",
        {
            "structure": 2,
            "scenario": {"wref": 0.25, "load": 0.5, "load_time": 0.6, "horizon": 1.2},
        },
    ),
    "s3-narrow": (
        "Structure 3, narrow box (kp 15-30, ki 100-250, k1 -0.5-0, k7 ±0.005, td 0.05-0.203)",
        {
            "structure": 3,
            "bounds": {
                "kp": [15, 30],
                "ki": [100, 250],
                "k1": [-0.5, 0],
                "k7": [-0.005, 0.005],
                "td": [0.05, 0.203],
            },
        },
    ),
    "s1-long-soft": (
        "Structure 1, soft shaft (Tc 0.008 s), 4 s horizon, load at 2 s",
        {"structure": 1, "plant": {"Tc": 0.008}, "scenario": {"horizon": 4.0, "load_time": 2.0}},
    ),
}
"""The held-out suite's design part: ``auto`` may be tuned on these."""

HELD_OUT: dict[str, tuple[str, dict[str, Any]]] = {
    "s3-lag-heavy": (
        "Structure 3 (lag), heavy drive (T1 0.35 s, T2n 0.9 s, Tc 0.004 s)",
        {"structure": 3, "delay": "lag", "plant": {"T1": 0.35, "T2n": 0.9, "Tc": 0.004}},
    ),
    "s2-observer-fast": (
        "Structure 2, fast observer (omega 180 rad/s, xi 0.7)",
        {"structure": 2, "observer": {"omega": 180.0, "xi": 0.7}},
    ),
    "s1-squared-wide": (
        "Structure 1, squared errors, wide box (kp 0-60, ki 0-600, k1 ±1, k4 ±0.1)",
        {"structure": 1, "error": "squared", "bounds": {**_WIDE, "k4": [-0.1, 0.1]}},
    ),
    "s3-transport-noise": (
        "Structure 3, transport delay, T2n 0.5 s, noise sigma 0.005 p.u.",
        {
            "structure": 3,
            "delay": "transport",
            "plant": {"T2n": 0.5},
            "scenario": {"noise_sigma": 0.005},
        },
    ),
    "s1-stiff": (
        "Structure 1, stiff shaft, small motor (T1 0.15 s, Tc 0.001 s)",
        {"structure": 1, "plant": {"T1": 0.15, "Tc": 0.001}},
    ),
    "s2-wide": (
        "Structure 2, wide box (kp 0-60, ki 0-600, k1 ±1, k7 ±0.02)",
        {"structure": 2, "bounds": {**_WIDE, "k7": [-0.02, 0.02]}},
    ),
    "s3-lag-soft": (
        "Structure 3 (lag), soft shaft (Tc 0.01 s, T2n 0.4 s), observer omega 60 rad/s",
        {
            "structure": 3,
            "delay": "lag",
            "plant": {"T2n": 0.4, "Tc": 0.01},
            "observer": {"omega": 60.0},
        },
    ),
    "s2-squared-noise": (
        "Structure 2, squared errors, noise sigma 0.01 p.u.",
        {"structure": 2, "error": "squared", "scenario": {"noise_sigma": 0.01}},
    ),
    "s3-transport-scenario": (
        "Structure 3, transport delay, 0.05 p.u. reference step, rated load at 0.5 s, 1 s horizon",
        {
            "structure": 3,
            "delay": "transport",
            "scenario": {"wref": 0.05, "load": 1.0, "load_time": 0.5, "horizon": 1.0},
        },
    ),
    "s1-narrow-light": (
        "Structure 1, light drive (T1 0.12 s, T2n 0.2 s), narrow box (kp 5-20, ki 50-150, "
        "k1 ±0.2, k4 ±0.02)",
        {
            "structure": 1,
            "plant": {"T1": 0.12, "T2n": 0.2},
            "bounds": {"kp": [5, 20], "ki": [50, 150], "k1": [-0.2, 0.2], "k4": [-0.02, 0.02]},
        },
    ),
}
"""The held-out suite's held-out part: fixed with the split before ``auto`` was changed, and
not run with ``auto`` until its design was frozen (``auto`` is judged on it, never tuned on it)."""

FRESH: dict[str, tuple[str, dict[str, Any]]] = {
    "s1-friction": (
        "Structure 1, Coulomb and viscous friction on both masses (c1 0.02, c2 0.01, b1 0.01, "
        "b2 0.005 p.u.)",
        {"structure": 1, "plant": {"c1": 0.02, "c2": 0.01, "b1": 0.01, "b2": 0.005}},
    ),
    "s3-encoder": (
        "Structure 3, 36,000-pulse encoder (rated 157 rad/s), one sample of computation delay",
        {
            "structure": 3,
            "scenario": {"encoder_pulses": 36000, "rated_speed": 157.0, "delay_samples": 1},
        },
    ),
    "s2-heavy-stiff": (
        "Structure 2, heavy stiff drive (T1 0.3 s, T2n 0.8 s, Tc 0.0012 s)",
        {"structure": 2, "plant": {"T1": 0.3, "T2n": 0.8, "Tc": 0.0012}},
    ),
    "s1-observer-underdamped": (
        "Structure 1, underdamped observer (omega 120 rad/s, xi 0.5)",
        {"structure": 1, "observer": {"omega": 120.0, "xi": 0.5}},
    ),
    "s3-transport-light": (
        "Structure 3, transport delay, light drive (T1 0.12 s, T2n 0.2 s)",
        {"structure": 3, "delay": "transport", "plant": {"T1": 0.12, "T2n": 0.2}},
    ),
    "s2-noise-long": (
        "Structure 2, noise sigma 0.005 p.u., 3 s horizon, load at 1.5 s",
        {"structure": 2, "scenario": {"noise_sigma": 0.005, "horizon": 3.0, "load_time": 1.5}},
    ),
    "s1-squared-scenario": (
        "Structure 1, squared errors, 0.5 p.u. reference step, 0.8 load at 0.4 s, 1 s horizon",
        {
            "structure": 1,
            "error": "squared",
            "scenario": {"wref": 0.5, "load": 0.8, "load_time": 0.4, "horizon": 1.0},
        },
    ),
    "s3-wide-noise": (
        "Structure 3, wide box (kp 0-60, ki 0-600, k1 ±1, k7 ±0.02, td 0.001-0.4), noise sigma "
        "0.005 p.u.",
        {
            "structure": 3,
            "bounds": {**_WIDE, "k7": [-0.02, 0.02], "td": [0.001, 0.4]},
            "scenario": {"noise_sigma": 0.005},
        },
    ),
    "s2-narrow": (
        "Structure 2, narrow box (kp 10-25, ki 100-200, k1 ±0.3, k7 ±0.005)",
        {
            "structure": 2,
            "bounds": {"kp": [10, 25], "ki": [100, 200], "k1": [-0.3, 0.3], "k7": [-0.005, 0.005]},
        },
    ),
    "s1-soft-heavy": (
        "Structure 1, soft shaft, heavy drive (T1 0.25 s, T2n 0.6 s, Tc 0.006 s)",
        {"structure": 1, "plant": {"T1": 0.25, "T2n": 0.6, "Tc": 0.006}},
    ),
    "s3-current-loop": (
        "Structure 3 (lag), 2 ms current loop, one sample of computation delay",
        {"structure": 3, "plant": {"Ti": 0.002}, "scenario": {"delay_samples": 1}},
    ),
    "s2-inertia-wide": (
        "Structure 2, robust inertia 5 x T2n instead of 3.6",
        {"structure": 2, "inertia": [1.0, 5.0]},
    ),
}
"""A third part, held out from every change since: fixed (and committed) in the eighth session
before ``auto`` was changed again, when the first held-out part had been run by three versions of
``auto``; it adds the bench's imperfections (friction, encoder, current loop, computation delay)
and another inertia pair. ``auto`` is judged on it, never tuned on it."""

FOURTH: dict[str, tuple[str, dict[str, Any]]] = {
    "s1-damped": (
        "Structure 1, shaft damping Dc 0.02 p.u.",
        {"structure": 1, "plant": {"Dc": 0.02}},
    ),
    "s2-torque-limit": (
        "Structure 2, torque limit 1.5 p.u. instead of 3",
        {"structure": 2, "plant": {"torque_limit": 1.5}},
    ),
    "s3-transport-heavy": (
        "Structure 3, transport delay, heavy drive (T1 0.3 s, T2n 0.7 s)",
        {"structure": 3, "delay": "transport", "plant": {"T1": 0.3, "T2n": 0.7}},
    ),
    "s1-weights": (
        "Structure 1, other weights of eq. (23) (speed terms 1.0, 0.4, 0.8, 0.8; torque 0.4)",
        {
            "structure": 1,
            "weights": {
                "tracking": 1.0,
                "torsion": 0.4,
                "effort_nominal": 0.4,
                "effort_robust": 0.4,
            },
        },
    ),
    "s2-current-friction": (
        "Structure 2, 1 ms current loop, Coulomb friction (c1 0.01, c2 0.02 p.u.)",
        {"structure": 2, "plant": {"Ti": 0.001, "c1": 0.01, "c2": 0.02}},
    ),
    "s1-inertia-narrow": (
        "Structure 1, robust inertia 2 x T2n instead of 3.6",
        {"structure": 1, "inertia": [1.0, 2.0]},
    ),
    "s3-lag-observer-fast": (
        "Structure 3 (lag), observer omega 150 rad/s, xi 0.8",
        {"structure": 3, "delay": "lag", "observer": {"omega": 150.0, "xi": 0.8}},
    ),
    "s2-small-steps": (
        "Structure 2, 0.1 p.u. reference step, 0.3 load at 0.8 s, 1.6 s horizon",
        {
            "structure": 2,
            "scenario": {"wref": 0.1, "load": 0.3, "load_time": 0.8, "horizon": 1.6},
        },
    ),
    "s1-encoder-noise": (
        "Structure 1, 10,000-pulse encoder (rated 157 rad/s), noise sigma 0.002 p.u.",
        {
            "structure": 1,
            "scenario": {"encoder_pulses": 10000, "rated_speed": 157.0, "noise_sigma": 0.002},
        },
    ),
    "s3-squared-wide": (
        "Structure 3, squared errors, wide box (kp 0-60, ki 0-600, k1 ±1, k7 ±0.02, td 0.001-0.4)",
        {
            "structure": 3,
            "error": "squared",
            "bounds": {**_WIDE, "k7": [-0.02, 0.02], "td": [0.001, 0.4]},
        },
    ),
    "s2-scenario-worst": (
        "Structure 2, the worst of a scenario set (inertia 1, 2.5, 4 x T2n; Tc 0.0013, 0.0026, "
        "0.0039 s)",
        {
            "structure": 2,
            "scenarios": {
                "inertia": [1.0, 2.5, 4.0],
                "plant.Tc": [0.0013, 0.0026, 0.0039],
                "aggregate": "worst",
            },
        },
    ),
    "s3-lag-long-light": (
        "Structure 3 (lag), light drive (T1 0.1 s, T2n 0.25 s), 3 s horizon, load at 1.5 s",
        {
            "structure": 3,
            "delay": "lag",
            "plant": {"T1": 0.1, "T2n": 0.25},
            "scenario": {"horizon": 3.0, "load_time": 1.5},
        },
    ),
}
"""A fourth part, held out from the tenth session's change (a first phase of half the budget,
measured on it and then reverted): fixed (and committed) before that change was measured on it,
when every problem of the first three parts had been seen by some version of ``auto``; it adds
shaft damping, a torque limit, other weights of eq. (23), a quantised and noisy speed on
Structure 1, and a worst-case scenario set. ``auto`` is judged on it, never tuned on it."""

FIFTH: dict[str, tuple[str, dict[str, Any]]] = {
    "s1-shaft-limit": (
        "Structure 1, shaft torque peak at most 2.5 p.u.",
        {"structure": 1, "limits": {"shaft_torque_peak": 2.5}},
    ),
    "s3-settling-limit": (
        "Structure 3, 2 % settling time at most 0.6 s",
        {"structure": 3, "limits": {"settling_time": 0.6}},
    ),
    "s2-damping-limit": (
        "Structure 2, closed-loop damping ratio at least 0.4",
        {"structure": 2, "limits": {"min_damping": 0.4}},
    ),
    "s1-torque-peak": (
        "Structure 1, motor torque peak at most 2.5 p.u., no overshoot",
        {"structure": 1, "limits": {"torque_peak": 2.5, "overshoot": 0.0}},
    ),
    "s3-transport-shaft-limit": (
        "Structure 3, transport delay, shaft torque peak at most 2 p.u.",
        {"structure": 3, "delay": "transport", "limits": {"shaft_torque_peak": 2.0}},
    ),
    "s2-time-at-limit": (
        "Structure 2, at most 5 ms with the torque at its limit",
        {"structure": 2, "limits": {"time_at_torque_limit": 0.005}},
    ),
    "s1-scenario-cvar": (
        "Structure 1, CVaR at 0.75 of a scenario set (inertia 1-4 x T2n; Tc 0.002, 0.0032 s)",
        {
            "structure": 1,
            "scenarios": {
                "inertia": [1.0, 2.0, 3.0, 4.0],
                "plant.Tc": [0.002, 0.0032],
                "aggregate": "cvar",
                "cvar_level": 0.75,
            },
        },
    ),
    "s3-scenario-friction": (
        "Structure 3, the mean over Coulomb (c1 0, 0.02) and viscous (b1 0, 0.01 p.u.) friction",
        {
            "structure": 3,
            "scenarios": {"plant.c1": [0.0, 0.02], "plant.b1": [0.0, 0.01], "aggregate": "mean"},
        },
    ),
    "s2-viscous-damped": (
        "Structure 2, viscous friction (b1 0.02, b2 0.01 p.u.), shaft damping Dc 0.01 p.u.",
        {"structure": 2, "plant": {"b1": 0.02, "b2": 0.01, "Dc": 0.01}},
    ),
    "s3-lag-encoder": (
        "Structure 3 (lag), 20,000-pulse encoder (rated 157 rad/s), two samples of delay",
        {
            "structure": 3,
            "delay": "lag",
            "scenario": {"encoder_pulses": 20000, "rated_speed": 157.0, "delay_samples": 2},
        },
    ),
    "s2-squared-damping": (
        "Structure 2, squared errors, closed-loop damping ratio at least 0.2",
        {"structure": 2, "error": "squared", "limits": {"min_damping": 0.2}},
    ),
    "s1-heavy-long-noise": (
        "Structure 1, heavy drive (T1 0.3 s, T2n 0.8 s), 3 s horizon, load at 1.5 s, noise "
        "sigma 0.003 p.u.",
        {
            "structure": 1,
            "plant": {"T1": 0.3, "T2n": 0.8},
            "scenario": {"horizon": 3.0, "load_time": 1.5, "noise_sigma": 0.003},
        },
    ),
    "s3-scenario-worst-inertia": (
        "Structure 3, the worst of a scenario set (inertia 1, 2, 3.6, 5 x T2n)",
        {"structure": 3, "scenarios": {"inertia": [1.0, 2.0, 3.6, 5.0], "aggregate": "worst"}},
    ),
}
"""A fifth part, fixed (and committed) in the eleventh session before ``auto`` was run on it,
when the benchmark first scored limits (before, it scored every problem unconstrained): seven
variants with limits — each active, the unconstrained optimum of plain CMA-ES at 1000
evaluations violating it (shaft and motor torque peaks, settling time, damping, time at the
torque limit; checked when the part was chosen) — CVaR and mean scenario sets, a second
worst-case set, viscous friction with damping, a lag with an encoder and two samples of delay,
a heavy noisy drive on a long horizon. ``auto`` is judged on it, never tuned on it."""

_NARROW_S1 = {"kp": [10, 25], "ki": [100, 200], "k1": [0, 0.3], "k4": [-0.01, 0.01]}
"""``s1-narrow``'s box."""

SIXTH: dict[str, tuple[str, dict[str, Any]]] = {
    "s2-shaft-limit-heavy": (
        "Structure 2, heavy drive (T1 0.3 s, T2n 0.8 s), shaft torque peak at most 2.5 p.u.",
        {"structure": 2, "plant": {"T1": 0.3, "T2n": 0.8}, "limits": {"shaft_torque_peak": 2.5}},
    ),
    "s3-lag-torque-limit": (
        "Structure 3 (lag), motor torque peak at most 2.2 p.u.",
        {"structure": 3, "delay": "lag", "limits": {"torque_peak": 2.2}},
    ),
    "s1-damping-limit": (
        "Structure 1, closed-loop damping ratio at least 0.42",
        {"structure": 1, "limits": {"min_damping": 0.42}},
    ),
    "s2-noise-shaft-limit": (
        "Structure 2, noise sigma 0.005 p.u., shaft torque peak at most 2.8 p.u.",
        {
            "structure": 2,
            "scenario": {"noise_sigma": 0.005},
            "limits": {"shaft_torque_peak": 2.8},
        },
    ),
    "s3-squared-shaft-limit": (
        "Structure 3, squared errors, shaft torque peak at most 1.4 p.u.",
        {"structure": 3, "error": "squared", "limits": {"shaft_torque_peak": 1.4}},
    ),
    "s1-scenario-shaft-limit": (
        "Structure 1, the mean of a scenario set (inertia 1, 3.6 x T2n; Tc 0.0026, 0.0039 s), "
        "shaft torque peak at most 3 p.u. in every scenario",
        {
            "structure": 1,
            "scenarios": {"inertia": [1.0, 3.6], "plant.Tc": [0.0026, 0.0039], "aggregate": "mean"},
            "limits": {"shaft_torque_peak": 3.0},
        },
    ),
    "s2-light-settling-limit": (
        "Structure 2, light drive (T1 0.1 s, T2n 0.15 s, Tc 0.0015 s), settling time at most "
        "0.33 s",
        {
            "structure": 2,
            "plant": {"T1": 0.1, "T2n": 0.15, "Tc": 0.0015},
            "limits": {"settling_time": 0.33},
        },
    ),
    "s3-wide-time-at-limit": (
        "Structure 3, wide box (kp 0-60, ki 0-600, k1 ±1, k7 ±0.02, td 0.001-0.4), at most "
        "20 ms with the torque at its limit",
        {
            "structure": 3,
            "bounds": {**_WIDE, "k7": [-0.02, 0.02], "td": [0.001, 0.4]},
            "limits": {"time_at_torque_limit": 0.02},
        },
    ),
    "s1-friction-torque-limit": (
        "Structure 1, Coulomb and viscous friction on the motor (c1 0.02, b1 0.01 p.u.), motor "
        "torque peak at most 2 p.u.",
        {"structure": 1, "plant": {"c1": 0.02, "b1": 0.01}, "limits": {"torque_peak": 2.0}},
    ),
    "s2-shaft-damping-limits": (
        "Structure 2, shaft torque peak at most 3.2 p.u. and damping ratio at least 0.25",
        {"structure": 2, "limits": {"shaft_torque_peak": 3.2, "min_damping": 0.25}},
    ),
    "s3-transport-settling-limit": (
        "Structure 3, transport delay, settling time at most 0.6 s",
        {"structure": 3, "delay": "transport", "limits": {"settling_time": 0.6}},
    ),
    "s1-narrow-shaft-limit": (
        "Structure 1, narrow box (kp 10-25, ki 100-200, k1 0-0.3, k4 ±0.01), shaft torque peak "
        "at most 3.2 p.u.",
        {"structure": 1, "bounds": _NARROW_S1, "limits": {"shaft_torque_peak": 3.2}},
    ),
}
"""A sixth part, all with limits, fixed (and committed) in the eleventh session right after the
fifth part's first run had shown ``auto`` behind plain CMA-ES on every cell with limits, and
before any change for limits was designed or measured: ``auto``'s handling of limits is chosen
on the fifth part and judged on this one. Every limit is active (plain CMA-ES's unconstrained
optimum at 1000 evaluations violates it; checked when the part was chosen) and feasible (plain
CMA-ES under the limits found feasible gains at 1000 evaluations). A damping limit with the
transport delay was replaced, before any of its results were read, by a settling-time limit: the
damping ratio of that loop (its eigenvalues with the delay's states) costs about 0.1 s per
candidate on this host, 1-2 hours for the part."""

SEVENTH: dict[str, tuple[str, dict[str, Any]]] = {
    "s1-light-damped": (
        "Structure 1, light drive (T1 0.12 s, T2n 0.2 s), shaft damping Dc 0.01 p.u.",
        {"structure": 1, "plant": {"T1": 0.12, "T2n": 0.2, "Dc": 0.01}},
    ),
    "s2-soft": ("Structure 2, soft shaft (Tc 0.008 s)", {"structure": 2, "plant": {"Tc": 0.008}}),
    "s3-transport-soft": (
        "Structure 3, transport delay, soft shaft (Tc 0.006 s)",
        {"structure": 3, "delay": "transport", "plant": {"Tc": 0.006}},
    ),
    "s1-observer-fast-noise": (
        "Structure 1, fast observer (omega 160, xi 0.8), noise sigma 0.004 p.u.",
        {
            "structure": 1,
            "observer": {"omega": 160.0, "xi": 0.8},
            "scenario": {"noise_sigma": 0.004},
        },
    ),
    "s3-lag-squared": (
        "Structure 3 (lag), squared errors",
        {"structure": 3, "delay": "lag", "error": "squared"},
    ),
    "s2-squared-heavy": (
        "Structure 2, squared errors, heavy drive (T1 0.3 s, T2n 0.7 s)",
        {"structure": 2, "error": "squared", "plant": {"T1": 0.3, "T2n": 0.7}},
    ),
    "s2-scenario-mean-damping": (
        "Structure 2, the mean of a scenario set (inertia 1, 3 x T2n; Dc 0, 0.02 p.u.)",
        {
            "structure": 2,
            "scenarios": {"inertia": [1.0, 3.0], "plant.Dc": [0.0, 0.02], "aggregate": "mean"},
        },
    ),
    "s3-transport-wide": (
        "Structure 3, transport delay, wide box (kp 0-60, ki 0-600, k1 ±1, k7 ±0.02, td 0.001-0.4)",
        {
            "structure": 3,
            "delay": "transport",
            "bounds": {**_WIDE, "k7": [-0.02, 0.02], "td": [0.001, 0.4]},
        },
    ),
    "s2-current-noise": (
        "Structure 2, current loop (Ti 2 ms), noise sigma 0.003 p.u.",
        {"structure": 2, "plant": {"Ti": 0.002}, "scenario": {"noise_sigma": 0.003}},
    ),
    "s1-long-load": (
        "Structure 1, reference 0.5, load 0.8 p.u. at 1 s, 2.5 s horizon",
        {"structure": 1, "scenario": {"wref": 0.5, "load": 0.8, "load_time": 1.0, "horizon": 2.5}},
    ),
    "s2-light-torque-limit": (
        "Structure 2, light drive (T1 0.12 s, T2n 0.2 s), motor torque peak at most 2.4 p.u.",
        {"structure": 2, "plant": {"T1": 0.12, "T2n": 0.2}, "limits": {"torque_peak": 2.4}},
    ),
    "s3-noise-shaft-limit": (
        "Structure 3, noise sigma 0.004 p.u., shaft torque peak at most 2.6 p.u.",
        {
            "structure": 3,
            "scenario": {"noise_sigma": 0.004},
            "limits": {"shaft_torque_peak": 2.6},
        },
    ),
    "s1-heavy-damping-limit": (
        "Structure 1, heavy drive (T1 0.3 s, T2n 0.8 s), closed-loop damping ratio at least 0.4",
        {"structure": 1, "plant": {"T1": 0.3, "T2n": 0.8}, "limits": {"min_damping": 0.4}},
    ),
}
"""A seventh part, fixed (and committed) in the twelfth session before ``auto`` was run on any of
it, while a large-budget change (a later first polish) was being measured on the first six
parts; that change was not adopted (docs/auto.md), and this part was run once with ``auto``
unchanged since the eleventh session. Ten problems without limits (a light
damped drive, a soft shaft on Structure 2 and, with the transport delay, on Structure 3, a fast
observer with noise, the lag with squared errors, squared errors on a heavy drive, the mean over
inertia and shaft damping, the transport delay in the wide box, a current loop with noise, a
long horizon with a late load step) and three with active limits: the unconstrained optimum of
plain CMA-ES at 1000 evaluations (seed 0) violates each (by 0.25, 0.28 and 0.20), and plain
CMA-ES under the limits found feasible gains at 1000 evaluations. A settling-time limit of
0.8 s on the heavy drive of Structure 1, chosen first, was replaced by its damping limit before
any result but that check had been read: plain CMA-ES found no gains settling within 0.95 s."""

PARTS: dict[str, dict[str, tuple[str, dict[str, Any]]]] = {
    "design": DESIGN,
    "held-out": HELD_OUT,
    "fresh": FRESH,
    "fourth": FOURTH,
    "fifth": FIFTH,
    "sixth": SIXTH,
    "seventh": SEVENTH,
}
"""The held-out suite's parts, in the order they were fixed."""

SUITES: dict[str, dict[str, tuple[str, dict[str, Any]]]] = {
    "paper": PAPER,
    **PARTS,
    "suite": {key: variant for part in PARTS.values() for key, variant in part.items()},
}
"""``--suite``: the paper's problems, one part of the held-out suite, or all six."""

REFERENCE = (("cmaes", (0, 1, 2)), ("de", (0, 1)))
"""Long reference runs per problem: optimiser and the seeds of ``default_rng(seed)``."""

PEERS = ("cmaes", "tpe", "de")
"""The peers ``auto``'s targets are judged against (``tpe``: Optuna's, benchmark-only)."""

_SEED_LIMIT = 2**32
"""Optuna's samplers take integer seeds in ``[0, 2**32)``."""


def study_objective(problem: Problem) -> Objective:
    """The objective the service's runs of ``problem`` minimise, in one chunk.

    J, or under the problem's ``"limits"`` the ``Constrained`` scores the optimisers rank
    feasibility-first (:func:`drivetune.jobs.chunks.chunked_objective`): the benchmark tunes and
    judges a constrained variant as a study would, not unconstrained.
    """
    if problem.objectives:
        raise ValueError("the benchmark scores single-objective problems only")
    return chunked_objective(problem, threads=1, should_stop=None)


def ranked_objective(problem: Problem) -> Callable[[np.ndarray], np.ndarray]:
    """:func:`study_objective` as one value per candidate: J, or the ranking value under limits
    (``offset + violation`` for infeasible gains, above every feasible J) — what a peer without
    a notion of limits (TPE) is told, and what the benchmark's gaps are computed on."""
    objective = study_objective(problem)

    def ranked(X: np.ndarray) -> np.ndarray:
        scores = objective(X)
        return scores.ranking() if isinstance(scores, Constrained) else np.asarray(scores)

    return ranked


def tpe_run(problem: Problem, budget: int, rng: np.random.Generator) -> float:
    """Best value of Optuna's TPE sampler at its defaults, one trial per evaluation.

    A benchmark-only peer (optuna is a dev dependency): the sampler's seed is drawn from ``rng``;
    it is told :func:`ranked_objective`'s values.
    """
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=int(rng.integers(_SEED_LIMIT)))
    study = optuna.create_study(sampler=sampler)
    objective = ranked_objective(problem)
    best = np.inf
    for _ in range(budget):
        trial = study.ask()
        x = np.array([[trial.suggest_float(name, lo, hi) for name, lo, hi in problem.bounds]])
        value = float(objective(x)[0])
        study.tell(trial, value)
        best = min(best, value)
    return best


def run_once(
    problem: Problem, name: str, budget: int, rng: np.random.Generator, config: dict[str, Any]
) -> float:
    """The best value of one run of ``name`` (a registered optimiser, or ``tpe``) on
    ``problem``: J, or under limits the ranking value of :func:`ranked_objective`."""
    if name == "tpe":
        return tpe_run(problem, budget, rng)
    result = minimize(
        name,
        study_objective(problem),
        problem.bounds_array,
        budget=Budget(budget),
        rng=rng,
        config=config,
    )
    if problem.limits is None or result.feasible:
        return float(result.fun)
    return ranking_offset(problem) + result.violation


Task = tuple[str, str, int, int, bool]
"""``(problem key, optimiser, budget, seed index, reference?)``: one run of the benchmark."""

_PROBLEMS: dict[str, Problem] = {}
"""Per worker process: the problems built so far, by key."""


def _run_task(task: Task, data: dict[str, Any], seed: int, runs: int, configs: Any) -> float:
    key, name, budget, index, reference = task
    problem = _PROBLEMS.get(key)
    if problem is None:
        problem = _PROBLEMS[key] = Problem.from_dict(data)
    if reference:
        return run_once(problem, name, budget, np.random.default_rng(index), {})
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(runs)[index])
    return run_once(problem, name, budget, rng, configs.get(name, {}))


def problem_runs(
    pool: Executor,
    key: str,
    data: dict[str, Any],
    names: Sequence[str],
    args: argparse.Namespace,
    configs: dict[str, dict[str, Any]],
) -> tuple[list[tuple[str, int, float]], dict[tuple[str, int], np.ndarray]]:
    """The reference runs ``(optimiser, seed, J)`` and the table's J by ``(optimiser, budget)``.

    ``tpe`` runs only its first ``--tpe-runs`` seeds (one count per budget, the last repeated).
    """
    tasks: list[Task] = [
        (key, name, args.reference_budget, s, True) for name, seeds in REFERENCE for s in seeds
    ]
    for name in names:
        for position, budget in enumerate(args.budgets):
            runs = args.runs
            if name == "tpe":
                runs = min(runs, args.tpe_runs[min(position, len(args.tpe_runs) - 1)])
            tasks += [(key, name, budget, i, False) for i in range(runs)]
    values = list(
        pool.map(
            _run_task,
            tasks,
            *zip(*[(data, args.seed, args.runs, configs)] * len(tasks), strict=True),
        )
    )
    references = [(t[1], t[3], j) for t, j in zip(tasks, values, strict=True) if t[4]]
    table: dict[tuple[str, int], list[float]] = {}
    for t, j in zip(tasks, values, strict=True):
        if not t[4]:
            table.setdefault((t[1], t[2]), []).append(j)
    return references, {cell: np.array(v) for cell, v in table.items()}


def gap_row(values: np.ndarray, best: float) -> list[str]:
    """Worst and median gap (%), the counts within 0.1 % and 0.01 % of ``best``, and the count
    of far-off runs (more than :data:`SMALL_BUDGET_GAP` off)."""
    gaps = values / best - 1.0
    n = values.size
    return [
        f"{100 * gaps.max():.4f} %",
        f"{100 * np.median(gaps):.5f} %",
        f"{int((gaps <= 1e-3).sum())}/{n}",
        f"{int((gaps <= 1e-4).sum())}/{n}",
        f"{int((gaps > SMALL_BUDGET_GAP).sum())}/{n}",
    ]


SMALL_BUDGET = 100
"""At this budget no run of ``auto`` may be more than :data:`SMALL_BUDGET_GAP` off."""

SMALL_BUDGET_GAP = 0.05

GAP_RESOLUTION = 1e-9
"""Gaps this close compare as equal: the reference runs agree to 10 digits, no closer."""


def verdict(gaps: dict[str, np.ndarray], budget: int) -> tuple[list[str], bool]:
    """The targets of ``auto`` at one budget of one problem: cells of the row, and all met.

    Median gap at most plain CMA-ES's; worst gap at most 1.5 × the best peer's worst; at
    :data:`SMALL_BUDGET`, worst gap at most 5 % or, where no peer has every run within 5 %, at
    most the best peer's worst.
    """
    auto = gaps["auto"]
    worst = {p: float(gaps[p].max()) for p in PEERS if p in gaps}
    best_peer = min(worst, key=worst.__getitem__)
    median_ok = float(np.median(auto)) <= float(np.median(gaps["cmaes"])) + GAP_RESOLUTION
    worst_ok = auto.max() <= 1.5 * worst[best_peer] + GAP_RESOLUTION
    cells = [
        f"{100 * np.median(auto):.4f} % vs {100 * np.median(gaps['cmaes']):.4f} %"
        + ("" if median_ok else " ✗"),
        f"{100 * auto.max():.4f} % vs 1.5 × {100 * worst[best_peer]:.4f} % ({best_peer})"
        + ("" if worst_ok else " ✗"),
    ]
    small_ok = True
    if budget == SMALL_BUDGET:
        limit = SMALL_BUDGET_GAP if worst[best_peer] <= SMALL_BUDGET_GAP else worst[best_peer]
        small_ok = auto.max() <= limit + GAP_RESOLUTION
        cells.append(f"≤ {100 * limit:.2f} %" + ("" if small_ok else " ✗"))
    else:
        cells.append("—")
    return cells, median_ok and worst_ok and small_ok


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--suite", choices=list(SUITES), default="paper")
    parser.add_argument("--problems", default="", help="comma-separated keys (all of the suite)")
    parser.add_argument("--optimizers", default="cmaes,auto", help="registered names, or tpe")
    parser.add_argument("--budgets", type=int, nargs="+", default=[100, 300, 1000])
    parser.add_argument("--runs", type=int, default=12)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--reference-budget", type=int, default=20000)
    parser.add_argument("--jobs", type=int, default=1, help="worker processes")
    parser.add_argument(
        "--tpe-runs",
        type=int,
        nargs="+",
        default=[12],
        help="tpe's runs at each budget, the last repeated (TPE's cost grows with its trials)",
    )
    parser.add_argument(
        "--config",
        action="append",
        default=[],
        metavar="NAME:KEY=VALUE,...",
        help="configuration overrides of one optimiser (repeatable)",
    )
    args = parser.parse_args(argv)
    names = [n for n in args.optimizers.split(",") if n]
    configs: dict[str, dict[str, Any]] = {}
    for item in args.config:
        name, _, text = item.partition(":")
        configs[name] = parse_config_overrides(text, name)
    suite = SUITES[args.suite]
    keys = [k for k in args.problems.split(",") if k] or list(suite)
    judged = "auto" in names and "cmaes" in names and any(p in names for p in PEERS)

    print(
        f"# auto_tuner --suite {args.suite}: {args.runs} runs (seed {args.seed}), budgets "
        f"{args.budgets}, optimisers {names} {configs or ''}"
        + (f"; tpe runs {args.tpe_runs} at budgets {args.budgets}" if "tpe" in names else "")
    )
    print(
        f"# python {platform.python_version()}, {args.jobs} worker process(es), load average at "
        f"start {' '.join(f'{v:.2f}' for v in os.getloadavg())}"
    )
    started = time.perf_counter()
    rows: list[str] = []
    met = 0
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for key in keys:
            label, data = suite[key]
            references, values = problem_runs(pool, key, data, names, args, configs)
            best = min(
                min(j for _, _, j in references), min(float(v.min()) for v in values.values())
            )
            print(f"\n## {key}: {label}\n")
            print(f"problem: {data}")
            print(
                f"reference runs ({args.reference_budget} evaluations): "
                + ", ".join(f"{n} seed {s}: {j:.10f}" for n, s, j in references)
            )
            print(f"best known J: {best:.10f}\n")
            print(
                "| optimiser | budget | worst gap | median gap | within 0.1 % | within 0.01 % "
                "| beyond 5 % |"
            )
            print("|---|---|---|---|---|---|---|")
            for (name, budget), v in values.items():
                print(f"| {name} | {budget} | " + " | ".join(gap_row(v, best)) + " |")
            if judged:
                for budget in args.budgets:
                    gaps = {
                        n: values[(n, budget)] / best - 1.0 for n in names if (n, budget) in values
                    }
                    cells, ok = verdict(gaps, budget)
                    met += ok
                    rows.append(f"| {key} | {budget} | " + " | ".join(cells) + " |")
            sys.stdout.flush()
    if judged:
        print(f"\n## targets of auto: {met} of {len(rows)} cells met (✗: missed)\n")
        print(
            "| problem | budget | median: auto vs cmaes | worst: auto vs 1.5 × best peer | "
            "at 100: worst auto within |"
        )
        print("|---|---|---|---|---|")
        print("\n".join(rows))
    print(
        f"\n# {time.perf_counter() - started:.0f} s; load average at end "
        f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}"
    )
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench.provenance import measured

    raise SystemExit(measured(main))
