"""The package layout of docs/deviations.md ("Project layout"): import direction, no cycles, commands apart.

Reads every module's imports (function-level ones included, since a lazy import can hide a cycle
just as well) with :mod:`ast`; nothing is imported or run.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("generator", "hint_data", "hint_eval", "baselines", "schemas")


def _modules() -> dict[str, Path]:
    found = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join(parts)] = path
    return found


MODULES = _modules()


def _owner(name: str) -> str | None:
    """The project module that ``import name`` loads (a name inside a module resolves to the module)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _imports(module: str) -> dict[str, tuple[int, bool]]:
    """``{imported module: (line, at module level)}`` for the project modules ``module`` imports."""
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"))
    top = {id(node) for node in tree.body}
    out: dict[str, tuple[int, bool]] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [f"{node.module}.{a.name}" for a in node.names]
        else:
            continue
        for name in names:
            target = _owner(name)
            if target and target != module and not module.startswith(target + "."):  # own parents load anyway
                line, level = out.get(target, (node.lineno, False))
                out[target] = (min(line, node.lineno), level or id(node) in top)
    return out


GRAPH = {m: _imports(m) for m in MODULES}
PLUGIN_API = ("hint_eval", "hint_eval.api")
# the hint_data modules that may import the generator (lazily): regeneration, the audit, the gate's trigger rule,
# and the release metadata builders (README.md, croissant.json) that a public export rewrites
GENERATOR_USERS = ("hint_data.acquire", "hint_data.audit", "hint_data.triggers", "hint_data.metadata")


def test_imports_point_one_way():
    allowed = {"generator": {"generator", "schemas"}, "schemas": {"schemas"},
               "hint_data": {"hint_data", "schemas", "generator"}, "hint_eval": {"hint_eval", "hint_data", "schemas"},
               "baselines": {"baselines", "hint_eval", "hint_data", "schemas"}}
    wrong = [f"{m} imports {t} (line {line})" for m, targets in GRAPH.items() for t, (line, _) in targets.items()
             if t.split(".")[0] not in allowed[m.split(".")[0]]]
    wrong += [f"{m} imports {t} at module level (line {line}); hint_data imports the generator only lazily"
              for m, targets in GRAPH.items() if m.startswith("hint_data")
              for t, (line, top) in targets.items() if t.startswith("generator") and top]
    wrong += [f"{m} imports {t} (line {line}); only {', '.join(GENERATOR_USERS)} may (docs/design.md)"
              for m, targets in GRAPH.items() if m.startswith("hint_data") and m not in GENERATOR_USERS
              for t, (line, _) in targets.items() if t.startswith("generator")]
    wrong += [f"{m} imports {t} (line {line}); baselines use only the plugin API of hint_eval"
              for m, targets in GRAPH.items() if m.startswith("baselines")
              for t, (line, _) in targets.items() if t.startswith("hint_eval") and t not in PLUGIN_API]
    assert not wrong, "\n".join(wrong)


def test_no_import_cycles_even_behind_function_level_imports():
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = [stack.pop()]
            while component[-1] != v:
                component.append(stack.pop())
            if len(component) > 1:
                cycles.append(sorted(component))

    for module in MODULES:
        if module not in index:
            visit(module)
    assert not cycles, f"import cycles: {cycles}"


def test_commands_live_only_in_cli_modules():
    hosts = []
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        uses_click = any((isinstance(n, ast.Import) and any(a.name == "click" for a in n.names))
                         or (isinstance(n, ast.ImportFrom) and n.module == "click") for n in ast.walk(tree))
        leaf = module.rsplit(".", 1)[-1]
        is_cli = leaf in ("cli", "commands", "clikit") or leaf.endswith("_cli") or ".cli" in module
        if uses_click and not is_cli:
            hosts.append(module)
    assert not hosts, f"click commands outside the command modules: {hosts}"
