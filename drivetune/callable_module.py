"""A package that is also a function: ``drivetune.export`` is both the export package and
``drivetune.export(result)``, the Python API's :func:`drivetune.public.exporting.export`.

Python binds a subpackage to its parent's attribute of the same name whenever it is imported,
so the function cannot simply live at ``drivetune.export``; instead the package's module object
becomes callable (its class a :class:`types.ModuleType` subclass with ``__call__``), calling the
function, which is imported only when called. No imports of drivetune (a leaf, like
``errors.py``).
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import Any


class CallableModule(types.ModuleType):
    """A module whose call is ``__drivetune_call__`` (``"package.module:function"``)."""

    __drivetune_call__: str

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        module, _, function = self.__drivetune_call__.partition(":")
        return getattr(importlib.import_module(module), function)(*args, **kwargs)


def make_callable(module_name: str, target: str) -> None:
    """Make the imported module ``module_name`` callable as ``target`` (``"pkg.mod:function"``)."""
    module = sys.modules[module_name]
    module.__class__ = CallableModule
    module.__drivetune_call__ = target  # type: ignore[attr-defined]
