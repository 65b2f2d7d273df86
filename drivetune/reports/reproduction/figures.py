"""The reproduction's PNG figures, one per figure or table of the paper a claim checks.

Unlike :mod:`drivetune.reports.figures` (one gain set, one structure), these put the paper's gains
(Table 1 run 5, solid) and drivetune's optimum (dashed) of Structures 1 and 3 side by side, which
is what a claim compares. Small (dpi :data:`DPI`) so a committed report stays light.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from drivetune.engine import METRIC_INERTIAS, Scenario, figure_scenarios, simulate
from drivetune.engine.paper import SELECTED_RUN
from drivetune.reports.reproduction.claims import BENCH_FIGURE
from drivetune.reports.reproduction.measurements import (
    STRUCTURES,
    Evidence,
    bench_scenario,
)

DPI = 72
COLOURS = {1: "tab:red", 2: "tab:blue", 3: "tab:green"}
GAIN_STYLES = {f"run{SELECTED_RUN}": "-", "tuned": "--"}


def _save(fig: plt.Figure, out_dir: Path, stem: str) -> Path:
    path = out_dir / f"{stem}.png"
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return path


def _label(name: str) -> str:
    return "drivetune optimum" if name == "tuned" else f"Table 1 {name.replace('run', 'run ')}"


def observer_figure(evidence: Evidence, out_dir: Path) -> Path:
    """Fig. 6c,d: the observer's error poles and the settling/noise trade-off over ωo."""
    fig, (poles, tradeoff) = plt.subplots(1, 2, figsize=(9, 3.6))
    for row in evidence.observer.poles:
        poles.scatter([row.max_real], [0.0], marker="x")
        poles.annotate(f"{row.omega:g}", (row.max_real, 0.0), fontsize=7, rotation=60)
    poles.axvline(0.0, color="k", lw=0.8)
    poles.set_xlabel("Re (1/s): the repeated root of (18)")
    poles.set_yticks([])
    poles.set_title("Fig. 6c: observer poles over ωo")
    rows = [r for r in evidence.observer.tradeoff if r.settling_time is not None]
    tradeoff.plot([r.rms_error for r in rows], [r.settling_time for r in rows], "o-")
    for r in rows:
        tradeoff.annotate(f"{r.omega:g}", (r.rms_error, r.settling_time), fontsize=7)
    knee = evidence.observer.knee_omega
    for r in rows:
        if r.omega == knee:
            tradeoff.plot(r.rms_error, r.settling_time, "s", ms=10, mfc="none", label="knee")
        if r.omega == 90.0:
            tradeoff.plot(r.rms_error, r.settling_time, "*", ms=12, label="paper: 90")
    tradeoff.legend(fontsize=7)
    tradeoff.set_xlabel("RMS error of m̂s with 2 % noise (p.u.)")
    tradeoff.set_ylabel("settling time of m̂s (s)")
    tradeoff.set_title("Fig. 6d: trade-off")
    for ax in (poles, tradeoff):
        ax.grid(alpha=0.3)
    return _save(fig, out_dir, "fig06_observer")


def pole_placement_figure(evidence: Evidence, out_dir: Path) -> Path:
    """Fig. 7: the three structures with the pole-placement gains, nominal inertia."""
    fig, (speed, torque) = plt.subplots(1, 2, figsize=(9, 3.4), sharex=True)
    for structure, case in evidence.fig7.items():
        response = simulate(structure, case.gains, scenario=Scenario())
        colour = COLOURS[structure]
        speed.plot(response.t, response.omega_load[0], color=colour, label=f"S{structure}")
        torque.plot(response.t, response.torque_motor[0], color=colour, lw=0.8)
    speed.set_ylabel("ω2 (p.u.)")
    torque.set_ylabel("me (p.u.)")
    speed.legend(fontsize=7)
    for ax in (speed, torque):
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 7: pole placement ωrf = 30, ξr = 0.7 (S3: td = 0.203 s)", fontsize=10)
    return _save(fig, out_dir, "fig07_pole_placement")


