"""An unstable run exports with a warning in every file, the JSON and the CLI (issue 27)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from drivetune.cli import main
from drivetune.engine.problem import Problem
from drivetune.export import describe_controller, render
from drivetune.export.description import UNSTABLE_WARNING

UNSTABLE = "kp=0.1,ki=300,k1=0.5,k4=-0.05"  # flagged unstable on the default problem
STABLE = "kp=30,ki=155.1082,k1=0.1748,k4=0.00057"


def gains(text: str) -> dict[str, float]:
    return {k: float(v) for k, v in (item.split("=") for item in text.split(","))}


def test_the_stability_flag_is_the_engines() -> None:
    problem = Problem(structure=1)
    for text, stable in ((UNSTABLE, False), (STABLE, True)):
        d = describe_controller(1, gains(text), problem=problem)
        assert d.stable is stable and (d.warning is None) is stable


@pytest.mark.parametrize("fmt", ["c", "json", "python", "fmu"])
def test_every_rendering_of_an_unstable_controller_carries_the_warning(fmt: str) -> None:
    d = describe_controller(1, gains(UNSTABLE))
    files = render(d, fmt, "double")
    for name, text in files.items():
        flat = " ".join(text.replace("*", " ").replace("#", " ").split())
        assert "WARNING: these gains are flagged unstable" in flat or fmt == "json", name
    stable_files = render(describe_controller(1, gains(STABLE)), fmt, "double")
    assert not any("WARNING" in text for text in stable_files.values())
    if fmt == "json":
        (text,) = files.values()
        doc = json.loads(text)
        assert doc["stable"] is False and doc["warning"] == UNSTABLE_WARNING
        (stable_text,) = stable_files.values()
        assert json.loads(stable_text)["stable"] is True
        assert "warning" not in json.loads(stable_text)


def test_the_cli_says_so_in_one_line(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    args = ["export", "--structure", "1", "--format", "json", "--out", str(tmp_path)]
    assert main([*args, "--gains", UNSTABLE]) == 0
    err = capsys.readouterr().err
    assert [line for line in err.splitlines() if "warning" in line] == [
        f"drivetune export: warning: {UNSTABLE_WARNING}"
    ]
    assert main([*args, "--gains", STABLE]) == 0
    assert "warning" not in capsys.readouterr().err


def test_gains_unstable_at_the_export_rate_are_flagged_and_warned(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """Stable where they were tuned (0.5 ms) but unstable at ``--ts 0.1``: the engine's flags on
    the same problem at that rate say so; the export said ``"stable": true`` without a word."""
    at_rate = Problem.from_dict({"structure": 1, "scenario": {"Ts": 0.1}})
    assert not at_rate.evaluate(np.array([list(gains(STABLE).values())])).stable[0]
    d = describe_controller(1, gains(STABLE), Ts=0.1)
    assert d.stable is True and d.stable_at_Ts is False and d.warning is not None
    assert "0.1 s" in d.warning and "0.0005 s" in d.warning and d.warning != UNSTABLE_WARNING
    same_rate = describe_controller(1, gains(STABLE), Ts=0.0005)
    assert same_rate.stable_at_Ts is True and same_rate.warning is None
    args = ["export", "--structure", "1", "--format", "json", "--out", str(tmp_path)]
    assert main([*args, "--gains", STABLE, "--ts", "0.1"]) == 0
    err = capsys.readouterr().err
    assert f"drivetune export: warning: {d.warning}" in err.splitlines()
    doc = json.loads((tmp_path / "drivetune_ctrl.json").read_text())
    assert doc["stable"] is False and doc["warning"] == d.warning
    stored = describe_controller(1, gains(STABLE), Ts=0.1, stable=True)  # a stored run's flag
    assert stored.stable_at_Ts is False and stored.warning == d.warning


@pytest.mark.parametrize("Ts", [2.5e-4, 1e-4, 1e-5, 1e-6])
def test_gains_stable_at_faster_rates_export_without_a_warning(Ts: float) -> None:
    """The rate check is the linearised loop's spectral radius at the export's Ts: eq. (23)'s
    linear-stability flag squares the loop matrix a fixed number of times (a horizon in samples),
    so at 1e-5 s it flagged Table 1's gains unstable although their response is the same."""
    d = describe_controller(1, gains(STABLE), Ts=Ts)
    assert d.stable_at_Ts is True and d.warning is None


def test_a_transport_delay_export_at_a_fast_rate_is_checked_not_refused() -> None:
    """The problem's search box (td up to 0.203 s) does not decide the export of td = 0.01 s:
    at 1e-5 s that is 1000 delay samples, analysed; it was refused naming bounds.td."""
    problem = Problem(structure=3, delay="transport")
    s3 = {"kp": 30.0, "ki": 155.0, "k1": 0.17, "k7": 0.001, "td": 0.01}
    d = describe_controller(3, s3, problem=problem, Ts=1e-5)
    assert d.stable_at_Ts is True and d.warning is None
    slow = describe_controller(3, {**s3, "td": 0.2}, problem=problem, Ts=1e-6)  # 200,000 samples
    assert slow.stable_at_Ts is None and "not checked" in str(slow.warning)
