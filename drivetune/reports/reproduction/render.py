"""The reproduction report as Markdown (with its PNG figures beside it) and JSON files."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from drivetune.reports.reproduction.figures import write_figures
from drivetune.reports.reproduction.report import Reproduction

REPORT_JSON = "report.json"
REPORT_MD = "report.md"


def _tally(value: dict[str, int] | None) -> str:
    return "—" if value is None else f"{value['held']}/{value['of']}"


def _number(value: float | None) -> str:
    return "—" if value is None else f"{value:.4g}"


def _gains(gains: dict[str, float]) -> str:
    return ", ".join(f"{k} {v:.4g}" for k, v in gains.items())


def command_line(config: dict[str, Any]) -> str:
    """The ``drivetune reproduce`` command that computes a report of this configuration."""
    parts = [
        "drivetune reproduce",
        f"--runs {config['runs']}",
        f"--budget {config['budget']}",
        f"--seed {config['seed']}",
    ]
    if config["sensitivity_runs"] != 3:
        parts.append(f"--sensitivity-runs {config['sensitivity_runs']}")
    if config["quick_sensitivity"]:
        parts.append("--quick")
    return " ".join(parts)


def claims_table(report: dict[str, Any]) -> list[str]:
    """The verdict table: one row per claim."""
    lines = [
        "| # | claim | where | measured | paper says | run 5 | Table 1 runs | drivetune "
        "optimum | verdict | figure |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for number, row in enumerate(report["claims"], start=1):
        tuned = row["verdict_tuned"]
        verdict = f"**{row['verdict']}**" + (f" (optimum: {tuned})" if tuned else "")
        figure = f"[{row['figure']}]({row['figure']}.png)" if row["figure"] else "—"
        lines.append(
            f"| {number} | {row['sentence']} | {row['where']} | {row['quantity']} | "
            f"{row['paper_value'] or '—'} | {_tally(row['paper_gains'])} | "
            f"{_tally(row['table1_runs'])} | "
            f"{_tally(row['tuned_gains'])} | {verdict} | {figure} |"
        )
    return lines


def sensitivity_table(report: dict[str, Any]) -> list[str]:
    """One row per variant and structure: optimum, its gains, Table 1's gaps."""
    lines = [
        "| variant | structure | optimum J | optimum gains | Table 1 median gap | run 5 gap | "
        "best run gap |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in report["sensitivity"]["rows"]:
        lines.append(
            f"| {row['variant']} | {row['structure']} | {row['optimum']['J']:.6g} | "
            f"{_gains(row['optimum']['gains'])} | {row['gap_median']:.2%} | "
            f"{row['gap_run5']:.2%} | {row['gap_best']:.2%} |"
        )
    return lines


def details(report: dict[str, Any]) -> list[str]:
    """Every claim's rule and checks, folded."""
    lines: list[str] = []
    for number, row in enumerate(report["claims"], start=1):
        lines += [
            f"<details><summary>{number}. {row['id']}: {row['verdict']}</summary>",
            "",
            f"Rule: {row['rule']}.",
            "",
        ]
        for check in row["checks"]:
            values = ", ".join(f"{k} = {_number(v)}" for k, v in check["values"].items())
            mark = "holds" if check["holds"] else "fails"
            lines.append(f"- {check['label']} ({check['gains']}): {values} → {mark}")
        lines += ["", "</details>", ""]
    return lines


def _where(environment: dict[str, str]) -> str:
    """The words ' on <processor>, N cores': where the seconds were measured (a report written
    before the environment named the processor says nothing)."""
    if "cpu" not in environment:
        return ""
    return f" on {environment['cpu']}, {environment['cores']} cores"


def markdown(report: dict[str, Any]) -> str:
    """The whole report as Markdown; figures are linked by their file names."""
    config = report["config"]
    counts = report["verdict_counts"]
    closest = report["sensitivity"]["closest"]
    lines = [
        "# Reproduction of Kahsay et al., Energies 2026, 19(1), 32",
        "",
        f"    {command_line(config)}",
        "",
        f"{config['runs']} runs × {config['budget']} evaluations per study, seed "
        f"{config['seed']}; figure noise σ = {config['noise_sigma']:g} p.u.; computed in "
        f"{report['seconds']:.0f} s{_where(report['environment'])} "
        f"(drivetune {report['environment']['drivetune']}).",
        "",
        "Verdicts: " + ", ".join(f"{counts[k]} {k}" for k in counts) + ".",
        "",
        "Each claim is checked with the paper's own gains (Table 1, run 5; or the paper's "
        "design) — that decides the verdict — and with drivetune's optimum (the lowest-J run of "
        "its own BiOA study), shown beside it. *Run 5* and *drivetune optimum* count the checks "
        "that hold; *Table 1 runs* counts the runs for which every check holds. The rule of "
        "every claim and every number it compared are listed below the table.",
        "",
        "The paper's hardware claims (§4.2, Figs. 15-18) are checked on a *simulated bench*: "
        "the engine with the imperfections the paper names for its bench — Table 2's plant, a "
        "36,000-pulse motor encoder, the figures' measurement noise and a one-sample computation "
        "delay (MODEL.md §13). They are simulation results, never hardware results.",
        "",
        *claims_table(report),
        "",
        "## Gains",
        "",
        "| structure | gains | J (eq. 23) |",
        "|---|---|---|",
    ]
    for structure, gains in report["gains"].items():
        for name in ("run5", "tuned"):
            label = "Table 1 run 5" if name == "run5" else "drivetune optimum"
            lines.append(
                f"| {structure} ({label}) | {_gains(gains[name]['gains'])} | "
                f"{gains[name]['J']:.6g} |"
            )
    lines += [
        "",
        "## Scenario sensitivity",
        "",
        "Which unstated choice of the scoring problem moves the optimum towards Table 1: each "
        "variant changes one choice of drivetune's default problem; its optimum is the best of "
        f"{config['sensitivity_runs']} BiOA runs; a gap is (J of a Table 1 run − optimum) / "
        "optimum under that variant. ![sensitivity](sensitivity.png)",
        "",
        *sensitivity_table(report),
        "",
    ]
    for structure, best in closest["by_structure"].items():
        lines.append(
            f"Closest for Structure {structure}: {best['variant']} "
            f"(median gap {best['gap_median']:.2%})."
        )
    lines += [
        "",
        "One variant makes both columns of Table 1 closest: "
        + ("yes." if closest["one_variant_fits_both"] else "no."),
        "",
        "## Rules and checks",
        "",
        *details(report),
    ]
    return "\n".join(lines) + "\n"


def write_json(payload: Any, path: Path) -> Path:
    """Strict JSON (NaN or inf is a bug and raises), indented, with a final newline."""
    path.write_text(json.dumps(payload, allow_nan=False, indent=1) + "\n", encoding="utf-8")
    return path


def write_outputs(reproduction: Reproduction, out_dir: Path) -> list[Path]:
    """Write the PNGs, ``report.md`` and ``report.json`` into ``out_dir``; return the paths.

    The JSON gets the list of figure files under ``"figures"``.
    """
    figures = write_figures(reproduction.evidence, reproduction.report, out_dir)
    reproduction.report["figures"] = sorted(p.name for p in figures)
    md = out_dir / REPORT_MD
    md.write_text(markdown(reproduction.report), encoding="utf-8")
    return [*figures, md, write_json(reproduction.report, out_dir / REPORT_JSON)]