def table1_figure(evidence: Evidence, out_dir: Path) -> Path:
    """Table 1: J (eq. 23) of every run against drivetune's runs and optimum."""
    fig, axes = plt.subplots(1, len(STRUCTURES), figsize=(9, 3.2))
    for ax, structure in zip(axes, STRUCTURES, strict=True):
        J = [row.J for row in evidence.table1[structure]]
        runs = np.arange(1, len(J) + 1)
        colours = ["tab:orange" if r == SELECTED_RUN else "tab:gray" for r in runs]
        ax.bar(runs, J, color=colours)
        tuned = [run.J for run in evidence.tuned[structure].runs]
        ax.axhline(min(tuned), color="k", ls="--", lw=1, label="drivetune optimum")
        low = min(min(J), min(tuned))
        ax.set_ylim(low * 0.995, max(J) * 1.002)
        ax.set_xticks(runs)
        ax.set_xlabel("Table 1 run (5 highlighted)")
        ax.set_ylabel("J (eq. 23)")
        ax.set_title(f"Structure {structure}")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3, axis="y")
    return _save(fig, out_dir, "table1_J")


def metrics_figure(evidence: Evidence, out_dir: Path) -> Path:
    """Fig. 8: RMSE and ITAE of tracking and torsion per Table 1 run at T2n, 3·T2n, 5·T2n."""
    metrics = ("rmse_track", "rmse_tors", "itae_track", "itae_tors")
    fig, axes = plt.subplots(len(STRUCTURES), len(metrics), figsize=(11, 4.6))
    width = 0.27
    for row, structure in enumerate(STRUCTURES):
        runs = evidence.table1[structure]
        x = np.arange(1, len(runs) + 1)
        for col, metric in enumerate(metrics):
            ax = axes[row, col]
            for k, inertia in enumerate(METRIC_INERTIAS):
                ax.bar(
                    x + (k - 1) * width,
                    [r.metrics[inertia][metric] for r in runs],
                    width,
                    label=inertia,
                )
            ax.set_title(f"S{structure} {metric}", fontsize=8)
            ax.set_xticks(x)
            ax.tick_params(labelsize=6)
    axes[0, 0].legend(fontsize=6)
    fig.suptitle("Fig. 8: metrics of Table 1's runs (x: run)", fontsize=10)
    fig.tight_layout()
    return _save(fig, out_dir, "fig08_metrics")


