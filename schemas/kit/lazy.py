"""Lazy re-exports for package ``__init__`` modules (one helper for hint_data and hint_eval).

A package lists its public names as ``name -> "module:attribute"`` and gets a module
``__getattr__`` that imports the defining module on first access, so that importing the package
(or one light submodule of it) does not import every heavy dependency of its siblings.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_exports(package: str, table: Mapping[str, str],
                 namespace: dict[str, Any]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """Return ``(__getattr__, __dir__)`` for ``package`` that import the entries of ``table`` on use.

    ``namespace`` is the package's ``globals()``: a resolved name is cached there, so later
    accesses are plain attribute lookups.
    """

    def __getattr__(name: str) -> Any:
        target = table.get(name)
        if target is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module_name, attribute = target.split(":")
        value = getattr(importlib.import_module(module_name), attribute)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(table))

    return __getattr__, __dir__
