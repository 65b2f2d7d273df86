"""The one seeding scheme: every run's random numbers derive from its study's seed.

Run ``i`` of a study with seed ``s`` and ``n`` runs draws its random numbers from
``numpy.random.default_rng(SeedSequence(s).spawn(n)[i])``. The child depends only on ``s`` and
``i`` (its spawn key is ``(i,)``), so a run re-executed after a crash, on any worker, reproduces
the same numbers bit for bit. The integer stored in ``runs.seed`` is the first 63 bits of the
child's generated state: a compact, reproducible identifier of the run's stream.

The repeatability benchmark runs many studies at once, one per *cell* (structure × optimiser
label), and needs their streams independent of each other and of which other cells were asked
for. It therefore does not give every cell the root seed (that would hand run ``i`` of every
optimiser the same stream: common random numbers, correlated samples) but the study seed
:func:`cell_study_seed` — the first 63 bits of ``SeedSequence(root, spawn_key=(structure,
crc32(label)))``'s state. Inside a cell, runs follow the scheme above, so any benchmark run is
reproduced by submitting its cell as a study with that seed.
"""

from __future__ import annotations

import zlib

import numpy as np

from drivetune.jobs.errors import InvalidJobArgument


def run_seed_sequence(study_seed: int, runs: int, index: int) -> np.random.SeedSequence:
    """Return the seed sequence of run ``index`` of a study.

    Parameters
    ----------
    study_seed
        The study seed (non-negative).
    runs
        Number of runs of the study.
    index
        Zero-based run index, ``0 <= index < runs``.

    Returns
    -------
    numpy.random.SeedSequence
        ``SeedSequence(study_seed).spawn(runs)[index]``.
    """
    if study_seed < 0:
        raise InvalidJobArgument("seed", f"must be non-negative, got {study_seed}")
    if not 0 <= index < runs:
        raise InvalidJobArgument("run_index", f"must be in [0, {runs}), got {index}")
    return np.random.SeedSequence(study_seed).spawn(runs)[index]


def run_rng(study_seed: int, runs: int, index: int) -> np.random.Generator:
    """Return the random generator of run ``index`` (see :func:`run_seed_sequence`)."""
    return np.random.default_rng(run_seed_sequence(study_seed, runs, index))


def run_seed(study_seed: int, runs: int, index: int) -> int:
    """Return the integer that identifies run ``index``'s stream (fits a signed 64-bit column)."""
    state = run_seed_sequence(study_seed, runs, index).generate_state(1, np.uint64)[0]
    return int(state) >> 1


def label_code(label: str) -> int:
    """Return the stable integer that stands for an optimiser label in a spawn key (CRC-32)."""
    return zlib.crc32(label.encode("utf-8"))


def cell_study_seed(root_seed: int, structure: int, label: str) -> int:
    """Return the study seed of one benchmark cell (see the module docstring).

    Parameters
    ----------
    root_seed
        The benchmark's seed (non-negative).
    structure
        The cell's control structure.
    label
        The cell's optimiser label (a registry name, or ``name:preset``).

    Returns
    -------
    int
        A study seed in ``[0, 2**63)``.
    """
    if root_seed < 0:
        raise InvalidJobArgument("seed", f"must be non-negative, got {root_seed}")
    sequence = np.random.SeedSequence(root_seed, spawn_key=(int(structure), label_code(label)))
    return int(sequence.generate_state(1, np.uint64)[0]) >> 1
