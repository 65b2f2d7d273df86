"""Named configuration presets of the registered optimisers, and benchmark labels.

A *label* is a registry name (``"pso"``: the optimiser at its documented defaults) or
``"name:preset"`` (``"bioa:paper"``: the registered optimiser with a preset's overrides). A
preset is only a dict of configuration overrides, so a labelled run is an ordinary study of the
registered optimiser with ``optimizer.config`` set to the preset — the jobs system and the API
run it unchanged.

=============  ===========================================================================
label          what it is
=============  ===========================================================================
``bioa:paper`` BiOA as Algorithm 1 reads (:data:`drivetune.optimizers.bioa.PAPER_READING`)
``nsga2:wide`` NSGA-II with population 100 (the default is 60): the alternative the
               Pareto benchmark compares fronts against (bench/pareto.py)
=============  ===========================================================================
"""

from __future__ import annotations

from collections.abc import Mapping

from drivetune.optimizers import bioa
from drivetune.optimizers.errors import OptimizerError
from drivetune.optimizers.registry import get_optimizer

__all__ = ["PRESETS", "resolve_label"]

PresetValue = str | float | int | bool

PRESETS: Mapping[str, Mapping[str, Mapping[str, PresetValue]]] = {
    "bioa": {"paper": bioa.PAPER_READING},
    "nsga2": {"wide": {"population": 100}},
}
"""``PRESETS[name][preset]``: configuration overrides of a registered optimiser."""


def resolve_label(label: str) -> tuple[str, dict[str, PresetValue]]:
    """Return the registry name and configuration overrides that a label stands for.

    Parameters
    ----------
    label
        ``"name"`` or ``"name:preset"``.

    Returns
    -------
    tuple
        ``(name, overrides)``; the overrides are empty for a bare name and are checked
        against the optimiser's ``Config``.

    Raises
    ------
    OptimizerError
        Naming ``optimizer`` for an unknown optimiser or preset.
    """
    name, separator, preset = label.partition(":")
    spec = get_optimizer(name)
    if not separator:
        return name, {}
    known = PRESETS.get(name, {})
    if preset not in known:
        choices = ", ".join(f"{name}:{p}" for p in known) or "none"
        raise OptimizerError("optimizer", f"unknown preset {label!r}; known: {choices}")
    overrides = dict(known[preset])
    spec.config_class.parse(overrides)
    return name, overrides
