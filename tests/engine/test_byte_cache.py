"""The engine's caches are bounded by bytes per process (issue 27)."""

from __future__ import annotations

import numpy as np

from drivetune.engine.byte_cache import byte_bounded_cache, value_bytes
from drivetune.engine.parameters import Scenario
from drivetune.engine.problem import Problem
from drivetune.engine.simulation import SIGNAL_CACHE_BYTES, loop_matrices, scenario_signals

LONGEST = {"horizon": 20.0, "Ts": 1e-5}  # 2·10^6 samples, the most the engine accepts


def test_value_bytes_sums_the_arrays_of_a_tuple() -> None:
    assert value_bytes((np.zeros(10), (np.zeros((2, 3)), 7), "text")) == 80 + 48
    assert value_bytes(np.zeros(4, dtype=np.float32)) == 16


def test_least_recently_used_entries_go_first_and_oversized_values_are_not_kept() -> None:
    calls: list[int] = []

    @byte_bounded_cache(3 * 800)
    def block(n: int) -> np.ndarray:
        calls.append(n)
        return np.full(100, float(n))  # 800 bytes

    for n in (1, 2, 3):
        block(n)
    block(1)  # 1 is now the most recently used
    block(4)  # evicts 2, the least recently used
    assert block.cache.currsize == 2400 and len(block.cache) == 3
    block(1), block(3), block(4)
    assert calls == [1, 2, 3, 4]
    block(2)
    assert calls == [1, 2, 3, 4, 2]

    @byte_bounded_cache(100)
    def big(n: int) -> np.ndarray:
        calls.append(n)
        return np.zeros(n)

    assert big(1000).shape == (1000,) and big(1000).shape == (1000,)
    assert calls[-2:] == [1000, 1000] and big.cache.currsize == 0


def test_ten_longest_scenarios_differing_in_noise_seed_hold_at_most_the_budget() -> None:
    scenario_signals.cache_clear()
    for seed in range(10):
        wref, load, noise = scenario_signals(
            Scenario(**LONGEST, noise_sigma=0.01, noise_seed=seed), 2
        )
        assert noise.shape == (2, 2_000_000)
        assert scenario_signals.cache.currsize <= SIGNAL_CACHE_BYTES
    # one scenario (64 MB at two lanes) fits, and is reused while it is the latest
    assert len(scenario_signals.cache) == 2
    again = scenario_signals(Scenario(**LONGEST, noise_sigma=0.01, noise_seed=9), 2)
    assert again[2] is noise
    scenario_signals.cache_clear()


def test_evicted_signals_are_redrawn_bit_identically() -> None:
    scenario = Scenario(horizon=2.0, Ts=1e-5, noise_sigma=0.01, noise_seed=5)
    first = scenario_signals(scenario, 2)[2].copy()
    scenario_signals.cache_clear()
    np.testing.assert_array_equal(scenario_signals(scenario, 2)[2], first)


def test_loop_matrices_stay_cached() -> None:
    problem = Problem(structure=1)
    first = loop_matrices(problem.plant, problem.observer, 5e-4, problem.inertia)
    assert loop_matrices(problem.plant, problem.observer, 5e-4, problem.inertia) is first
    assert 0 < loop_matrices.cache.currsize <= loop_matrices.cache.maxsize
