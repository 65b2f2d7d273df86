"""The results pages, written from the benchmark outputs committed under ``bench/results``.

Nothing on these pages is typed by hand: each shows one committed output as it is, under the
command that reproduces it (``scripts/bench-all`` reruns the cheap ones). Every output a
benchmark writes through ``bench/provenance.py`` starts with its provenance — machine (vendor,
family/model and microarchitecture, the vector width the kernel was compiled to, cores), load
during the run, commit and date; the page lifts that block to the top. An older output without
it is shown with a warning saying so.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"

#: The first line of the provenance block ``bench/provenance.py`` writes.
PROVENANCE_MARK = "# provenance:"


@dataclass(frozen=True)
class ResultPage:
    """One results page: a committed output and the command that reproduces it."""

    slug: str
    title: str
    source: str
    command: str
    about: str
    note: str = ""
    """What an output without a provenance block is known to have been measured on."""


PAGES: tuple[ResultPage, ...] = (
    ResultPage(
        "engine",
        "Engine throughput",
        "engine.txt",
        ".venv/bin/python bench/engine.py --repeats 5",
        "Evaluations per second of the compiled kernel (Structure 1, 8,000 controller steps per "
        "evaluation) by batch size and thread count, the kernel's compiled vector width and "
        "instruction counts, and the limit they imply on this machine.",
    ),
    ResultPage(
        "vector-width",
        "Vector width A/B",
        "vector_width.txt",
        ".venv/bin/python bench/vector_width.py --batches 8 32 256 4096 --rounds 7",
        "The engine's 512-bit vector preference against LLVM's 256-bit default on an AVX-512 "
        "host, kernel only, per CPU-second, at the batch of one population and at larger ones.",
    ),
    ResultPage(
        "machine",
        "The machine",
        "machine.txt",
        ".venv/bin/python bench/provenance.py",
        "The development machine as every benchmark describes it: CPU, microarchitecture, vector "
        "extensions, the width the engine's kernel is compiled to here (read from the compiled "
        "code), cores, hypervisor and load.",
    ),
    ResultPage(
        "repeatability",
        "Repeatability of the optimisers",
        "repeatability.md",
        "drivetune bench repeatability --structures 1,3 "
        "--optimizers bioa,bioa:paper,pso,gwo,de,cmaes,auto,random --runs 12 --budget 4000 "
        "--seed 0",
        "Equal budgets, 12 seeded runs per optimiser and structure: J statistics, fixed-budget "
        "gaps, fixed-target runs and ERT, pairwise tests (Holm-adjusted).",
    ),
    ResultPage(
        "auto-tuner",
        "The recommended tuner",
        "auto_tuner.txt",
        ".venv/bin/python bench/auto_tuner.py --jobs 2",
        "`auto` against plain CMA-ES at budgets 100, 300 and 1000 on the paper's problems and "
        "variants: worst gap and runs within 0.1 % and 0.01 % of the best known J.",
    ),
    ResultPage(
        "auto-tuner-s1-s3",
        "The recommended tuner on Structures 1 and 3, re-measured",
        "auto_tuner_quick.txt",
        ".venv/bin/python bench/auto_tuner.py --problems s1,s3 --budgets 300 1000 --runs 12",
        "`auto` against plain CMA-ES at budgets 300 and 1000 on the paper's Structures 1 and 3 "
        "(`scripts/bench-all` reruns it).",
    ),
    ResultPage(
        "reproduction",
        "Reproduction of the paper",
        "reproduction/report.md",
        "drivetune reproduce --out bench/results/reproduction",
        "Every claim of the paper re-measured, with its rule, verdict and figure.",
    ),
    ResultPage(
        "api-load",
        "API responsiveness",
        "load_open_quiet.txt",
        ".venv/bin/python bench/load.py --mode open --rate 200 --seconds 20",
        "The dashboard's mix of reads against a real `drivetune serve` with busy workers.",
    ),
    ResultPage(
        "stop-latency",
        "Stopping long work",
        "stop_latency.txt",
        ".venv/bin/python bench/stop_latency.py",
        "How long a cancelled study's workers take to go idle in the middle of a long batch.",
    ),
    ResultPage(
        "worker-memory",
        "Worker memory",
        "worker_memory.txt",
        ".venv/bin/python bench/worker_memory.py",
        "A worker process's resident memory after studies, and the signal cache's budget.",
    ),
    ResultPage(
        "export-agreement",
        "Controller export agreement",
        "export_agreement.txt",
        ".venv/bin/python bench/export_agreement.py",
        "Largest difference between the exported C/Python controller in closed loop and the "
        "engine's loop.",
    ),
)


def provenance_block(text: str) -> str | None:
    """The provenance lines at the top of an output (None when it has none)."""
    lines = text.splitlines()
    for start, line in enumerate(lines):
        if line.startswith(PROVENANCE_MARK):
            block = [line]
            for follow in lines[start + 1 :]:
                if not follow.startswith("#   "):
                    break
                block.append(follow)
            return "\n".join(block)
    return None


def _demoted(markdown: str) -> str:
    """Headings pushed two levels down, so an embedded report nests under the page's title."""
    return re.sub(r"^(#{1,4}) ", lambda m: "#" * (len(m.group(1)) + 2) + " ", markdown, flags=re.M)


