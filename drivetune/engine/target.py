"""numba's compile target for the engine's kernels: 512-bit vectors on AVX-512 hosts.

numba builds its one CPU target (and reads ``numba.config.CPU_FEATURES``) when the process's
first ``@njit`` function is decorated, so every engine module that defines compiled functions
calls :func:`prefer_512_bit_vectors` before its first decoration; whichever of them is imported
first sets the target, and the later calls find it set.
"""

from __future__ import annotations

import llvmlite.binding as llvm
from numba import config as numba_config


def prefer_512_bit_vectors() -> bool:
    """Let LLVM use 512-bit vectors on AVX-512 hosts (it prefers 256 bits by default).

    Sets numba's target features to the host's plus ``-prefer-256-bit`` (numba keys its cache
    by the target features, so cached code always matches the host). An operator's own
    ``NUMBA_CPU_FEATURES`` (or an earlier call) is left alone, and on a host without AVX-512
    nothing changes. Every benchmark prints the width the kernel was compiled to
    (``bench/provenance.py`` reads it from the compiled code); the measured effect of the
    choice, per machine, is in ``bench/results/engine.txt``. Returns whether this call set the
    preference.
    """
    if numba_config.CPU_FEATURES is not None:
        return False
    features = llvm.get_host_cpu_features().flatten()
    if "+avx512f" not in features.split(","):
        return False
    numba_config.CPU_FEATURES = features + ",-prefer-256-bit"
    return True
