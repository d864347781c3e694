"""The project's import graph read with :mod:`ast` (nothing is imported or run), and the layer check.

An edge ``module -> target`` is recorded for every way ``module`` can load ``target``:

- an ``import`` or ``from ... import`` statement, at module level or inside a function;
- a name reached through a package's lazy table (the ``_LAZY`` dict of an ``__init__`` that
  :func:`schemas.kit.lazy.lazy_exports` serves): ``from hint_eval import score``, or
  ``import hint_eval`` followed by ``hint_eval.score(...)``, is an import of the module that
  defines ``score``, not of the light package ``__init__``;
- a ``"package.module:attribute"`` string (a command table, a job a worker imports by name).

:func:`order_problems` checks the edges against a declared order of each package's parts.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

Edges = dict[str, tuple[int, bool]]  # imported module -> (first line, at module level)
LAZY_TABLE = "_LAZY"


def find_modules(root: Path, packages: Iterable[str]) -> dict[str, Path]:
    """``{dotted module name: path}`` for every ``.py`` file of ``packages`` under ``root``."""
    found = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join(parts)] = path
    return found


@dataclass
class ImportGraph:
    """The modules of the project, their parsed lazy tables, and who imports whom."""

    modules: dict[str, Path]
    lazy: dict[str, dict[str, str]]  # package -> {public name: "module:attribute"}
    edges: dict[str, Edges]

    @classmethod
    def read(cls, root: Path, packages: Iterable[str]) -> ImportGraph:
        """Parse every module of ``packages`` under ``root``."""
        modules = find_modules(root, packages)
        trees = {name: ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
                 for name, path in modules.items()}
        lazy = {name: table for name, tree in trees.items() if (table := _lazy_table(tree))}
        graph = cls(modules, lazy, {})
        graph.edges = {name: graph._imports(name, tree) for name, tree in trees.items()}
        return graph

    def owner(self, name: str) -> str | None:
        """The project module that loading ``name`` runs: a name inside a module resolves to the
        module, a name in a package's lazy table to the module the table points at."""
        seen = set()
        while name not in seen:
            seen.add(name)
            module = name
            while module and module not in self.modules:
                module = module.rpartition(".")[0]
            if not module:
                return None
            rest = name[len(module) + 1:].split(".")[0] if name != module else ""
            target = self.lazy.get(module, {}).get(rest)
            if target is None:
                return module
            name = target.replace(":", ".")
        return None

    def _imports(self, module: str, tree: ast.Module) -> Edges:
        top = {id(node) for node in tree.body}
        bound: dict[str, str] = {}  # local name -> the dotted project name it stands for
        found: list[tuple[str, int, bool]] = []  # (dotted name, line, at module level)
        package = module if self.modules[module].name == "__init__.py" else module.rpartition(".")[0]
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    found.append((alias.name, node.lineno, id(node) in top))
                    if alias.asname:
                        bound[alias.asname] = alias.name
                    else:
                        bound[alias.name.split(".")[0]] = alias.name.split(".")[0]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:  # relative: from the package, up level - 1
                    up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    base = ".".join(up + ([node.module] if node.module else []))
                for alias in node.names:
                    found.append((f"{base}.{alias.name}", node.lineno, id(node) in top))
                    bound[alias.asname or alias.name] = f"{base}.{alias.name}"
        inner = {id(node.value) for node in ast.walk(tree) if isinstance(node, ast.Attribute)}
        lazy_strings = {id(n) for node in tree.body if _assigns(node, LAZY_TABLE) for n in ast.walk(node)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and id(node) not in inner:
                chain = _dotted(node)
                if chain and chain[0] in bound:
                    found.append((".".join([bound[chain[0]], *chain[1:]]), node.lineno, False))
            elif (isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in lazy_strings
                  and _is_target_string(node.value)):
                found.append((node.value.replace(":", "."), node.lineno, False))
        out: Edges = {}
        for name, line, level in found:
            target = self.owner(name)
            if target and target != module and not module.startswith(target + "."):  # own parents load anyway
                first, was_top = out.get(target, (line, False))
                out[target] = (min(first, line), was_top or level)
        return out


def _assigns(node: ast.stmt, name: str) -> bool:
    targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(node, ast.AnnAssign) else []
    return any(isinstance(t, ast.Name) and t.id == name for t in targets)


def _lazy_table(tree: ast.Module) -> dict[str, str]:
    for node in tree.body:
        if _assigns(node, LAZY_TABLE) and isinstance(node.value, ast.Dict):
            return {k.value: v.value for k, v in zip(node.value.keys, node.value.values, strict=True)
                    if isinstance(k, ast.Constant) and isinstance(v, ast.Constant)}
    return {}


def _dotted(node: ast.Attribute) -> list[str] | None:
    parts = []
    value: ast.expr = node
    while isinstance(value, ast.Attribute):
        parts.append(value.attr)
        value = value.value
    return [value.id, *reversed(parts)] if isinstance(value, ast.Name) else None


def _is_target_string(text: str) -> bool:
    """``"package.module:attribute"``, the form lazy command tables and worker jobs use."""
    path, sep, attribute = text.partition(":")
    return bool(sep) and "." in path and attribute.isidentifier() and all(p.isidentifier() for p in path.split("."))


def order_problems(edges: Mapping[str, Edges], orders: Mapping[str, Iterable[str]]) -> list[str]:
    """Every edge that points up (or sideways) a declared order, one line each naming the module,
    the line and the rule.

    ``orders`` maps a package to its layers, lowest first; a layer is a space-separated string of
    the package's parts (subpackages or modules). A part may import parts of lower layers only;
    parts of one layer do not import each other. The package's own ``__init__`` may import any part.
    """
    problems = []
    for package, layers in orders.items():
        layers = list(layers)
        rank = {part: i for i, layer in enumerate(layers) for part in layer.split()}
        rule = " < ".join(", ".join(layer.split()) for layer in layers)
        for module, targets in edges.items():
            part = _part(package, module)
            for target, (line, top) in targets.items():
                other = _part(package, target)
                if part is None or other is None or part == other or rank.get(other, -1) < rank.get(part, -1):
                    continue
                where = "at module level" if top else "inside a function"
                way = "beside" if rank.get(other) == rank.get(part) else "above"
                problems.append(f"{module} line {line}: imports {target} {where}; {package} order ({rule}): "
                                f"{part} may not import {other}, {way} it")
    return sorted(problems)


def _part(package: str, module: str) -> str | None:
    """The part of ``package`` that ``module`` belongs to; None for the package itself or a module outside it."""
    if not module.startswith(package + "."):
        return None
    return module[len(package) + 1:].split(".")[0]


def parts_of(modules: Iterable[str], package: str) -> set[str]:
    """The direct parts (subpackages and modules) of ``package``."""
    return {part for module in modules if (part := _part(package, module))}
