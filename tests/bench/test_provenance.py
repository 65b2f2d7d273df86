"""``bench/provenance.py``: the machine described (:mod:`drivetune.host`), the load judged, the
compiled vector width read from assembly, one header that every benchmark prints."""

from __future__ import annotations

import ast
import subprocess
import sys
import time
from pathlib import Path

from bench import provenance
from docsite.results_pages import provenance_block

BENCH = Path(__file__).resolve().parents[2] / "bench"


def test_the_vector_extension_is_the_widest_flag() -> None:
    assert provenance.vector_extensions({"avx2", "fma", "avx512f", "avx512vl"}).startswith(
        "AVX-512"
    )
    assert provenance.vector_extensions({"avx2", "fma"}) == "AVX2 + FMA, no AVX-512"


def test_the_compiled_width_is_read_from_the_fmas_of_the_assembly() -> None:
    asm = (
        "\tvfmadd231pd\t%zmm1, %zmm2, %zmm3\n\tvfnmadd213pd\t(%rax), %zmm4, %zmm5\n"
        "\tvfmadd231pd\t%ymm1, %ymm2, %ymm3\n\tvfmadd231sd\t%xmm1, %xmm2, %xmm3\n"
    )
    counts = provenance.packed_fma_registers([asm])
    assert counts == {"zmm": 2, "ymm": 1, "xmm": 0}  # the scalar sd FMA is not packed
    assert provenance.vector_width(counts) == "512-bit (zmm)"
    assert provenance.vector_width({"zmm": 0, "ymm": 3, "xmm": 0}) == "256-bit (ymm)"


def test_the_machine_is_called_shared_only_when_the_load_says_so() -> None:
    cores = provenance.usable_cores()
    assert "quiet" in provenance.load_line("before", (0.1 * cores, 0.0, 0.0))
    busy = provenance.load_line("before", (2.0 * cores, 0.0, 0.0))
    assert "shared" in busy and "quiet" not in busy


def test_a_benchmark_s_own_load_does_not_make_the_machine_shared() -> None:
    cores = provenance.usable_cores()
    alone = provenance.load_line("after", (1.0 * cores, 0.0, 0.0), own=1.0 * cores)
    assert "quiet" in alone and "own processes" in alone
    beside = provenance.load_line("after", (2.0 * cores, 0.0, 0.0), own=1.0 * cores)
    assert "shared" in beside


def test_own_cpus_counts_the_cpu_time_of_the_benchmark_s_children() -> None:
    cpu_start, wall_start = provenance.cpu_seconds(), time.monotonic()
    burn = "import time\nwhile time.process_time() < 0.3: pass"
    subprocess.run([sys.executable, "-c", burn], check=True)  # 0.3 CPU-s, however loaded
    assert provenance.cpu_seconds() - cpu_start >= 0.3
    own = provenance.own_cpus(cpu_start, wall_start)
    assert own >= 0.3 / (time.monotonic() - wall_start)  # its wall time is at most this one


def test_the_header_is_the_block_the_results_pages_read() -> None:
    text = provenance.header("bench/example.py --repeats 1")
    block = provenance_block(text + "\n\nfigures\n")
    assert block == text
    lines = text.splitlines()
    assert lines[0] == "# provenance: bench/example.py --repeats 1"
    body = "\n".join(lines)
    for field in ("date:", "commit", "machine:", "family", "vector extensions:", "cores:"):
        assert field in body
    assert "load average before" in lines[-1]


def test_every_benchmark_runs_its_main_through_the_shared_header() -> None:
    missing = []
    for path in sorted(BENCH.glob("*.py")):
        if path.name in ("provenance.py", "numpy_loop.py"):  # the helper; a library
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        calls = [
            node.func.id
            for node in ast.walk(tree)
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
        ]
        if "measured" not in calls:
            missing.append(path.name)
    assert missing == []


def _git(root: Path, *args: str) -> None:
    subprocess.run(["git", *args], cwd=root, check=True, capture_output=True)


def test_a_rewritten_output_does_not_mark_the_next_benchmark_s_commit_dirty(
    tmp_path: Path,
) -> None:
    """``scripts/bench-all`` runs benchmarks one after another, each rewriting its output under
    ``bench/results/``: that is not a change to what the next one measures. A change anywhere
    else is."""
    (tmp_path / "bench" / "results").mkdir(parents=True)
    output, source = tmp_path / "bench" / "results" / "a.txt", tmp_path / "code.py"
    output.write_text("figure 1\n")
    source.write_text("x = 1\n")
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "one")
    assert "uncommitted" not in provenance.commit(tmp_path)
    output.write_text("figure 2\n")
    assert "uncommitted" not in provenance.commit(tmp_path)
    source.write_text("x = 2\n")
    assert provenance.commit(tmp_path).endswith(" + uncommitted changes")
