"""Scores and seeded runs are the same bits whatever BLAS kernels the machine's OpenBLAS picks,
and whatever vector extensions numpy dispatches its elementwise functions to.

OpenBLAS chooses its kernels by CPU; ``OPENBLAS_CORETYPE`` forces one, so three kernel families
stand in for three machines. With ``scipy.linalg.expm`` in the discretisation, J differed in its
last bits between them (and between an Intel AVX-512 Xeon and an AMD EPYC, which failed the
gate's baseline). The optimisers written on numpy alone repeat bit for bit too; ``cmaes`` and
``auto`` do not (the ``cmaes`` library's eigendecomposition and scipy's L-BFGS-B call LAPACK and
BLAS), which docs/deployment.md says.

numpy picks its elementwise kernels by CPU too: on an AVX-512 host (``X86_V4``) ``np.exp`` runs a
SIMD implementation that differs from the C library's in the last bit of about one value in
twenty, and Structure 3's lag coefficient ``exp(−Ts/td)`` once came from it, so S3 scores
differed between this AMD EPYC (Zen 4) and the Zen 3 host the gate's baseline came from.
``NPY_DISABLE_CPU_FEATURES`` turns those kernels off, standing in for a host without them.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from typing import Any

import pytest

pytestmark = pytest.mark.slow

CORES = ("Haswell", "SandyBridge", "Prescott")

PROGRAM = """
import json
from drivetune.engine.discretize import discrete_observer, plant_matrices, zoh
from drivetune.engine.parameters import Observer
from drivetune.jobs.runner import execute_run
from drivetune.reports.repeatability.gate import objective_fingerprint
phi, gam = zoh(*plant_matrices(0.203, 0.609, 0.0026), 5e-4)
obs_a, obs_b = discrete_observer(0.203, Observer(), 5e-4)
runs = {}
from drivetune.optimizers.presets import resolve_label
for label in ("bioa", "bioa:paper", "pso", "gwo", "de", "random"):
    name, overrides = resolve_label(label)
    spec = {"problem": {"structure": 1}, "optimizer": {"name": name, "config": overrides},
            "budget": {"max_evals": 400}, "runs": 1, "seed": 3}
    result = execute_run(spec, 0)
    runs[label] = [result.J.hex(), [float(g).hex() for g in result.gains.values()]]
print(json.dumps({
    "J": objective_fingerprint((1, 3)),
    "matrices": [m.ravel().tolist() for m in (phi, gam, obs_a, obs_b)],
    "runs": runs,
}))
"""


def run_with(env: dict[str, str], program: str = PROGRAM) -> Any:
    done = subprocess.run(
        [sys.executable, "-c", program],
        env={**os.environ, **env},
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_scores_and_numpy_optimiser_runs_are_the_same_bits_under_every_blas_kernel() -> None:
    results = {core: run_with({"OPENBLAS_CORETYPE": core}) for core in CORES}
    first = results[CORES[0]]
    for core in CORES[1:]:
        for part in ("matrices", "J", "runs"):
            assert results[core][part] == first[part], f"{part}: {core} differs from {CORES[0]}"


SCORES = """
import json
import numpy as np
from drivetune.engine.problem import Problem
problem = Problem(structure=3)
box = problem.bounds_array
X = box[:, 0] + np.random.default_rng(5).random((400, box.shape[0])) * (box[:, 1] - box[:, 0])
print(json.dumps([float(v).hex() for v in problem.evaluate(X).J]))
"""


def test_scores_and_runs_do_not_depend_on_numpys_vector_kernels() -> None:
    without_avx512 = {"NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"}
    assert run_with({}, SCORES) == run_with(without_avx512, SCORES)
    default, reduced = run_with({}), run_with(without_avx512)
    for part in ("matrices", "J", "runs"):
        assert default[part] == reduced[part], part
