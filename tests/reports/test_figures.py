"""``drivetune figures`` writes every file, and each PNG is a valid, non-blank image."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from drivetune.cli import main
from drivetune.reports.figures import RunFigureData, StudyFigureData, study_figures

GAIN_STEMS = {
    "fig06d_observer_tradeoff",
    "fig09_poles",
    "fig10_response_0.05pu",
    "fig11_response_0.25pu",
    "fig12_response_0.5pu",
    "fig13_response_1pu",
}


def assert_valid_figures(out: Path, stems: set[str]) -> None:
    for stem in stems:
        png, svg = out / f"{stem}.png", out / f"{stem}.svg"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
        image = mpimg.imread(png)
        assert image.shape[0] > 200 and image.shape[1] > 200
        # non-blank: many distinct colours, not one flat background
        assert np.unique(image.reshape(-1, image.shape[-1]), axis=0).shape[0] > 20, png
        assert "<svg" in svg.read_text()[:2000], svg


def test_figures_for_gains(tmp_path, capsys):
    code = main(
        [
            "figures",
            "--structure",
            "1",
            "--gains",
            "kp=30,ki=155.1082,k1=0.1748,k4=0.00057",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out.split()
    assert len(printed) == 2 * len(GAIN_STEMS)
    assert_valid_figures(tmp_path, GAIN_STEMS)


@pytest.mark.slow
def test_study_figures_from_run_data(tmp_path):
    from drivetune.engine import Problem, evaluate_gains
    from drivetune.engine.paper import TABLE1

    problem = Problem(structure=3)
    runs = []
    for index, gains in enumerate(TABLE1[3][:3]):
        evaluation = evaluate_gains(problem, [gains[n] for n in problem.gain_names])
        history = [
            (1, 30, evaluation.J * 1.5),
            (2, 60, evaluation.J * 1.1),
            (3, 90, evaluation.J),
        ]
        runs.append(
            RunFigureData(index, evaluation.gains, evaluation.J, evaluation.metrics, history)
        )
    study = StudyFigureData(study_id=1, structure=3, optimizer="bioa", runs=runs, preferred_index=1)
    paths = study_figures(study, tmp_path)
    assert len(paths) == 2 * (len(GAIN_STEMS) + 3)
    assert_valid_figures(
        tmp_path, GAIN_STEMS | {"fig08_rmse_itae", "table1_J_distribution", "convergence"}
    )


def test_figures_bad_input_exits_2(tmp_path, capsys):
    assert main(["figures", "--out", str(tmp_path)]) == 2
    assert main(["figures", "--structure", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all("error" in line for line in err)


def test_the_convergence_of_a_multi_objective_study_is_its_hypervolume():
    """A multi-objective run's history holds the negated hypervolume (what the optimiser
    minimises): drawn as best-so-far J on a log axis it was an empty plot, with matplotlib's
    'Data has no positive values' warning on the terminal."""
    import warnings

    from drivetune.reports.plots import convergence_figure

    history = [(1, 30, -0.2), (2, 60, -0.5), (3, 90, -0.6)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the log-scale warning fails the test
        fig = convergence_figure([("run 1", history)], "convergence", measure="hypervolume")
    ax = fig.axes[0]
    assert ax.get_yscale() == "linear" and "hypervolume" in ax.get_ylabel()
    (line,) = ax.get_lines()
    assert list(line.get_ydata()) == [0.2, 0.5, 0.6]
    fig_j = convergence_figure([("run 1", [(1, 30, 2.0), (2, 60, 1.0)])], "convergence")
    assert fig_j.axes[0].get_yscale() == "log" and fig_j.axes[0].get_ylabel() == "best-so-far J"