def page_markdown(page: ResultPage) -> str:
    """The Markdown of one results page (the output embedded under its provenance)."""
    path = RESULTS / page.source
    lines = [f"# {page.title}", "", page.about, "", "Reproduce with:", ""]
    lines += ["```bash", page.command, "```", ""]
    if not path.exists():
        lines += [
            '!!! warning "Not measured yet"',
            f"    `bench/results/{page.source}` is not committed: run the command above.",
            "",
        ]
        return "\n".join(lines)
    text = path.read_text(encoding="utf-8")
    block = provenance_block(text)
    lines.append(f"Output: `bench/results/{page.source}`.")
    lines.append("")
    if block is None:
        lines += [
            '!!! warning "No machine description"',
            "    This output predates `bench/provenance.py` and does not say, in the shared "
            "form, the machine, load, commit and date it was measured at; its own header (below) "
            "is all there is. Rerun the command above to replace it.",
            "",
            *([f"    {page.note}"] if page.note else []),
            "",
        ]
    else:
        lines += ['!!! info "Where and when this was measured"', ""]
        lines += ["    ```text", *(f"    {row}" for row in block.splitlines()), "    ```", ""]
    if block is not None:  # shown in the box above
        text = text.replace(block, "", 1).lstrip("\n")
    if path.suffix == ".md":
        lines.append(_demoted(text))
    else:
        lines += ["```text", text.rstrip("\n"), "```"]
    return "\n".join(lines) + "\n"


def index_markdown() -> str:
    """The results overview: every page, its output and whether it has its provenance."""
    lines = [
        "# Results",
        "",
        "Every figure on these pages is a committed benchmark output, shown as the benchmark "
        "wrote it and regenerated from the file when the site is built. `scripts/bench-all` "
        "reruns the benchmarks that are cheap enough to rerun on a shared machine and rebuilds "
        "the site; the long ones name their command on their page.",
        "",
        "| page | output | machine description |",
        "|---|---|---|",
    ]
    for page in PAGES:
        path = RESULTS / page.source
        if not path.exists():
            state = "not measured yet"
        elif provenance_block(path.read_text(encoding="utf-8")) is None:
            state = "none (older output)"
        else:
            state = "yes"
        output = f"`bench/results/{page.source}`"
        lines.append(f"| [{page.title}]({page.slug}.md) | {output} | {state} |")
    return "\n".join(lines) + "\n"


def assets(page: ResultPage) -> list[Path]:
    """Files an embedded Markdown output links to (its PNG figures, beside it)."""
    path = RESULTS / page.source
    if path.suffix != ".md" or not path.exists():
        return []
    names = set(re.findall(r"\]\(([^)\s]+\.png)\)", path.read_text(encoding="utf-8")))
    return sorted(path.parent / name for name in names if (path.parent / name).exists())
