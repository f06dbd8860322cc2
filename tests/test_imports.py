"""The package's shape: no import cycles between its modules, no layer imports one above
it (the core none of ROS), and the runner's modules stay small enough to read at once."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("choirbot", "sim_bridge")
#: Lines a runner module may have without saying in its docstring why it needs more.
RUNNER_MODULE_LINES = 300
#: The layers, lowest first: a module imports from its own layer and those below, never
#: from one above (in functions neither: an import there is one all the same). Each
#: holds subpackages of choirbot, choirbot's own modules, or top-level packages.
LAYERS: tuple[frozenset[str], ...] = (
    frozenset({"choirbot.core", "choirbot.errors"}),  # numpy and scipy: no ROS
    # What every node shares. ``choirbot`` itself: it loads ``Pose`` lazily (in a
    # function), and every module imports it first as its package, which loads no ROS.
    frozenset({"choirbot.ros", "choirbot.communicator", "choirbot"}),
    frozenset({"choirbot.guidance", "choirbot.controller", "choirbot.safety", "sim_bridge"}),  # the nodes
    frozenset({"choirbot.viz"}),
    frozenset({"choirbot.runner"}),
    frozenset({"choirbot.sweep"}),
    frozenset({"choirbot.cli"}),
    frozenset({"choirbot.soak"}),  # runs the command line (``python -m choirbot.cli``) many times, judges each run
)
#: What is ROS among the third-party imports: these packages, those named so (rosidl's,
#: rcl's, message and interface packages: ``geometry_msgs``, ``choirbot_interfaces``...).
ROS_PACKAGES = frozenset({"rclpy", "rosbag2_py", "tf2_ros", "launch", "launch_ros", "ament_index_python"})
ROS_PREFIXES = ("rosidl_", "rcl_", "rmw")
ROS_SUFFIXES = ("_msgs", "_srvs", "_interfaces")


def modules() -> dict[str, Path]:
    found = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def import_lines(name: str, path: Path) -> list[tuple[int, str]]:
    """Every module an import statement anywhere in module ``name``'s file names, with
    its line (in functions and under ``TYPE_CHECKING`` too: a cycle there is one a
    refactoring can close), ``from a import b`` as both ``a`` and ``a.b``, relative ones
    resolved."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.extend((node.lineno, alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")[: len(package.split(".")) - node.level + 1] if node.level else []
            module = ".".join([*base, *([node.module] if node.module else [])])
            found.append((node.lineno, module))
            found.extend((node.lineno, f"{module}.{alias.name}") for alias in node.names)
    return found


def imports(name: str, path: Path) -> set[str]:
    """The modules :func:`import_lines` finds, without their lines."""
    return {imported for _, imported in import_lines(name, path)}


def loaded(name: str, imported: str, mods: dict[str, Path]) -> set[str]:
    """The package modules that importing ``imported`` from module ``name`` loads:
    importing ``a.b.c`` imports ``a`` and ``a.b`` first, so those count too, except
    ``name``'s own packages (they are being imported already when it is)."""
    own = {".".join(name.split(".")[:k]) for k in range(1, name.count(".") + 1)}
    parts = imported.split(".")
    return {m for k in range(1, len(parts) + 1) if (m := ".".join(parts[:k])) in mods} - own - {name}


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports (:func:`loaded`)."""
    mods = modules()
    return {name: {m for imported in imports(name, path) for m in loaded(name, imported, mods)}
            for name, path in mods.items()}  # fmt: skip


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


def layer_unit(module: str) -> str:
    """What :data:`LAYERS` places a module by: its subpackage of ``choirbot`` (or
    ``choirbot``'s own module, or ``choirbot`` itself), or its top-level package."""
    parts = module.split(".")
    return ".".join(parts[:2]) if parts[0] == "choirbot" else parts[0]


def layer_of(module: str) -> int:
    """The index of ``module``'s layer in :data:`LAYERS`."""
    unit = layer_unit(module)
    placed = [k for k, layer in enumerate(LAYERS) if unit in layer]
    assert placed, f"{module}: {unit} is in no layer: place it in LAYERS (tests/test_imports.py)"
    return placed[0]


def is_ros(module: str) -> bool:
    """Whether ``module`` is of ROS: rclpy, a message package, the rosidl machinery..."""
    top = module.split(".")[0]
    return top in ROS_PACKAGES or top.startswith(ROS_PREFIXES) or top.endswith(ROS_SUFFIXES)


def test_every_module_has_a_layer():
    unplaced = sorted({layer_unit(m) for m in modules()} - {unit for layer in LAYERS for unit in layer})
    assert not unplaced, f"in no layer: {unplaced}: place them in LAYERS"


def test_no_layer_imports_one_above_it():
    mods = modules()
    found = {
        (name, line, dep)
        for name, path in mods.items()
        for line, imported in import_lines(name, path)
        for dep in loaded(name, imported, mods)
        if layer_of(dep) > layer_of(name)
    }
    offenders = sorted(  # each import once, by the deepest module it loads
        f"{name}, line {line}: imports {dep} ({layer_unit(dep)} is above {layer_unit(name)})"
        for name, line, dep in found
        if not any(other[:2] == (name, line) and other[2].startswith(f"{dep}.") for other in found)
    )
    assert not offenders, "\n".join(offenders)


def test_the_core_imports_nothing_of_ros():
    """Not itself, nor through any package module it imports: the core runs without ROS."""
    mods, graph = modules(), import_graph()
    via: dict[str, list[str]] = {m: [m] for m in graph if layer_of(m) == 0}  # how each module is reached
    todo = list(via)
    while todo:
        module = todo.pop()
        for dep in sorted(graph[module] - via.keys()):
            via[dep] = [*via[module], dep]
            todo.append(dep)
    found: dict[tuple[str, int], str] = {}  # each import statement once, by the module it names first
    for module in via:
        for line, imported in import_lines(module, mods[module]):
            if is_ros(imported):
                found.setdefault((module, line), imported)
    offenders = [
        f"{module}, line {line}: imports {imported} (the core's import chain: {' -> '.join(via[module])})"
        for (module, line), imported in sorted(found.items())
    ]
    assert not offenders, "\n".join(offenders)


def test_ros_is_told_from_the_rest():
    assert all(map(is_ros, ["rclpy.node", "geometry_msgs.msg", "choirbot_interfaces.srv", "rosidl_runtime_py"]))
    assert not any(map(is_ros, ["numpy", "scipy.optimize", "yaml", "choirbot.core.robots"]))


@pytest.mark.parametrize("path", sorted((ROOT / "choirbot" / "runner").glob("*.py")), ids=lambda p: p.name)
def test_a_runner_module_is_small_or_says_why_not(path):
    lines = len(path.read_text().splitlines())
    if lines > RUNNER_MODULE_LINES:
        docstring = ast.get_docstring(ast.parse(path.read_text())) or ""
        why = f"over {RUNNER_MODULE_LINES} lines"
        assert why in docstring, f"{path.name}: {lines} lines, and its docstring does not say why it is {why}"
