"""The Python API (``drivetune.tune``, ``Problem``, ``simulate``, ``compare``, ``export``): the
same numbers as the CLI with the same seed, the same validation as the HTTP API, and figures."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import drivetune
from drivetune.engine import simulate as engine_simulate
from drivetune.reports.stats import Sample, compare_samples
from tests.helpers.cli import run_cli

RUNS, BUDGET = 3, 60
NARROW = {"structure": 1, "bounds": {"kp": [10, 20]}}


@pytest.fixture(scope="module")
def auto_result() -> drivetune.TuneResult:
    return drivetune.tune({"structure": 1}, runs=RUNS, budget=BUDGET, seed=0, progress=False)


@pytest.fixture(scope="module")
def pso_result() -> drivetune.TuneResult:
    return drivetune.tune(
        drivetune.Problem(structure=1), "pso", runs=RUNS, budget=BUDGET, seed=0, progress=False
    )


def test_tune_gives_the_numbers_of_drivetune_tune_with_the_same_seed(capsys, auto_result) -> None:
    code, out, _ = run_cli(
        capsys, "tune", "--structure", "1", "--optimizer", "auto", "--runs", str(RUNS),
        "--budget", str(BUDGET), "--seed", "0", "--json",
    )  # fmt: skip
    assert code == 0
    report = json.loads(out)
    assert [r["J"] for r in report["runs"]] == auto_result.J
    assert [r["gains"] for r in report["runs"]] == [run.gains for run in auto_result.runs]
    assert [r["seed"] for r in report["runs"]] == [run.seed for run in auto_result.runs]
    assert report["summary"] == auto_result.summary


def test_a_problem_a_dict_and_a_file_tune_alike(tmp_path: Path) -> None:
    path = tmp_path / "drive.json"
    path.write_text(json.dumps(NARROW))
    results = [
        drivetune.tune(source, "cmaes", runs=2, budget=40, seed=3, progress=False)
        for source in (drivetune.Problem(**NARROW), NARROW, path, str(path))
    ]
    assert all(r.J == results[0].J for r in results)
    assert all(10 <= run.gains["kp"] <= 20 for run in results[0].runs)
    other_seed = drivetune.tune(NARROW, "cmaes", runs=2, budget=40, seed=4, progress=False)
    assert other_seed.J != results[0].J


def test_the_result_summarises_its_runs(auto_result) -> None:
    J = np.array(auto_result.J)
    assert auto_result.best.J == J.min()
    assert auto_result.best_gains == auto_result.runs[int(J.argmin())].gains
    stats = auto_result.statistics
    assert stats["best"] == J.min() and stats["worst"] == J.max()
    assert stats["median"] == float(np.median(J)) and stats["std"] == pytest.approx(J.std(ddof=1))
    preferred = auto_result.summary["preferred_run_index"]
    assert auto_result.preferred is not None and auto_result.preferred.index == preferred
    assert auto_result.preferred_gains == auto_result.runs[preferred].gains
    assert all(run.nfev == BUDGET and run.history for run in auto_result.runs)
    assert all(set(run.metrics) == {"T2n", "3T2n", "5T2n"} for run in auto_result.runs)
    with pytest.raises(IndexError, match="run"):
        auto_result.run(RUNS)


def test_to_pandas_is_table_1(auto_result) -> None:
    frame = auto_result.to_pandas()
    assert list(frame.index) == list(range(1, RUNS + 1))
    assert list(frame.columns) == ["kp", "ki", "k1", "k4", "J", "nfev", "stable"]
    assert frame["J"].tolist() == auto_result.J


def test_the_figures_draw_every_run_and_every_signal(auto_result) -> None:
    convergence = auto_result.plot_convergence()
    assert len(convergence.axes[0].lines) == RUNS
    responses = auto_result.plot_responses(t2_scales=(1.0, 3.0), scenario={"wref": 0.5})
    assert len(responses.axes) == 4 and all(len(ax.lines) == 2 for ax in responses.axes)
    speed = responses.axes[0].lines[0].get_ydata()
    assert speed[-1] == pytest.approx(0.5, abs=0.05)  # the motor settles at the 0.5 p.u. step


def test_simulate_is_the_engine_loop_of_the_problem(auto_result) -> None:
    gains = auto_result.best_gains
    response = drivetune.simulate({"structure": 1}, auto_result.best, t2_scales=(1.0, 2.0))
    expected = engine_simulate(1, gains, t2_scales=(1.0, 2.0))
    assert np.array_equal(response.omega_motor, expected.omega_motor)
    shorter = drivetune.simulate(
        drivetune.Problem(structure=1), gains, scenario={"horizon": 1.0, "load_time": 0.5}
    )
    assert shorter.omega_motor.shape == (1, 2000)


def test_compare_is_the_services_statistics(auto_result, pso_result) -> None:
    comparison = drivetune.compare(auto_result, pso_result)
    expected = compare_samples(
        [Sample("auto", tuple(auto_result.J)), Sample("pso", tuple(pso_result.J))]
    )
    assert comparison.samples == expected["samples"] and comparison.pairs == expected["pairs"]
    assert "auto vs pso" in str(comparison)
    samples, pairs = comparison.to_pandas()
    assert list(samples.index) == ["auto", "pso"] and len(pairs) == 1
    assert list(drivetune.compare(auto_result, auto_result).samples) == ["auto", "auto (2)"]
    with pytest.raises(ValueError, match="at least two"):
        drivetune.compare(auto_result)


def test_export_writes_the_files_of_drivetune_export(capsys, tmp_path: Path, auto_result) -> None:
    gains = auto_result.best_gains
    text = ",".join(f"{k}={v!r}" for k, v in gains.items())
    code, _, _ = run_cli(
        capsys, "export", "--structure", "1", "--gains", text, "--format", "c",
        "--out", str(tmp_path / "cli"),
    )  # fmt: skip
    assert code == 0
    exported = drivetune.export(gains, problem={"structure": 1}, format="c")
    paths = exported.write(tmp_path / "api")
    assert sorted(p.name for p in paths) == ["drivetune_ctrl.c", "drivetune_ctrl.h"]
    for path in paths:
        assert path.read_text() == (tmp_path / "cli" / path.name).read_text()


def test_export_of_a_result_takes_its_preferred_run_and_verifies(auto_result) -> None:
    exported = drivetune.export(auto_result, format="python")
    assert exported.description.gain_dict == auto_result.preferred_gains
    assert "optimizer" in exported.files["drivetune_ctrl.py"]
    assert exported.verify().passed
    other = drivetune.export(auto_result, format="json", run=auto_result.best.index)
    assert (
        json.loads(other.files["drivetune_ctrl.json"])["gains"]["kp"]["value"]
        == (auto_result.best_gains["kp"])
    )
    with pytest.raises(ValueError, match="problem"):
        drivetune.export(auto_result.best)


def test_a_bad_problem_is_refused_naming_the_field(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"plant\.T2n"):
        drivetune.Problem(structure=1, plant={"T2n": -1})
    with pytest.raises(ValueError, match="structure"):
        drivetune.Problem.from_dict({"plant": {}})
    with pytest.raises(ValueError, match="no_such_field"):
        drivetune.tune({"structure": 1, "no_such_field": 1}, progress=False)
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    with pytest.raises(ValueError, match="broken.json is not valid JSON"):
        drivetune.Problem.from_json(broken)
    with pytest.raises(ValueError, match="optimizer"):
        drivetune.tune({"structure": 1}, "no-such-optimizer", runs=1, budget=10, progress=False)


def test_a_problem_round_trips_through_its_dict_and_json(tmp_path: Path) -> None:
    problem = drivetune.Problem(structure=3, plant={"T2n": 0.5}, delay="transport")
    assert drivetune.Problem.from_dict(problem.to_dict()) == problem
    path = tmp_path / "p.json"
    path.write_text(problem.to_json())
    assert drivetune.Problem.from_json(path) == problem
    assert problem.gain_bounds()["kp"] == (0.0, 30.0)
    assert "T2n" in repr(problem)


def test_a_multi_objective_tunes_convergence_is_its_hypervolume() -> None:
    """As ``drivetune figures`` draws it: the histories hold the negated hypervolume."""
    import warnings

    result = drivetune.tune(
        {"structure": 1, "objectives": ["J", "torque_peak"]}, optimizer="nsga2", runs=1, budget=60
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # matplotlib's "no positive values" on a log axis
        ax = result.plot_convergence().axes[0]
    assert ax.get_yscale() == "linear" and ax.get_ylabel() == "best-so-far hypervolume"
    assert all(value > 0 for value in ax.lines[0].get_ydata())
