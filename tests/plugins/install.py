"""Install an optimiser plugin the way pip would leave it: the module and a ``.dist-info`` with
its ``entry_points.txt``, in a directory put on ``sys.path``, so ``importlib.metadata`` finds the
entry point; the registry then rediscovers its plugins."""

from __future__ import annotations

import importlib
import shutil
import sys
import tomllib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from drivetune.optimizers import REGISTRY

EXAMPLE = Path(__file__).parent / "example_optimizer"


def write_distribution(target: Path, name: str, version: str, entry_points: dict[str, str]) -> None:
    """A ``.dist-info`` for distribution ``name`` declaring ``entry_points`` (name -> object)."""
    info = target / f"{name.replace('-', '_')}-{version}.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
    lines = "".join(f"{key} = {value}\n" for key, value in entry_points.items())
    (info / "entry_points.txt").write_text(f"[drivetune.optimizers]\n{lines}")


def install_example(target: Path) -> None:
    """Copy the example plugin's module and write its dist-info from its pyproject.toml."""
    pyproject = tomllib.loads((EXAMPLE / "pyproject.toml").read_text())
    project = pyproject["project"]
    for module in pyproject["tool"]["setuptools"]["py-modules"]:
        shutil.copy(EXAMPLE / f"{module}.py", target / f"{module}.py")
    entry_points = project["entry-points"]["drivetune.optimizers"]
    write_distribution(target, project["name"], project["version"], entry_points)


@contextmanager
def on_path(target: Path) -> Iterator[Path]:
    """``target`` on ``sys.path`` with the registry rediscovered; restored afterwards."""
    sys.path.insert(0, str(target))
    importlib.invalidate_caches()
    REGISTRY.reload()
    try:
        yield target
    finally:
        sys.path.remove(str(target))
        for name in [m for m, mod in sys.modules.items() if _from(mod, target)]:
            del sys.modules[name]
        REGISTRY.reload()


def _from(module: object, target: Path) -> bool:
    path = getattr(module, "__file__", None)
    return isinstance(path, str) and path.startswith(str(target))