def poles_figure(evidence: Evidence, out_dir: Path) -> Path:
    """Fig. 9: reduced poles (6)-(7) of S1 and S3 over T2n…5·T2n, run 5 and the optimum."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharey=True)
    for ax, name in zip(axes, GAIN_STYLES, strict=True):
        for structure in STRUCTURES:
            sweep = evidence.evaluation(structure, name).stability
            points = np.array([p for row in sweep.reduced.poles for p in row])
            ax.scatter(
                points[:, 0],
                points[:, 1],
                s=10,
                marker="x",
                color=COLOURS[structure],
                label=f"S{structure}",
            )
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_xlabel("Re (1/s)")
        ax.set_title(f"Fig. 9: {_label(name)}", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("Im (1/s)")
    return _save(fig, out_dir, "fig09_poles")


def _speed_and_torque_axes(axes: np.ndarray) -> None:
    """Labels, legend and grid of a response figure: ω2 above, me below, time along."""
    axes[0, 0].set_ylabel("ω2 (p.u.)")
    axes[1, 0].set_ylabel("me (p.u.)")
    axes[0, 0].legend(fontsize=6)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("t (s)")


def response_figures(evidence: Evidence, out_dir: Path) -> list[Path]:
    """Figs. 10-13: ω2 and me of S1 and S3 at T2n, 2·T2n, 3·T2n, run 5 and the optimum."""
    paths = []
    numbers = {0.05: 10, 0.25: 11, 0.5: 12, 1.0: 13}
    for case in figure_scenarios(evidence.config.noise_sigma, evidence.config.seed):
        fig, axes = plt.subplots(2, len(case.t2_scales), figsize=(11, 4.6), sharex=True)
        for name, style in GAIN_STYLES.items():
            for structure in STRUCTURES:
                response = simulate(
                    structure,
                    evidence.gains(structure, name),
                    t2_scales=case.t2_scales,
                    scenario=case.scenario,
                )
                for col, scale in enumerate(case.t2_scales):
                    kwargs: dict[str, Any] = {"color": COLOURS[structure], "ls": style, "lw": 0.9}
                    axes[0, col].plot(
                        response.t,
                        response.omega_load[col],
                        label=f"S{structure} {_label(name)}",
                        **kwargs,
                    )
                    axes[1, col].plot(response.t, response.torque_motor[col], **kwargs)
                    axes[0, col].set_title(f"T2 = {scale:g}·T2n", fontsize=9)
        _speed_and_torque_axes(axes)
        speed = case.scenario.wref
        fig.suptitle(f"Fig. {numbers[speed]}: ωr = {speed:g} p.u., rated load at 1 s", fontsize=10)
        paths.append(_save(fig, out_dir, f"fig{numbers[speed]}_{speed:g}pu"))
    return paths


def bench_figure(evidence: Evidence, out_dir: Path) -> Path:
    """Claims 38-41: ω2 and me of S1 and S3 (Table 1 run 5) at T2n and every speed, on the
    simulated bench (solid) and in the simulation (dotted) — a simulation, not the hardware."""
    cases = list(figure_scenarios(evidence.config.noise_sigma, evidence.config.seed))
    fig, axes = plt.subplots(2, len(cases), figsize=(12, 4.6), sharex=True)
    name = f"run{SELECTED_RUN}"
    for col, case in enumerate(cases):
        for structure in STRUCTURES:
            for scenario, style, where in (
                (bench_scenario(case.scenario), "-", "simulated bench"),
                (case.scenario, ":", "simulation"),
            ):
                response = simulate(
                    structure, evidence.gains(structure, name), t2_scales=(1.0,), scenario=scenario
                )
                kwargs: dict[str, Any] = {"color": COLOURS[structure], "ls": style, "lw": 0.9}
                axes[0, col].plot(
                    response.t, response.omega_load[0], label=f"S{structure}, {where}", **kwargs
                )
                axes[1, col].plot(response.t, response.torque_motor[0], **kwargs)
        axes[0, col].set_title(f"ωr = {case.scenario.wref:g} p.u., T2n", fontsize=9)
    _speed_and_torque_axes(axes)
    fig.suptitle(
        "Simulated bench (not hardware): Table 2's plant, 36,000-pulse encoder, one-sample delay, "
        f"noise σ = {evidence.config.noise_sigma:g}; Table 1 run {SELECTED_RUN}",
        fontsize=10,
    )
    return _save(fig, out_dir, BENCH_FIGURE)


def optimizers_figure(evidence: Evidence, out_dir: Path) -> Path:
    """BiOA against PSO and GWO: J of every run at the same budget, per structure."""
    comparisons = evidence.repeatability
    fig, axes = plt.subplots(1, len(comparisons), figsize=(9, 3.2))
    for ax, (structure, data) in zip(np.atleast_1d(axes), comparisons.items(), strict=True):
        names = list(data.optimizers)
        best = data.best_seen
        for k, name in enumerate(names):
            gaps = [(J - best) / best * 100 for J in data.optimizers[name].run_J]
            ax.scatter(np.full(len(gaps), k), np.maximum(gaps, 1e-9), s=12)
        ax.set_yscale("log")
        ax.set_xticks(range(len(names)), [n.upper() for n in names])
        ax.set_ylabel("gap to best J seen (%)")
        ax.set_title(f"Structure {structure}")
        ax.grid(alpha=0.3)
    return _save(fig, out_dir, "optimizers")


def sensitivity_figure(rows: list[dict[str, Any]], out_dir: Path) -> Path:
    """Median and run-5 gap of Table 1 to each variant's optimum, per structure."""
    variants = list(dict.fromkeys(r["variant"] for r in rows))
    fig, axes = plt.subplots(1, len(STRUCTURES), figsize=(11, 0.35 * len(variants) + 1.4))
    y = np.arange(len(variants))
    for ax, structure in zip(axes, STRUCTURES, strict=True):
        mine = {r["variant"]: r for r in rows if r["structure"] == structure}
        ax.barh(y, [mine[v]["gap_median"] * 100 for v in variants], label="median of 12 runs")
        ax.plot([mine[v]["gap_run5"] * 100 for v in variants], y, "k|", ms=10, label="run 5")
        ax.set_yticks(y, variants if structure == STRUCTURES[0] else [""] * len(variants))
        ax.tick_params(labelsize=7)
        ax.invert_yaxis()
        ax.set_xlabel("gap of Table 1 to the variant's optimum (%)")
        ax.set_title(f"Structure {structure}", fontsize=9)
        ax.grid(alpha=0.3, axis="x")
        ax.legend(fontsize=6)
    return _save(fig, out_dir, "sensitivity")


FIGURES: tuple[Callable[[Evidence, Path], Path], ...] = (
    observer_figure,
    pole_placement_figure,
    table1_figure,
    metrics_figure,
    poles_figure,
    optimizers_figure,
    bench_figure,
)


def write_figures(evidence: Evidence, report: dict[str, Any], out_dir: Path) -> list[Path]:
    """Write every figure into ``out_dir`` (created if missing); return their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [draw(evidence, out_dir) for draw in FIGURES]
    paths += response_figures(evidence, out_dir)
    paths.append(sensitivity_figure(report["sensitivity"]["rows"], out_dir))
    return paths
