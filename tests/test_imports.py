"""The package's shape: no import cycles between its modules, the runner never imports
the command line, and the runner's modules stay small enough to read at once."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("choirbot", "sim_bridge")
#: Lines a runner module may have without saying in its docstring why it needs more.
RUNNER_MODULE_LINES = 300


def modules() -> dict[str, Path]:
    found = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def imports(name: str, path: Path) -> set[str]:
    """Every module an import statement anywhere in module ``name``'s file names (in
    functions and under ``TYPE_CHECKING`` too: a cycle there is one a refactoring can
    close), ``from a import b`` as both ``a`` and ``a.b``, relative ones resolved."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")[: len(package.split(".")) - node.level + 1] if node.level else []
            module = ".".join([*base, *([node.module] if node.module else [])])
            names.add(module)
            names.update(f"{module}.{alias.name}" for alias in node.names)
    return names


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports. Importing ``a.b.c`` imports ``a`` and
    ``a.b`` first, so those count too, except a module's own packages (they are being
    imported already when it is)."""
    mods = modules()
    graph = {}
    for name, path in mods.items():
        own = {".".join(name.split(".")[:k]) for k in range(1, name.count(".") + 1)}
        deps = set()
        for imported in imports(name, path):
            parts = imported.split(".")
            deps.update(m for k in range(1, len(parts) + 1) if (m := ".".join(parts[:k])) in mods)
        graph[name] = deps - own - {name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_module_imports_itself_through_others():
    assert cycles(import_graph()) == []


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_relative_imports_are_followed():
    graph = import_graph()
    assert "sim_bridge.world" in graph["sim_bridge.simulator"]  # ``from .world import ...``


def test_the_runner_does_not_import_the_command_line():
    graph = import_graph()
    runner = [m for m in graph if m == "choirbot.runner" or m.startswith("choirbot.runner.")]
    assert runner
    offenders = {m: sorted(d for d in graph[m] if d.startswith("choirbot.cli")) for m in runner}
    assert not {m: d for m, d in offenders.items() if d}


@pytest.mark.parametrize("path", sorted((ROOT / "choirbot" / "runner").glob("*.py")), ids=lambda p: p.name)
def test_a_runner_module_is_small_or_says_why_not(path):
    lines = len(path.read_text().splitlines())
    if lines > RUNNER_MODULE_LINES:
        docstring = ast.get_docstring(ast.parse(path.read_text())) or ""
        why = f"over {RUNNER_MODULE_LINES} lines"
        assert why in docstring, f"{path.name}: {lines} lines, and its docstring does not say why it is {why}"
