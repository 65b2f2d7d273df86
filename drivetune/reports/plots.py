"""Matplotlib figures as objects: a run's closed-loop responses and the convergence of runs.

Unlike :mod:`drivetune.reports.figures` (which writes files and selects the headless backend when
it is imported), this module leaves the backend alone, so a notebook shows what it returns
inline. ``figures`` draws its files with these functions.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from drivetune.engine.simulation import Response

History = Sequence[tuple[int, int, float]]
"""An optimiser run's history: (iteration, evaluations so far, best-so-far J) rows."""


def response_figure(response: Response, title: str) -> Figure:
    """ω1, ω2, me, ms against time, one line per load inertia of ``response`` (Figs. 10-13)."""
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True)
    panels = (
        ("ω1 motor speed (p.u.)", response.omega_motor),
        ("ω2 load speed (p.u.)", response.omega_load),
        ("me electromagnetic torque (p.u.)", response.torque_motor),
        ("ms shaft torque (p.u.)", response.torque_shaft),
    )
    for ax, (label, signal) in zip(axes.flat, panels, strict=True):
        for row, scale in enumerate(response.t2_scales):
            ax.plot(response.t, signal[row], lw=1.0, label=f"T2 = {scale:g}·T2n")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(title)
    return fig


def convergence_figure(
    runs: Sequence[tuple[str, History]], title: str, measure: str = "J"
) -> Figure:
    """Best-so-far J against objective evaluations, one line per labelled run history (log
    axis); with ``measure="hypervolume"`` (a multi-objective study, whose histories hold the
    negated hypervolume the optimiser minimises) the best-so-far hypervolume, linear axis."""
    hypervolume = measure == "hypervolume"
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, history in runs:
        if history:
            rows = np.array(history, dtype=float)
            ax.plot(rows[:, 1], -rows[:, 2] if hypervolume else rows[:, 2], lw=1.0, label=label)
    ax.set_xlabel("objective evaluations")
    ax.set_ylabel("best-so-far hypervolume" if hypervolume else "best-so-far J")
    ax.set_yscale("linear" if hypervolume else "log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, ncol=3)
    ax.set_title(title)
    return fig
