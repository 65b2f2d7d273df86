"""The package layering, checked: what may import what, and what the web process loads.

Dependency direction (docs/architecture.md): ``cli → service → reports → jobs → optimizers,
engine`` and ``service → export → engine``; engine and optimizers are pure libraries. The Python
API, ``public`` (re-exported by ``drivetune/__init__.py``), sits on top beside ``cli``:
``public → service, reports, jobs, export, engine, client``; nothing imports it and it does not
import ``cli``. The web application must start without the numerical stack (numba,
scipy.optimize): it loads on first use of an analysis route; ``import drivetune`` loads neither
it nor the web stack.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "drivetune"

#: Package → the drivetune packages it must never import (at any depth, lazily or not).
FORBIDDEN: dict[str, frozenset[str]] = {
    "engine": frozenset(
        {"optimizers", "export", "jobs", "service", "cli", "reports", "client", "identify"}
        | {"testbench", "public"}
    ),
    "optimizers": frozenset(
        {"engine", "export", "jobs", "service", "cli", "reports", "client", "public"}
    ),
    "export": frozenset({"optimizers", "jobs", "service", "cli", "reports", "client", "public"}),
    "jobs": frozenset({"service", "cli", "reports", "client", "public"}),
    "reports": frozenset({"service", "cli", "public"}),
    "service": frozenset({"cli", "public"}),
    "cli": frozenset({"public"}),
    # the Python API: a layer on top beside the CLI
    "public": frozenset({"cli"}),
    # identification fits the engine's twin to traces: a pure library above the engine only
    "identify": frozenset(
        {"optimizers", "export", "jobs", "service", "cli", "reports", "client", "testbench"}
        | {"public"}
    ),
    # the simulated bench is a second implementation of the drive: it talks to the service over
    # HTTP only and computes nothing with the engine it is meant to check
    "testbench": frozenset(
        {"engine", "optimizers", "export", "jobs", "service", "cli", "reports", "public"}
    ),
}

#: Modules at the package root and the drivetune packages they must never import.
ROOT_MODULES: dict[str, frozenset[str]] = {
    "errors.py": frozenset(FORBIDDEN) | {"client"},
    "callable_module.py": frozenset(FORBIDDEN) | {"client"},
    "client.py": frozenset(
        {"engine", "optimizers", "export", "jobs", "service", "reports", "cli", "public"}
    ),
    # the event-stream wire format, shared by the server and the client
    "sse.py": frozenset(FORBIDDEN) | {"client"},
    # the processor's description, shared by the benchmarks and the reports: standard library only
    "host.py": frozenset(FORBIDDEN) | {"client"},
    # the strict JSON decoder of request bodies and command-line files: standard library only
    "strict_json.py": frozenset(FORBIDDEN) | {"client"},
}


def imported_packages(path: Path) -> set[str]:
    """The first-level ``drivetune`` packages a module imports (every import statement)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "drivetune" and len(parts) > 1:
                found.add(parts[1])
    return found


#: The CLI modules that may import ``drivetune.service``: ``serve`` starts the web application.
#: Every other command is a front end over jobs, reports, export and the engine, as the API is.
CLI_INTO_SERVICE = frozenset({"serve_cmds.py"})


def violations() -> list[str]:
    broken = []
    for path in sorted((PACKAGE / "cli").rglob("*.py")):
        if path.name not in CLI_INTO_SERVICE and "service" in imported_packages(path):
            broken.append(f"{path.relative_to(ROOT)} imports drivetune.service")
    for package, forbidden in sorted(FORBIDDEN.items()):
        for path in sorted((PACKAGE / package).rglob("*.py")):
            for target in sorted(imported_packages(path) & forbidden):
                broken.append(f"{path.relative_to(ROOT)} imports drivetune.{target}")
    for name, forbidden in sorted(ROOT_MODULES.items()):
        for target in sorted(imported_packages(PACKAGE / name) & forbidden):
            broken.append(f"drivetune/{name} imports drivetune.{target}")
    return broken


