"""The paper's figures as PNG and SVG files (matplotlib, headless).

File names follow the paper's figures: ``fig06d_observer_tradeoff``, ``fig08_rmse_itae``,
``fig09_poles``, ``fig10_response_0.05pu`` … ``fig13_response_1pu``, plus the study's
``table1_J_distribution`` and ``convergence``. Gain figures need only gains; study figures need
the runs of a study (:class:`StudyFigureData`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from drivetune.engine import (
    METRIC_INERTIAS,
    SWEEP_SCALES,
    figure_scenarios,
    observer_tradeoff,
    simulate,
    stability_sweep,
)
from drivetune.reports.plots import convergence_figure, response_figure

FORMATS: tuple[str, ...] = ("png", "svg")


@dataclass(frozen=True)
class RunFigureData:
    """What the study figures need of one run."""

    index: int
    gains: dict[str, float]
    J: float
    metrics: dict[str, dict[str, Any]]
    history: Sequence[tuple[int, int, float]] = ()


@dataclass(frozen=True)
class StudyFigureData:
    """The finished runs of one study and its preferred run."""

    study_id: int | None
    structure: int
    optimizer: str
    runs: list[RunFigureData] = field(default_factory=list)
    preferred_index: int | None = None
    measure: str = "J"
    """What the runs' histories hold: ``"J"``, or ``"hypervolume"`` (negated) for a
    multi-objective study (its summary's ``measure``)."""

    @property
    def preferred(self) -> RunFigureData:
        for run in self.runs:
            if run.index == self.preferred_index:
                return run
        return min(self.runs, key=lambda r: r.J)


def _save(fig: plt.Figure, out_dir: Path, stem: str) -> list[Path]:
    paths = []
    for fmt in FORMATS:
        path = out_dir / f"{stem}.{fmt}"
        fig.savefig(path, dpi=110, bbox_inches="tight")
        paths.append(path)
    plt.close(fig)
    return paths


def _speed_label(speed: float) -> str:
    return f"{speed:g}pu"


def response_figures(
    structure: int,
    gains: dict[str, float],
    out_dir: Path,
    *,
    noise_sigma: float = 0.002,
    seed: int = 0,
) -> list[Path]:
    """Figs. 10-13: ω1, ω2, me, ms against time at 0.05/0.25/0.5/1 p.u. and T2 × 1, 2, 3."""
    paths = []
    for case in figure_scenarios(noise_sigma=noise_sigma, seed=seed):
        response = simulate(structure, gains, t2_scales=case.t2_scales, scenario=case.scenario)
        speed = case.scenario.wref
        fig = response_figure(
            response,
            f"{case.figure}: Structure {structure}, ωr = {speed:g} p.u., rated load at 1 s",
        )
        paths += _save(fig, out_dir, f"{case.figure}_response_{_speed_label(speed)}")
    return paths


def poles_figure(structure: int, gains: dict[str, float], out_dir: Path) -> list[Path]:
    """Fig. 9: reduced closed-loop poles (eqs. 6-7) for T2 from T2n to 5·T2n."""
    sweep = stability_sweep(structure, gains, t2_scales=SWEEP_SCALES)
    fig, ax = plt.subplots(figsize=(7, 5))
    colours = plt.cm.viridis(np.linspace(0, 1, len(sweep.t2_scales)))
    for poles, scale, colour in zip(sweep.reduced.poles, sweep.t2_scales, colours, strict=True):
        pts = np.array(poles)
        ax.scatter(pts[:, 0], pts[:, 1], color=colour, marker="x", label=f"{scale:g}·T2n")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("Re (1/s)")
    ax.set_ylabel("Im (1/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    verdict = "stable" if sweep.stable else "UNSTABLE"
    ax.set_title(
        f"fig09: poles, Structure {structure}; full sampled loop {verdict}, "
        f"min ζ = {sweep.min_damping:.3f}"
    )
    return _save(fig, out_dir, "fig09_poles")


def observer_figure(out_dir: Path, *, seed: int = 0) -> list[Path]:
    """Fig. 6d: settling time of m̂s versus its steady-state RMS error with 2 % noise."""
    rows = observer_tradeoff(np.linspace(30.0, 300.0, 10), rng=np.random.default_rng(seed))
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    x = [r["rms_error"] for r in rows]
    y = [math.nan if r["settling_time"] is None else r["settling_time"] for r in rows]
    ax.plot(x, y, "o-")
    for r in rows:
        ax.annotate(f"{r['omega']:g}", (r["rms_error"], r["settling_time"]), fontsize=7)
    ax.set_xlabel("steady-state RMS error of m̂s (p.u.), 2 % noise on ω1")
    ax.set_ylabel("settling time of m̂s (s)")
    ax.set_title("fig06d: observer bandwidth ωo trade-off (ξo = 1)")
    ax.grid(alpha=0.3)
    return _save(fig, out_dir, "fig06d_observer_tradeoff")


def gain_figures(structure: int, gains: dict[str, float], out_dir: Path) -> list[Path]:
    """Every figure that needs only a gain set: Figs. 6d, 9 and 10-13."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return (
        observer_figure(out_dir)
        + poles_figure(structure, gains, out_dir)
        + response_figures(structure, gains, out_dir)
    )


def study_figures(study: StudyFigureData, out_dir: Path) -> list[Path]:
    """Fig. 8, the J distribution, the convergence curves, and the preferred run's gain figures."""
    if not study.runs:
        raise ValueError("study: has no finished runs to draw")
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    # Fig. 8: RMSE and ITAE of every run at T2n, 3·T2n, 5·T2n
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    indices = np.array([run.index + 1 for run in study.runs])
    width = 0.8 / len(METRIC_INERTIAS)
    for ax, key in zip(
        axes.flat, ("rmse_track", "rmse_tors", "itae_track", "itae_tors"), strict=True
    ):
        for offset, label in enumerate(METRIC_INERTIAS):
            values = [run.metrics[label][key] for run in study.runs]
            ax.bar(indices + (offset - 1) * width, values, width, label=label)
        ax.set_ylabel(key)
        ax.grid(alpha=0.3, axis="y")
    axes[0, 0].legend(fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("run")
    fig.suptitle(
        f"fig08: RMSE and ITAE of every run, Structure {study.structure}, {study.optimizer}"
    )
    paths += _save(fig, out_dir, "fig08_rmse_itae")
    # J of every run, preferred run marked
    fig, ax = plt.subplots(figsize=(6, 4))
    J = np.array([run.J for run in study.runs])
    ax.plot(indices, J, "o")
    ax.plot([study.preferred.index + 1], [study.preferred.J], "r*", ms=14, label="preferred run")
    ax.set_xlabel("run")
    ax.set_ylabel("J (eq. 23)")
    ax.legend()
    ax.grid(alpha=0.3)
    ax.set_title(f"J of every run: Structure {study.structure}, {study.optimizer}")
    paths += _save(fig, out_dir, "table1_J_distribution")
    # convergence: best-so-far J against evaluations
    fig = convergence_figure(
        [(f"run {run.index + 1}", run.history) for run in study.runs],
        "convergence of every run",
        measure=study.measure,
    )
    paths += _save(fig, out_dir, "convergence")
    return paths + gain_figures(study.structure, study.preferred.gains, out_dir)
