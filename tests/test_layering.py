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
