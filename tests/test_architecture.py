"""The package's shape: rooms that import only the floors below them.

Reads every module of ``drake_hds`` with ``ast`` (nothing is imported) and collects its
imports, those at module level and those inside functions alike, then checks three rules:

1. **No import circle.** The module graph has an edge from a module to every module of
   ``drake_hds`` it imports: ``import a.b`` depends on ``a.b``; ``from a import n`` on ``a``
   (a package's ``__init__``) and, where ``a.n`` is a module, on ``a.n`` too; relative imports
   are resolved against the importing module's package. A package is not counted as a
   dependency of its submodules (Python runs a package's ``__init__`` first, but a package
   that re-exports its modules would otherwise be a circle with each of them). Every cycle
   of the graph fails, named module by module.
2. **No module over** :data:`MAX_LINES` **lines without a reason.** A longer module's
   docstring must hold a paragraph that starts with ``Long because`` (at the start of a line)
   and says why it stays one module (e.g. ``Long because the Eq. 2 controller's kernels and
   its LeafSystem share one cache layout``).
3. **No private name across packages.** A dotted name's first part that starts with ``_``
   (not a dunder), a module ``_scene`` or a function ``_helper``, is private to the package
   that holds it: ``drake_hds.robot._scene`` and ``drake_hds.skills.build._x`` to
   ``drake_hds.robot`` and ``drake_hds.skills``. Only modules inside that package may import
   it. The top-level ``drake_hds._io`` and ``drake_hds._yaml`` are private to ``drake_hds``,
   which every module is inside: the library's shared plumbing (atomic files, typed YAML),
   not part of its public face.

And, what the three serve, the floors themselves (:data:`FLOORS`): a room (a subpackage, or
a module at the top level) imports only rooms of lower floors, so that rooms on one floor
are independent of each other.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

PACKAGE = "drake_hds"
ROOT = Path(__file__).resolve().parents[1] / PACKAGE

#: The most lines a module may have without a ``Long because`` paragraph in its docstring.
MAX_LINES = 600
LONG_BECAUSE = "Long because"


#: The rooms, from the bottom floor up (``""``: ``drake_hds/__init__.py``), as the package
#: docstring of ``drake_hds`` lists them; ``disturbances`` sits above ``outputs`` because a
#: disturbance that waits for an event reads the activation level the metrics call "on".
FLOORS: list[set[str]] = [
    {"", "errors", "kernel"},
    {"paths", "progress", "instrument", "_io", "_yaml", "interface"},
    {"neural", "primitives", "robot", "outputs"},
    {"disturbances", "control", "coordination"},
    {"skills"},
    {"prediction"},
    {"scenario"},
    {"bench", "sweep", "learning"},
    {"tune"},
    {"cli"},
]


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES: dict[str, Path] = {_module_name(p): p for p in sorted(ROOT.rglob("*.py"))}
PACKAGES = {name for name, path in MODULES.items() if path.name == "__init__.py"}


def _package_of(module: str) -> str:
    """The package a module is in (a package's ``__init__`` is in the package itself)."""
    return module if module in PACKAGES else module.rpartition(".")[0]


def _imports(module: str) -> list[tuple[int, str, list[str]]]:
    """(line, imported module, names imported from it) of every import in ``module``."""
    tree = ast.parse(MODULES[module].read_text(), filename=str(MODULES[module]))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name, []) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                package = _package_of(module).split(".")
                package = package[: len(package) - (node.level - 1)]
                base = ".".join(package + ([base] if base else []))
            found.append((node.lineno, base, [alias.name for alias in node.names]))
    return found


def _ours(name: str) -> bool:
    return name == PACKAGE or name.startswith(PACKAGE + ".")


def dependency_graph() -> dict[str, set[str]]:
    """Module -> the modules of the package it imports (see the module docstring)."""
    graph: dict[str, set[str]] = {name: set() for name in MODULES}
    for module in MODULES:
        for _, target, names in _imports(module):
            if not _ours(target):
                continue
            if target in MODULES:
                graph[module].add(target)
            for name in names:
                if f"{target}.{name}" in MODULES:
                    graph[module].add(f"{target}.{name}")
        graph[module].discard(module)
    return graph


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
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
            if len(component) > 1:
                components.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return components


def _cycle_path(graph: dict[str, set[str]], component: list[str]) -> list[str]:
    """One circle through the component, from its first module back to it."""
    start, members = component[0], set(component)
    paths = {start: [start]}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(graph[v] & members):
                if w == start:
                    return paths[v] + [start]
                if w not in paths:
                    paths[w] = paths[v] + [w]
                    nxt.append(w)
        frontier = nxt
    return component