def test_the_import_parser_sees_lazy_and_nested_imports(tmp_path: Path) -> None:
    module = tmp_path / "m.py"
    module.write_text(
        "import drivetune.jobs.db\n"
        "from drivetune.service import api\n"
        "def f():\n    from drivetune.cli.output import emit_json\n"
        "from . import sibling\n"
    )
    assert imported_packages(module) == {"jobs", "service", "cli"}


def test_packages_import_only_downwards() -> None:
    assert violations() == []


def _modules_loaded_by(statement: str) -> list[str]:
    code = f"import json, sys\n{statement}\nprint(json.dumps(sorted(sys.modules)))\n"
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout)


def _numerical(modules: list[str]) -> list[str]:
    return [
        m
        for m in modules
        if m == "numba" or m.startswith(("numba.", "scipy.optimize", "drivetune.engine.kernels"))
    ]


@pytest.mark.parametrize(
    "statement",
    [
        "from drivetune.service.api import create_app",
        "from drivetune.service.api.app import create_app",
        "import drivetune.engine, drivetune.engine.errors, drivetune.engine.parameters",
        "import drivetune.optimizers",
        "import drivetune",
        "import drivetune; drivetune.tune, drivetune.Problem, drivetune.compare, drivetune.export",
    ],
)
def test_start_up_loads_neither_numba_nor_scipy_optimize(statement: str) -> None:
    assert _numerical(_modules_loaded_by(statement)) == []


def test_importing_drivetune_loads_no_web_stack_database_or_plotting() -> None:
    heavy = ("fastapi", "starlette", "uvicorn", "sqlalchemy", "matplotlib", "pandas", "httpx")
    loaded = _modules_loaded_by("import drivetune")
    assert [m for m in loaded if m.split(".")[0] in heavy] == []
    assert [m for m in loaded if m.startswith("drivetune.")] == []


def test_every_public_name_of_drivetune_resolves() -> None:
    import drivetune
    import drivetune.public as public

    for name in drivetune.__all__:
        assert getattr(drivetune, name) is not None, name
    assert set(drivetune.__all__) <= set(public.__all__)
    with pytest.raises(AttributeError):
        _ = drivetune.no_such_name  # type: ignore[attr-defined]


def test_the_check_sees_the_numerical_stack_when_it_loads() -> None:
    loaded = _modules_loaded_by("from drivetune.engine import Problem")
    assert "numba" in _numerical(loaded)


def test_every_public_engine_name_resolves() -> None:
    import drivetune.engine as engine

    for name in engine.__all__:
        assert getattr(engine, name) is not None, name
    with pytest.raises(AttributeError):
        _ = engine.no_such_name  # type: ignore[attr-defined]


def test_the_shared_error_base_depends_on_nothing() -> None:
    assert imported_packages(PACKAGE / "errors.py") == set()
    assert imported_packages(PACKAGE / "callable_module.py") == set()


# -- import cycles inside a package, and bench/ against tests/ ----------------------------------

BENCH = ROOT / "bench"


def module_name(path: Path, root: Path = ROOT) -> str:
    """The dotted name of a module file under ``root`` (a package's ``__init__``: the package)."""
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _runtime_nodes(tree: ast.AST) -> list[ast.AST]:
    """Every node of a module but those under ``if TYPE_CHECKING:`` (not imported at run time)."""
    nodes: list[ast.AST] = []
    stack = [tree]
    while stack:
        node = stack.pop()
        nodes.append(node)
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                stack.extend(child.orelse)
            else:
                stack.append(child)
    return nodes


