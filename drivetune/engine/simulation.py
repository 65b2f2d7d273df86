"""Validated entry points to the compiled closed loop: batches of candidates, single responses.

A *candidate* is a vector of the structure's gains in :data:`GAIN_NAMES` order. The loop runs
every candidate at every requested inertia (``T2 = scale·T2n``) in one compiled call.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba.extending import register_jitable

from drivetune.engine import bench_kernel, kernels
from drivetune.engine.blocks import block_ranges, check_block, check_threads, run_blocks
from drivetune.engine.byte_cache import byte_bounded_cache
from drivetune.engine.discretize import (
    bench_plant_matrices,
    discrete_observer,
    plant_matrices,
    zoh,
)
from drivetune.engine.errors import EngineError
from drivetune.engine.linear import linearly_stable
from drivetune.engine.metrics import SETTLING_BAND
from drivetune.engine.parameters import (
    GAIN_LIMITS,
    GAIN_NAMES,
    DelayKind,
    Observer,
    Plant,
    Scenario,
    check_finite,
    check_structure,
)


@dataclass(frozen=True)
class LoopOptions:
    """How the loop is closed: Structure 3's delay kind and ideal (true-state) feedback."""

    delay: DelayKind = "lag"
    ideal_feedback: bool = False

    def __post_init__(self) -> None:
        if self.delay not in ("lag", "transport"):
            raise EngineError("delay", f"must be 'lag' or 'transport', got {self.delay!r}")
        if not isinstance(self.ideal_feedback, bool):
            raise EngineError(
                "ideal_feedback", f"must be true or false, got {self.ideal_feedback!r}"
            )


@dataclass(frozen=True)
class BatchOutput:
    """Raw results of one compiled call over ``n`` candidates and ``M`` inertias."""

    sums: np.ndarray  # (n, 6) accumulated terms of eq. (23)
    peak_speed: np.ndarray  # (M, n)
    tail_torque: np.ndarray  # (M, n)
    record: np.ndarray | None  # (5, M, n, N) when recorded
    #: (3, M, n) per-lane |wr − w2|, |w1 − w2|, |me − mL| sums (when per lane)
    lane_sums: np.ndarray | None = None
    #: (5, M, n) per-lane limit statistics, rows ``kernels.STAT_*`` (when per lane)
    lane_stats: np.ndarray | None = None


#: RK4 steps per sample with Coulomb friction (chosen by ``bench/realism.py``'s measurement
#: against solve_ivp; MODEL.md section 13).
COULOMB_SUBSTEPS = 4


def bench_effects(plant: Plant, scenario: Scenario) -> bool:
    """Whether the loop runs with any of the bench's imperfections (MODEL.md section 13)."""
    return plant.bench_effects or scenario.bench_effects


def gain_matrix(
    structure: int, candidates: np.ndarray | Sequence[float] | Sequence[Sequence[float]]
) -> np.ndarray:
    """Validate candidates of ``structure`` as a C-contiguous ``(n, d)`` float64 array."""
    structure = check_structure(structure)
    names = GAIN_NAMES[structure]
    try:
        X = np.asarray(candidates, dtype=np.float64)
    except (TypeError, ValueError):
        raise EngineError(
            "candidates", f"expected an (n, {len(names)}) array of numbers for gains {names}"
        ) from None
    if X.ndim == 1:
        X = X[None, :]
    if X.ndim != 2 or X.shape[1] != len(names) or X.shape[0] == 0:
        raise EngineError(
            "candidates",
            f"expected shape (n, {len(names)}) for gains {names}, got {np.shape(candidates)}",
        )
    for column, name in enumerate(names):
        values = X[:, column]
        if not np.all(np.isfinite(values)):
            raise EngineError(name, "must be finite")
        lo, hi = GAIN_LIMITS[name]
        if values.min() < lo or values.max() > hi:
            raise EngineError(name, f"must lie in [{lo}, {hi}]")
    return np.ascontiguousarray(X)