def _private_owner(dotted: str) -> str | None:
    """The package that a dotted name's first private part belongs to, or None."""
    parts = dotted.split(".")
    for k, part in enumerate(parts):
        if part.startswith("_") and not (part.startswith("__") and part.endswith("__")):
            return _package_of(".".join(parts[:k]))
    return None


def test_the_walk_sees_the_package():
    """The checks below read real modules: the CLI, the scenario rooms and their imports."""
    graph = dependency_graph()
    assert {"drake_hds.cli", "drake_hds.scenario.run", "drake_hds.skills.analysis"} <= set(graph)
    assert "drake_hds.scenario.build" in graph["drake_hds.scenario.run"]
    assert "drake_hds.scenario.config" in graph["drake_hds.scenario"]
    # A function-level import counts: the view command loads the scenario only when it runs.
    assert "drake_hds.scenario" in graph["drake_hds.cli.view"]


def test_no_import_circle():
    graph = dependency_graph()
    circles = [" -> ".join(_cycle_path(graph, c)) for c in import_cycles(graph)]
    assert not circles, "import circles:\n" + "\n".join(circles)


def test_the_cycle_check_finds_a_circle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert import_cycles(graph) == [["a", "b", "c"]]
    assert _cycle_path(graph, ["a", "b", "c"]) == ["a", "b", "c", "a"]


def _room(module: str) -> str:
    return module.split(".")[1] if "." in module else ""


def test_every_room_has_a_floor():
    rooms = {_room(m) for m in MODULES}
    placed = set().union(*FLOORS)
    assert rooms == placed, (f"without a floor: {sorted(rooms - placed)}; "
                             f"no longer there: {sorted(placed - rooms)}")


def test_a_room_imports_only_lower_floors():
    floor = {room: k for k, rooms in enumerate(FLOORS) for room in rooms}
    upward = sorted(
        f"{module} -> {target}" for module, targets in dependency_graph().items()
        for target in targets
        if _room(module) != _room(target) and floor[_room(target)] >= floor[_room(module)]
    )
    assert not upward, "imports of a room on the same or a higher floor:\n" + "\n".join(upward)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_a_long_module_says_why(module):
    path = MODULES[module]
    lines = len(path.read_text().splitlines())
    if lines <= MAX_LINES:
        return
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    assert any(line.startswith(LONG_BECAUSE) for line in doc.splitlines()), (
        f"{path.relative_to(ROOT.parent)} has {lines} lines (> {MAX_LINES}): split it, or "
        f"say why not in a docstring paragraph starting {LONG_BECAUSE!r}"
    )


def test_no_private_name_from_another_package():
    found = []
    for module in MODULES:
        for line, target, names in _imports(module):
            if not _ours(target):
                continue
            for dotted in [target] + [f"{target}.{name}" for name in names]:
                owner = _private_owner(dotted)
                if owner is not None and not (module == owner
                                              or module.startswith(owner + ".")):
                    found.append(f"{MODULES[module].relative_to(ROOT.parent)}:{line}: "
                                 f"{dotted} (private to {owner})")
    assert not found, "private names imported from another package:\n" + "\n".join(found)


def test_the_private_check_knows_whose_a_name_is():
    assert _private_owner("drake_hds.robot._scene.RobotScene") == "drake_hds.robot"
    assert _private_owner("drake_hds.skills.build._helper") == "drake_hds.skills"
    assert _private_owner("drake_hds._io.write_json") == "drake_hds"
    assert _private_owner("drake_hds.skills.build.hull_points") is None


#: The shipped skill's object, which the library's code must not mention: it takes whatever
#: object a scene and a skill spec name (docstrings and comments may use it as an example).
#: (The can's name is also an English word, so it is not searched for.)
OBJECT_NAME = "book"


def _code_names(tree: ast.AST) -> list[tuple[int, str]]:
    """(line, text) of every string constant that is not a docstring or other bare string
    statement, and of every identifier, attribute, argument and definition name."""
    bare = {id(node.value) for node in ast.walk(tree)
            if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in bare:
            found.append((node.lineno, node.value))
        for attr in ("id", "attr", "name", "arg"):
            value = getattr(node, attr, None)
            if isinstance(value, str):
                found.append((getattr(node, "lineno", 0), value))
    return found


def test_the_library_names_no_object_outside_docstrings_and_comments():
    pattern = re.compile(rf"(?<![a-z]){OBJECT_NAME}", re.IGNORECASE)
    offending = [f"{module}:{line}: {text[:60]!r}"
                 for module, path in MODULES.items()
                 for line, text in _code_names(ast.parse(path.read_text()))
                 if pattern.search(text)]
    assert not offending, offending
