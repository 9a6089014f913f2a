"""The import graph of intelligent_lead: no cycles and no upward imports.

A module may import its own subpackage and any *lower* layer. The order is the one in
``intelligent_lead/__init__.py``'s docstring.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import intelligent_lead

LAYERS = [
    ("errors", "messages", "atomic", "input_files", "_jit", "_checks"),
    ("geometry",),
    ("kinematics",),
    ("estimation",),
    ("lead",),
    ("navigation",),
    ("sim",),
    ("io",),
    ("runtime",),
    ("report",),
    ("experiments",),
    ("studies",),
    ("monitor",),
    ("cli", "__main__", "__init__"),
]
RANK = {name: rank for rank, names in enumerate(LAYERS) for name in names}
ROOT = Path(intelligent_lead.__file__).parent


def _unit(module_path: Path) -> str:
    rel = module_path.relative_to(ROOT)
    return rel.parts[0].removesuffix(".py")


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "intelligent_lead" and len(parts) > 1:
                found.add(parts[1])
    return found


MODULES = sorted(ROOT.rglob("*.py"))


def test_every_unit_has_a_layer() -> None:
    units = {_unit(p) for p in MODULES}
    assert units <= set(RANK), f"units without a layer: {units - set(RANK)}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_upward_imports(path: Path) -> None:
    own = _unit(path)
    for target in _imports(path):
        assert target in RANK, f"{path}: imports unknown unit {target}"
        if own == "__init__":
            assert RANK[target] <= RANK["errors"], f"top-level __init__ imports {target}"
            continue
        assert RANK[target] <= RANK[own], f"{path} ({own}) imports higher layer {target}"


def test_no_relative_imports_hide_layering() -> None:
    for path in MODULES:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                assert node.level == 0, f"{path}: use absolute imports"


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _top_level_imports(path: Path) -> set[str]:
    """Modules of ours imported at import time (not inside functions or TYPE_CHECKING)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: set[str] = set()

    def visit(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, ast.If):
                test = ast.unparse(node.test)
                if "TYPE_CHECKING" not in test:
                    visit(node.body)
                    visit(node.orelse)
            elif isinstance(node, ast.Try):
                visit(node.body)
            elif isinstance(node, ast.Import):
                found.update(a.name for a in node.names if a.name.startswith("intelligent_lead"))
            elif (
                isinstance(node, ast.ImportFrom)
                and node.module
                and node.level == 0
                and node.module.startswith("intelligent_lead")
            ):
                found.add(node.module)

    visit(tree.body)
    return found


def test_no_import_cycles() -> None:
    """The module graph (import-time imports) is acyclic."""
    names = {_module_name(p): p for p in MODULES}
    graph = {
        name: {m for m in _top_level_imports(path) if m in names and m != name}
        for name, path in names.items()
    }
    # a module importing a package also runs the package's __init__: add that edge
    for name in list(graph):
        parent = name.rpartition(".")[0]
        if parent in graph and parent != name:
            graph[name].add(parent)
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                cycle = [*stack[stack.index(nxt) :], nxt]
                # a package __init__ re-exporting its own submodules is not a cycle
                # (whichever node the search entered the cycle at)
                if not any(all(c.startswith(p) for c in cycle) for p in cycle):
                    raise AssertionError("import cycle: " + " -> ".join(cycle))
            elif state.get(nxt) is None:
                dfs(nxt)
        stack.pop()
        state[node] = 2

    for name in sorted(graph):
        if state.get(name) is None:
            dfs(name)