def imported_modules(source: str, name: str, is_package: bool, known: set[str]) -> set[str]:
    """The modules of ``known`` that module ``name`` imports at run time, at any depth
    (module-level and function-level, absolute and relative; ``from a import b`` counts as
    ``a.b`` when that is a module, else as ``a``)."""
    found: set[str] = set()
    for node in _runtime_nodes(ast.parse(source)):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = name.split(".") if is_package else name.split(".")[:-1]
                parts = parts[: len(parts) - (node.level - 1)]
                base = ".".join([*parts, *([node.module] if node.module else [])])
            targets = [
                f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base
                for alias in node.names
            ]
        else:
            continue
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target:
                found.add(target)
    return found


def import_graph(root: Path, package: str) -> dict[str, set[str]]:
    """Module → the modules it imports, for every module of ``root/package``."""
    paths = sorted((root / package).rglob("*.py"))
    known = {module_name(p, root) for p in paths}
    return {
        module_name(p, root): imported_modules(
            p.read_text(encoding="utf-8"), module_name(p, root), p.name == "__init__.py", known
        )
        for p in paths
    }


def intra_package_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import cycles among the modules of one first-level package (``drivetune.jobs.*``):
    strongly connected components of more than one module, or a module importing itself.
    Imports of the first-level package itself (its ``__init__``) are not edges: every module
    of a package imports it implicitly."""

    def package(module: str) -> str:
        return ".".join(module.split(".")[:2])

    edges = {
        m: {t for t in targets if t in graph and package(t) == package(m) and t != package(m)}
        for m, targets in graph.items()
    }
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or v in edges[v]:
                found.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return sorted(found)


def bench_imports_of_tests(bench: Path = BENCH) -> list[str]:
    """``bench/`` files that import anything from ``tests`` (shared support is in testsupport/)."""
    broken = []
    for path in sorted(bench.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom) and node.level == 0
                else []
            )
            if any(n == "tests" or n.startswith("tests.") for n in names):
                broken.append(f"{path.relative_to(bench.parent)}:{node.lineno}")
    return broken


def test_no_import_cycles_inside_a_package() -> None:
    assert intra_package_cycles(import_graph(ROOT, "drivetune")) == []


def test_the_cycle_rule_finds_planted_cycles(tmp_path: Path) -> None:
    jobs = tmp_path / "drivetune" / "jobs"
    jobs.mkdir(parents=True)
    for package in (tmp_path / "drivetune", jobs):
        (package / "__init__.py").write_text("")
    # a function-level import back, as the former jobs/threads.py <-> jobs/thread_settings.py
    (jobs / "threads.py").write_text(
        "def engine_threads():\n    from drivetune.jobs.thread_settings import Settings\n"
    )
    (jobs / "thread_settings.py").write_text("from drivetune.jobs.threads import LIMIT\n")
    # a relative module-level cycle of three, and a pair under TYPE_CHECKING (no cycle)
    (jobs / "a.py").write_text("from . import b\n")
    (jobs / "b.py").write_text("from .c import x\n")
    (jobs / "c.py").write_text("import drivetune.jobs.a\n")
    (jobs / "d.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from . import e\n"
    )
    (jobs / "e.py").write_text("from drivetune.jobs import d\n")
    graph = import_graph(tmp_path, "drivetune")
    assert intra_package_cycles(graph) == [
        ["drivetune.jobs.a", "drivetune.jobs.b", "drivetune.jobs.c"],
        ["drivetune.jobs.thread_settings", "drivetune.jobs.threads"],
    ]


def test_bench_imports_nothing_from_tests() -> None:
    assert bench_imports_of_tests() == []


def test_the_bench_rule_finds_a_planted_import(tmp_path: Path) -> None:
    bench = tmp_path / "bench"
    bench.mkdir()
    (bench / "fine.py").write_text("from testsupport.reference import x\nimport testsx\n")
    (bench / "bad.py").write_text("import os\n\ndef f():\n    from tests.helpers import y\n")
    (bench / "worse.py").write_text("import tests\n")
    assert bench_imports_of_tests(bench) == ["bench/bad.py:4", "bench/worse.py:1"]