def gains_vector(structure: int, gains: Mapping[str, float]) -> np.ndarray:
    """Order a ``{name: value}`` mapping as a candidate vector; unknown or missing names raise."""
    names = GAIN_NAMES[check_structure(structure)]
    unknown = sorted(set(gains) - set(names))
    if unknown:
        raise EngineError(unknown[0], f"unknown gain for structure {structure} (gains: {names})")
    missing = [name for name in names if name not in gains]
    if missing:
        raise EngineError(missing[0], f"missing gain for structure {structure} (gains: {names})")
    row = [check_finite(name, gains[name]) for name in names]
    vector: np.ndarray = gain_matrix(structure, [row])[0]
    return vector


def controller_coefficients(
    structure: int, X: np.ndarray, Ts: float, delay: DelayKind
) -> tuple[np.ndarray, np.ndarray]:
    """Map candidates to the kernel's unified controller (eqs. 2-3).

    Returns ``ctrl`` (6, n) — kp, ki, k1, k4, k7, lag coefficient ``a = exp(−Ts/td)`` — and the
    transport delay in whole samples (``round(td/Ts)``). Structure 1 has k7 = 0, Structure 2 has
    k4 = 0 and no lag (a = 0), Structure 3 has k4 = 0 and the lag or the delay.
    """
    n = X.shape[0]
    ctrl = np.zeros((6, n))
    ctrl[0], ctrl[1], ctrl[2] = X[:, 0], X[:, 1], X[:, 2]
    delay_steps = np.zeros(n, dtype=np.int64)
    if structure == 1:
        ctrl[3] = X[:, 3]
    else:
        ctrl[4] = X[:, 3]
    if structure == 3:
        td = X[:, 4]
        if delay == "lag":
            # the C library's exp, one value at a time: numpy's SIMD exp (AVX-512 hosts) differs
            # in the last bit of about one value in twenty, and scores must not depend on the CPU
            ctrl[5] = [math.exp(-Ts / t) if t > 0.0 else 0.0 for t in td.tolist()]
        else:
            delay_steps = np.rint(td / Ts).astype(np.int64)
    return np.ascontiguousarray(ctrl), delay_steps


LOOP_MATRICES_CACHE_BYTES = 2**20
"""Per process: ~1,000 problems' discrete matrices (a few hundred bytes each)."""

SIGNAL_CACHE_BYTES = 160 * 2**20
"""Per process: the signals of one longest scenario (2·10^6 samples: 64 MB at the two inertias
of a study's runs, 80 MB at the three of its final evaluation) stay cached for the next run of
the same study; distinct scenarios evict each other (:mod:`.byte_cache`, issue 27)."""


