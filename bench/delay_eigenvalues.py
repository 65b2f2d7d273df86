"""Cost of the transport-delay loop's eigenvalues: dense ``eigvals`` against a sparse Arnoldi
solver (ARPACK, the 12 largest in modulus), by loop size.

The loop has 10 states plus td/Ts for the delay line. Dense cost grows as states³; the sparse
solver would be linear per iteration, but the delay's eigenvalues crowd a circle of nearly
equal modulus and it does not converge on them. This is why the analysis refuses loops above
``MAX_LOOP_STATES`` instead (see ``drivetune/engine/linear.py``).

    .venv/bin/python bench/delay_eigenvalues.py
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import ArpackNoConvergence, eigs

from drivetune.engine.stability import linear_loop

GAINS = {"kp": 10.0, "ki": 60.0, "k1": 0.3, "k7": 0.005}


def main() -> int:
    """Print one line per delay: states, dense time, sparse time and agreement."""
    load = " ".join(f"{v:.1f}" for v in os.getloadavg())
    print(f"# load average {load} ({os.cpu_count()} cores); Ts = 0.5 ms; one run each")
    print("td_s  states  dense_ms  rho_dense    sparse_ms  rho_sparse")
    for td in (0.05, 0.2, 0.5, 1.0):
        loop = linear_loop(3, {**GAINS, "td": td}, delay="transport")
        started = time.perf_counter()
        dense = np.linalg.eigvals(loop.F)
        dense_ms = 1000.0 * (time.perf_counter() - started)
        started = time.perf_counter()
        try:
            sparse = eigs(
                sp.csr_matrix(loop.F), k=12, which="LM", return_eigenvectors=False, maxiter=5000
            )
            rho_sparse = f"{np.abs(sparse).max():.9f}"
        except ArpackNoConvergence:
            rho_sparse = "no convergence"
        sparse_ms = 1000.0 * (time.perf_counter() - started)
        print(
            f"{td:<5g} {loop.F.shape[0]:>6}  {dense_ms:>8.0f}  {np.abs(dense).max():.9f}  "
            f"{sparse_ms:>9.0f}  {rho_sparse}"
        )
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from bench.provenance import measured

    raise SystemExit(measured(main))
