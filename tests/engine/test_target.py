"""numba's target: every module that defines compiled functions sets the engine's preference
before its first ``@njit`` (numba fixes its target then), whichever is imported first."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import llvmlite.binding as llvm
import pytest

ROOT = Path(__file__).resolve().parents[2]
COMPILED = sorted(
    p for p in (ROOT / "drivetune").rglob("*.py") if re.search(r"^@njit", p.read_text(), re.M)
)
CALL = "target.prefer_512_bit_vectors()\n"


def test_compiled_modules_are_the_known_ones():
    names = {p.relative_to(ROOT).as_posix() for p in COMPILED}
    assert {"drivetune/engine/kernels.py", "drivetune/engine/linear.py"} <= names


@pytest.mark.parametrize("path", COMPILED, ids=lambda p: p.name)
def test_every_compiled_module_sets_the_target_before_its_first_decoration(path):
    text = path.read_text()
    first = re.search(r"^@njit", text, re.M)
    assert first is not None
    call = text.find("\n" + CALL)
    assert 0 <= call < first.start(), f"{path.name}: {CALL.strip()} before the first @njit"


@pytest.mark.parametrize("first", COMPILED, ids=lambda p: p.name)
def test_the_first_compiled_module_imported_sets_the_target(first):
    module = ".".join(first.relative_to(ROOT).with_suffix("").parts)
    program = (
        f"import {module}\n"
        "from numba.core.registry import cpu_target\n"
        "print(cpu_target.target_context.codegen()._tm_features.endswith(',-prefer-256-bit'))\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CPU_FEATURES"}
    out = subprocess.run(
        [sys.executable, "-c", program], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    avx512 = "+avx512f" in llvm.get_host_cpu_features().flatten().split(",")
    assert out.stdout.strip() == str(avx512)