@byte_bounded_cache(LOOP_MATRICES_CACHE_BYTES)
def loop_matrices(
    plant: Plant, observer: Observer, Ts: float, scales: tuple[float, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Discrete plant (Φ, Γ) per inertia, 1/T2 per inertia, and the discrete observer (cached)."""
    phis, gams = [], []
    for scale in scales:
        phi, gam = zoh(*plant_matrices(plant.T1, plant.T2(scale), plant.Tc), Ts)
        phis.append(phi)
        gams.append(gam)
    obs_a, obs_b = discrete_observer(observer.motor_time_constant(plant.T1), observer, Ts)
    inv_t2 = np.array([1.0 / plant.T2(scale) for scale in scales])
    return np.array(phis), np.array(gams), inv_t2, obs_a, obs_b


@byte_bounded_cache(LOOP_MATRICES_CACHE_BYTES)
def bench_matrices(
    plant: Plant, Ts: float, scales: tuple[float, ...], substeps: int
) -> tuple[np.ndarray, ...]:
    """The linear bench plant per inertia, stepped exactly (cached): ``(Φ, Γ)`` over ``Ts``,
    over ``h = Ts/substeps`` and over ``h/2`` (six ``(M, 5, ·)`` arrays), and the Coulomb
    coefficients ``c1/T1``, ``c2/T2`` per inertia."""
    continuous = [
        bench_plant_matrices(
            plant.T1, plant.T2(scale), plant.Tc, plant.Dc, plant.b1, plant.b2, plant.Ti
        )
        for scale in scales
    ]
    stacked: list[np.ndarray] = []
    for length in (Ts, Ts / substeps, Ts / (2 * substeps)):
        steps = [zoh(A, B, length) for A, B in continuous]
        stacked += [np.array([phi for phi, _ in steps]), np.array([gam for _, gam in steps])]
    return (
        *stacked,
        np.array([plant.c1 / plant.T1 for _ in scales]),
        np.array([plant.c2 / plant.T2(scale) for scale in scales]),
    )


def check_scales(scales: Sequence[float], name: str = "t2_scale") -> tuple[float, ...]:
    """Validate inertia scales (multiples of T2n): finite and > 0, at least one."""
    if isinstance(scales, str | bytes) or not isinstance(scales, Iterable):
        kind = type(scales).__name__
        raise EngineError(name, f"must be a sequence of inertias (numbers), got {kind}")
    values = tuple(check_finite(name, s, positive=True) for s in scales)
    if not values:
        raise EngineError(name, "at least one inertia is needed")
    return values


@byte_bounded_cache(SIGNAL_CACHE_BYTES)
def scenario_signals(scenario: Scenario, lanes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference, load and measurement-noise arrays of a scenario (MODEL.md section 5).

    The noise of each inertia lane is drawn from ``default_rng(noise_seed)`` in lane order, so the
    same scenario always gives the same noise. The arrays are read-only and cached within
    :data:`SIGNAL_CACHE_BYTES` per process.
    """
    N = scenario.steps
    wref = np.full(N, scenario.wref)
    load = np.zeros(N)
    load[min(scenario.load_step_index, N) :] = scenario.load
    if scenario.noise_sigma > 0.0:
        rng = np.random.default_rng(scenario.noise_seed)
        noise = rng.normal(0.0, scenario.noise_sigma, size=(lanes, N))
    else:
        noise = np.zeros((lanes, N))
    for array in (wref, load, noise):
        array.setflags(write=False)
    return wref, load, noise


def _checked_reference(reference: np.ndarray, steps: int) -> np.ndarray:
    """``reference`` as a contiguous float array of ``steps`` finite values, or raise."""
    values = np.ascontiguousarray(reference, dtype=np.float64)
    if values.shape != (steps,) or not np.isfinite(values).all():
        raise EngineError("reference", f"must be {steps} finite values, one per sample")
    return values


@dataclass(frozen=True)
class Lanes:
    """The plant of every lane of a scenario set (:mod:`.scenario_set`).

    Lane ``m`` simulates ``plants[m]`` at inertia ``scales[m]`` (the caller's ``scales``), its
    measurement noise drawn from ``default_rng(noise_seeds[m])``; ``noise_seeds`` None: the
    scenario's own noise, one row per lane as without a set. The observer is the base plant's
    (it models T1 only, which no lane changes).
    """

    plants: tuple[Plant, ...]
    noise_seeds: tuple[int, ...] | None = None


@byte_bounded_cache(SIGNAL_CACHE_BYTES)
def _seeded_noise(scenario: Scenario, seeds: tuple[int, ...]) -> np.ndarray:
    """One noise row per lane, each from its own seed (cached, read-only)."""
    N = scenario.steps
    noise = np.zeros((len(seeds), N))
    if scenario.noise_sigma > 0.0:
        for lane, seed in enumerate(seeds):
            noise[lane] = np.random.default_rng(seed).normal(0.0, scenario.noise_sigma, size=N)
    noise.setflags(write=False)
    return noise


def _stacked(parts: Sequence[tuple[np.ndarray, ...]]) -> tuple[np.ndarray, ...]:
    """Per-lane matrices of one-lane calls, concatenated along the lane axis."""
    return tuple(np.concatenate(column) for column in zip(*parts, strict=True))


def lane_matrices(
    plant: Plant,
    observer: Observer,
    Ts: float,
    scales: tuple[float, ...],
    lanes: Lanes | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`loop_matrices` with a plant per lane when ``lanes`` are given."""
    if lanes is None:
        return loop_matrices(plant, observer, Ts, scales)
    phi, gam, inv_t2 = _stacked(
        [loop_matrices(p, observer, Ts, (scale,))[:3] for p, scale in zip(lanes.plants, scales,
                                                                          strict=True)]
    )  # fmt: skip
    _, _, _, obs_a, obs_b = loop_matrices(plant, observer, Ts, scales[:1])
    return phi, gam, inv_t2, obs_a, obs_b


@register_jitable
def kernel_arguments(  # type: ignore[no-untyped-def]
    shared, ctrl, delay_steps, sums, peak_speed, tail_torque, record, lane_sums, lane_stats
):
    """:func:`.kernels.closed_loop`'s positional arguments for one block: its candidates and
    outputs placed among the inputs every block shares (``shared``, :attr:`ClosedLoopCall.shared`).
    Plain Python and compiled alike (a benchmark calls the kernel from a numba ``prange``)."""
    return (
        ctrl, delay_steps, *shared[:17], sums, peak_speed, tail_torque, record, *shared[17:21],
        lane_sums, lane_stats, shared[21],
    )  # fmt: skip


@dataclass(frozen=True)
class ClosedLoopCall:
    """The inputs every block of a batch shares in :func:`.kernels.closed_loop` (its parameters
    of the same names, in its order); :meth:`arguments` adds a block's candidates and outputs
    (:func:`kernel_arguments`), so :func:`run_batch` and the benchmarks state the call once."""

    phi: np.ndarray
    gam: np.ndarray
    inv_t2: np.ndarray
    obs_a: np.ndarray
    obs_b: np.ndarray
    wref: np.ndarray
    load: np.ndarray
    noise: np.ndarray
    Ts: float
    T1: float
    Tc: float
    torque_limit: float
    ideal: bool
    transport: bool
    filtered: bool
    squared: bool
    tail_start: int
    do_record: bool
    per_lane: bool
    settle_end: int
    band: float
    with_stats: bool

    @property
    def shared(self) -> tuple[Any, ...]:
        """The fields, in order (the ``shared`` of :func:`kernel_arguments`)."""
        return tuple(getattr(self, field.name) for field in dataclasses.fields(self))

    def arguments(
        self,
        ctrl: np.ndarray,
        delay_steps: np.ndarray,
        sums: np.ndarray,
        peak_speed: np.ndarray,
        tail_torque: np.ndarray,
        record: np.ndarray,
        lane_sums: np.ndarray,
        lane_stats: np.ndarray,
    ) -> tuple[Any, ...]:
        """The kernel's positional arguments for one block."""
        arguments: tuple[Any, ...] = kernel_arguments(
            self.shared, ctrl, delay_steps, sums, peak_speed, tail_torque, record, lane_sums,
            lane_stats,
        )  # fmt: skip
        return arguments


def run_batch(
    structure: int,
    X: np.ndarray,
    *,
    plant: Plant,
    observer: Observer,
    scenario: Scenario,
    scales: tuple[float, ...],
    options: LoopOptions,
    squared: bool = False,
    tail_fraction: float = 0.05,
    record: bool = False,
    threads: int = 1,
    block: int | None = None,
    lanes: Lanes | None = None,
    per_lane: bool = False,
    coulomb_substeps: int = COULOMB_SUBSTEPS,
    force_bench: bool = False,
    reference: np.ndarray | None = None,
) -> BatchOutput:
    """Run validated candidates ``X`` (see :func:`gain_matrix`) through the compiled loop.

    The batch runs in blocks of at most ``block`` candidates (default
    :data:`~drivetune.engine.blocks.DEFAULT_BLOCK`) on up to ``threads`` threads; the results
    are bitwise the same for every block size and thread count. With every bench effect off
    the loop is :func:`.kernels.closed_loop`, else :func:`.bench_kernel.bench_loop`.

    ``lanes`` gives every lane its own plant (a scenario set) and returns each lane's terms;
    ``per_lane`` (implied by a bench effect) returns each lane's terms and limit statistics.
    ``coulomb_substeps`` (the scheme's measurement, ``bench/realism.py``) and ``force_bench``
    (the bench kernel with no effect, to compare it with the default) are for tests and
    benchmarks. ``reference`` replaces the scenario's step by one reference value per sample
    (a bench study's identification experiment).
    """
    # one function: its block closure reads some 25 of its locals; split, each would be passed
    threads = check_threads(threads)
    block = check_block(block)
    plants = (plant,) if lanes is None else lanes.plants
    bench = force_bench or any(bench_effects(p, scenario) for p in plants)
    if bench and options.ideal_feedback:
        raise EngineError(
            "ideal_feedback",
            "not available with the bench's imperfections (plant.Dc, b1, b2, "
            "c1, c2, Ti, scenario.encoder_pulses, delay_samples); it feeds eq. (1)'s true states",
        )
    # The limits' statistics only when asked (limits, a robustness map; the bench kernel always
    # keeps them); a scenario set's lanes alone need only their terms.
    with_stats = per_lane or bench
    per_lane = per_lane or bench or lanes is not None
    ctrl, delay_steps = controller_coefficients(
        structure, X, scenario.Ts, options.delay if structure == 3 else "lag"
    )
    wref, load, noise = scenario_signals(scenario, len(scales))
    if reference is not None:
        wref = _checked_reference(reference, scenario.steps)
    if lanes is not None and lanes.noise_seeds is not None:
        noise = _seeded_noise(scenario, lanes.noise_seeds)
    n, M, N = X.shape[0], len(scales), scenario.steps
    out = BatchOutput(
        np.zeros((kernels.N_TERMS, n)),
        np.zeros((M, n)),
        np.zeros((M, n)),
        np.zeros((kernels.N_RECORDED, M, n, N)) if record else None,
        np.zeros((kernels.N_LANE_TERMS, M, n)) if per_lane else None,
        np.zeros((kernels.N_LANE_STATS, M, n)) if with_stats else None,
    )
    tail_start = int(math.floor(N * (1.0 - tail_fraction)))
    settle_end = min(scenario.load_step_index, N)
    band = SETTLING_BAND * abs(scenario.wref)
    transport = structure == 3 and options.delay == "transport"
    if bench:
        matrices = _stacked(
            [bench_matrices(p, scenario.Ts, (scale,), coulomb_substeps)
             for p, scale in zip(plants * M if lanes is None else plants, scales, strict=True)]
        )  # fmt: skip
        *_, obs_a, obs_b = loop_matrices(plant, observer, scenario.Ts, scales[:1])
    else:
        phi, gam, inv_t2, obs_a, obs_b = lane_matrices(plant, observer, scenario.Ts, scales, lanes)
        call = ClosedLoopCall(
            phi, gam, inv_t2, obs_a, obs_b, wref, load, noise, scenario.Ts, plant.T1, plant.Tc,
            plant.torque_limit, options.ideal_feedback, transport, structure != 1, squared,
            tail_start, record, per_lane, settle_end, band, with_stats,
        )  # fmt: skip

    def run(start: int, stop: int) -> None:
        size = stop - start
        block_sums = np.zeros((kernels.N_TERMS, size))
        block_peak = np.zeros((M, size))
        block_tail = np.zeros((M, size))
        block_record = np.zeros((kernels.N_RECORDED, M, size, N) if record else (1, 1, 1, 1))
        shape = (M, size) if per_lane else (1, 1)
        block_lanes = np.zeros((kernels.N_LANE_TERMS, *shape))
        block_stats = np.zeros((kernels.N_LANE_STATS, *shape))
        block_ctrl = np.ascontiguousarray(ctrl[:, start:stop])
        block_delay = np.ascontiguousarray(delay_steps[start:stop])
        if bench:
            bench_kernel.bench_loop(
                block_ctrl, block_delay, *matrices, 1.0 / plant.friction_width, obs_a, obs_b,
                wref, load, noise, scenario.Ts, scenario.encoder_quantum,
                scenario.delay_samples, plant.torque_limit, transport, structure != 1,
                plant.Ti > 0.0, any(p.coulomb for p in plants), coulomb_substeps, squared,
                tail_start, settle_end, band, block_sums, block_lanes, block_stats, block_peak,
                block_tail, block_record, record,
            )  # fmt: skip
        else:
            kernels.closed_loop(
                *call.arguments(
                    block_ctrl, block_delay, block_sums, block_peak, block_tail, block_record,
                    block_lanes, block_stats,
                )
            )  # fmt: skip
        out.sums[:, start:stop] = block_sums
        out.peak_speed[:, start:stop] = block_peak
        out.tail_torque[:, start:stop] = block_tail
        if out.record is not None:
            out.record[:, :, start:stop] = block_record
        if out.lane_sums is not None:
            out.lane_sums[:, :, start:stop] = block_lanes
        if out.lane_stats is not None:
            out.lane_stats[:, :, start:stop] = block_stats

    run_blocks(run, block_ranges(n, block, threads), threads)
    return dataclasses.replace(out, sums=out.sums.T)


def linear_stability(
    structure: int,
    X: np.ndarray,
    *,
    plant: Plant,
    observer: Observer,
    Ts: float,
    scales: tuple[float, ...],
    options: LoopOptions,
    threads: int = 1,
    block: int | None = None,
    lanes: Lanes | None = None,
) -> np.ndarray:
    """``(M, n)`` flags: the unsaturated loop of each candidate at each inertia does not grow.

    Not available for the transport delay (its loop has a state per delayed sample): all True.
    Blocks and threads as in :func:`run_batch`; ``lanes`` as there.
    """
    threads = check_threads(threads)
    block = check_block(block)
    n = X.shape[0]
    stable = np.ones((len(scales), n), dtype=np.bool_)
    if n == 0 or (structure == 3 and options.delay == "transport"):
        return stable
    phi, gam, inv_t2, obs_a, obs_b = lane_matrices(plant, observer, Ts, scales, lanes)
    ctrl, _ = controller_coefficients(structure, X, Ts, "lag")

    def run(start: int, stop: int) -> None:
        flags = np.ones((len(scales), stop - start), dtype=np.bool_)
        linearly_stable(
            np.ascontiguousarray(ctrl[:, start:stop]),
            phi,
            gam,
            obs_a,
            obs_b,
            Ts,
            plant.T1,
            plant.Tc,
            inv_t2,
            options.ideal_feedback,
            flags,
        )
        stable[:, start:stop] = flags

    run_blocks(run, block_ranges(n, block, threads), threads)
    return stable


@dataclass(frozen=True)
class Response:
    """Closed-loop responses of one gain set at one or more inertias, sampled at ``t``.

    Signal arrays have shape ``(M, N)``: one row per entry of ``t2_scales``.
    """

    structure: int
    gains: dict[str, float]
    t2_scales: tuple[float, ...]
    t: np.ndarray
    wref: np.ndarray
    load: np.ndarray
    omega_motor: np.ndarray
    omega_load: np.ndarray
    torque_motor: np.ndarray
    torque_shaft: np.ndarray
    torque_shaft_estimate: np.ndarray
    torque_limit: float
    load_step_index: int
    Ts: float


def simulate(
    structure: int,
    gains: Mapping[str, float],
    *,
    t2_scales: Sequence[float] = (1.0,),
    plant: Plant | None = None,
    observer: Observer | None = None,
    scenario: Scenario | None = None,
    options: LoopOptions | None = None,
    reference: np.ndarray | None = None,
) -> Response:
    """Simulate one gain set and return the sampled responses (MODEL.md sections 2-5).

    Parameters
    ----------
    structure : int
        Control structure 1, 2 or 3 (eqs. 2-3).
    gains : mapping
        The structure's gains by name (see :data:`GAIN_NAMES`).
    t2_scales : sequence of float
        Load inertias as multiples of ``T2n``; one response each.
    reference : array, optional
        One reference value per sample instead of the scenario's step.
    plant, observer, scenario, options
        Defaults: Table 2's plant, the paper's observer (ξo = 1, ωo = 90 s⁻¹), the scoring
        scenario, the first-order lag and observer feedback.
    """
    plant = plant or Plant()
    observer = observer or Observer()
    scenario = scenario or Scenario()
    options = options or LoopOptions()
    scales = check_scales(t2_scales)
    x = gains_vector(structure, gains)
    out = run_batch(
        structure,
        x[None, :],
        plant=plant,
        observer=observer,
        scenario=scenario,
        scales=scales,
        options=options,
        record=True,
        reference=reference,
    )
    assert out.record is not None
    rec = out.record[:, :, 0, :]
    wref, load, _ = scenario_signals(scenario, 0)
    if reference is not None:
        wref = _checked_reference(reference, scenario.steps)
    return Response(
        structure=structure,
        gains={name: float(v) for name, v in zip(GAIN_NAMES[structure], x, strict=True)},
        t2_scales=scales,
        t=np.arange(scenario.steps) * scenario.Ts,
        wref=wref,
        load=load,
        omega_motor=rec[kernels.REC_W1],
        omega_load=rec[kernels.REC_W2],
        torque_motor=rec[kernels.REC_ME],
        torque_shaft=rec[kernels.REC_MS],
        torque_shaft_estimate=rec[kernels.REC_MS_HAT],
        torque_limit=plant.torque_limit,
        load_step_index=min(scenario.load_step_index, scenario.steps),
        Ts=scenario.Ts,
    )
