"""The engine's CLI subcommands: JSON output and one-line errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.helpers.cli import run_cli

S1_RUN5 = "kp=30,ki=155.1082,k1=0.1748,k4=0.00057"


def test_simulate_json_has_every_signal_and_metrics(capsys):
    code, out, _ = run_cli(
        capsys, "simulate", "--structure", "1", "--gains", S1_RUN5, "--wref", "0.25", "--json"
    )
    assert code == 0
    payload = json.loads(out)
    n = len(payload["t"])
    assert n == 4000
    for key in (
        "omega_motor",
        "omega_load",
        "torque_motor",
        "torque_shaft",
        "torque_shaft_estimate",
    ):
        assert len(payload[key]) == n
    assert payload["omega_load"][-1] == pytest.approx(0.25, abs=0.01)
    assert payload["metrics"]["rmse_track"] > 0


def test_simulate_options_change_the_response(capsys):
    base = json.loads(
        run_cli(capsys, "simulate", "--structure", "1", "--gains", S1_RUN5, "--json")[1]
    )

    def noisy_response() -> dict:
        argv = ["simulate", "--structure", "1", "--gains", S1_RUN5, "--noise", "0.01"]
        return json.loads(run_cli(capsys, *argv, "--seed", "3", "--json")[1])

    noisy = noisy_response()
    ideal = json.loads(
        run_cli(
            capsys, "simulate", "--structure", "1", "--gains", S1_RUN5, "--ideal-feedback", "--json"
        )[1]
    )
    assert noisy["omega_motor"] != base["omega_motor"]
    assert ideal["torque_motor"] != base["torque_motor"]
    again = noisy_response()
    assert again == noisy


def test_objective_single_and_csv(capsys, tmp_path):
    code, out, _ = run_cli(capsys, "objective", "--structure", "1", "--gains", S1_RUN5, "--json")
    single = json.loads(out)
    assert code == 0 and single["stable"] is True and 0 < single["J"] < 1
    csv_file = tmp_path / "candidates.csv"
    csv_file.write_text(
        "k1,kp,td,ki,k7\n-0.0145,30,0.203,199.5612,0.0015\n0.1692,30,0.203,190.8425,7e-5\n"
    )
    code, out, _ = run_cli(
        capsys, "objective", "--structure", "3", "--candidates", str(csv_file), "--json"
    )
    rows = json.loads(out)
    assert code == 0 and len(rows) == 2
    code, out, _ = run_cli(
        capsys,
        "objective",
        "--structure",
        "3",
        "--gains",
        "kp=30,ki=199.5612,k1=-0.0145,k7=0.0015,td=0.203",
        "--json",
    )
    assert rows[0]["J"] == json.loads(out)["J"]


def test_gains_and_poles_and_observer(capsys):
    code, out, _ = run_cli(
        capsys, "gains", "--structure", "1", "--omega", "30", "--xi", "0.7", "--json"
    )
    assert code == 0 and json.loads(out)["gains"]["kp"] == pytest.approx(11.37198, rel=1e-6)
    code, out, _ = run_cli(
        capsys,
        "poles",
        "--structure",
        "1",
        "--gains",
        S1_RUN5,
        "--t2-from",
        "1",
        "--t2-to",
        "5",
        "--steps",
        "3",
        "--json",
    )
    sweep = json.loads(out)
    assert code == 0 and sweep["t2_scales"] == [1.0, 3.0, 5.0] and sweep["stable"] is True
    code, out, _ = run_cli(
        capsys, "observer", "--omega-from", "30", "--omega-to", "300", "--steps", "4", "--json"
    )
    assert code == 0 and [r["omega"] for r in json.loads(out)] == [30.0, 120.0, 210.0, 300.0]


def test_robustness_map_json_and_table(capsys, tmp_path):
    problem = tmp_path / "problem.json"
    problem.write_text(json.dumps({"structure": 1, "limits": {"shaft_torque_peak": 3.0}}))
    args = ("robustness", "--problem", str(problem), "--gains", S1_RUN5, "--inertia", "1:10:2",
            "--tc", "1")  # fmt: skip
    code, out, _ = run_cli(capsys, *args, "--json")
    assert code == 0
    mapped = json.loads(out)
    assert mapped["inertia"] == [1.0, 10.0] and mapped["tc_factor"] == [1.0]
    peaks = [row[0] for row in mapped["limits"]["shaft_torque_peak"]]
    assert peaks[0] < 3.0 < peaks[1]  # run 5 keeps its shaft torque at T2n, not at 10·T2n
    margins = [row[0] for row in mapped["margins"]["shaft_torque_peak"]]
    assert margins == [3.0 - peak for peak in peaks]
    assert [row[0] for row in mapped["feasible"]] == [True, False]
    code, out, _ = run_cli(capsys, *args)
    rows = [line for line in out.splitlines() if line.lstrip().startswith(("1 ", "10 "))]
    assert code == 0 and len(rows) == 2
    assert "!" not in rows[0] and "!" in rows[1]  # the broken limit is marked


def test_an_ideal_feedback_robustness_map_is_over_inertia_alone(capsys):
    args = ("robustness", "--structure", "1", "--gains", S1_RUN5, "--inertia", "1:10:2",
            "--ideal-feedback")  # fmt: skip
    code, out, err = run_cli(capsys, *args, "--json")
    assert code == 0, err
    mapped = json.loads(out)
    assert mapped["tc_factor"] == [1.0] and [len(row) for row in mapped["J"]] == [1, 1]
    code, out, err = run_cli(capsys, *args, "--tc", "0.5:2:2")
    assert code == 2 and out == ""
    assert err.startswith("drivetune robustness: error: --tc: with ideal_feedback"), err
    code, out, err = run_cli(capsys, "robustness", "--structure", "1", "--gains", S1_RUN5,
                             "--tc", "1e-9")  # fmt: skip
    assert code == 2 and err.startswith("drivetune robustness: error: --tc: the factor 1e-09")


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["simulate", "--structure", "1", "--gains", "kp=30,ki=1,k1=0,k9=1"], "k9"),
        (["simulate", "--structure", "1", "--gains", "kp=30,ki=1,k1=0"], "k4"),
        (["simulate", "--structure", "1", "--gains", "kp=inf,ki=1,k1=0,k4=0"], "kp"),
        (["simulate", "--structure", "1", "--gains", "kp=abc,ki=1,k1=0,k4=0"], "kp"),
        (["simulate", "--structure", "4", "--gains", "kp=1"], "structure"),
        (["simulate", "--structure", "1", "--gains", S1_RUN5, "--t2-scale", "0"], "t2_scale"),
        (["simulate", "--structure", "1", "--gains", S1_RUN5, "--t2-scale", "-2"], "t2_scale"),
        (["objective", "--structure", "1"], "--gains"),
        (["objective", "--structure", "1", "--candidates", "/nonexistent.csv"], "nonexistent"),
        (["poles", "--structure", "1", "--gains", S1_RUN5, "--steps", "0"], "--steps"),
        (["robustness", "--structure", "1", "--gains", S1_RUN5, "--inertia", "1:x:4"],
         "--inertia"),
        (["robustness", "--structure", "1", "--gains", S1_RUN5, "--tc", "0:2:3"], "--tc"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_and_exit_2(capsys, argv, needle):
    code, out, err = run_cli(capsys, *argv)
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in err


def test_console_script_error_has_no_traceback():
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "drivetune.cli",
            "simulate",
            "--structure",
            "2",
            "--gains",
            "kp=1",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
