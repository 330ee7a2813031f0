"""Package structure: every module imports, no import cycles, no test-only imports at run time.

The import graph is built from the source (AST) of every module of the installed ``tyreroad``
package, so it does not depend on the order in which modules happen to be imported:

- module graph: an edge ``a -> b`` for each ``import``/``from ... import`` of ``b`` in ``a``
  outside any function body (what runs when ``a`` is imported). It must be acyclic: no module
  imports, directly or through others, a module that imports it back.
- room graph: at every package, its direct children (each module, and each subpackage with
  everything below it) are the nodes; an edge ``A -> B`` for each import, module-level or inside a
  function, from something in ``A`` to something in ``B``. It must be acyclic at every level, so
  the rooms (``tread_model``, ``contact.road``, ``contact.interface``, ``contact.solver``,
  ``pipeline``, ...) follow the data flow in one direction. A package importing its own children
  (re-exports, public aliases) is not an edge between siblings and is allowed.

A failure names the cycle, e.g. ``tyreroad.a -> tyreroad.b -> tyreroad.a`` with the importing
lines.
"""

from __future__ import annotations

import ast
import importlib
import pkgutil
import tomllib
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import pytest

REPO = Path(__file__).resolve().parent.parent
TEST_ONLY = ("mpmath", "pytest", "hypothesis", "_pytest")


@dataclass(frozen=True)
class Import:
    source: str  # importing module
    target: str  # imported tyreroad module (or the external top-level name)
    line: int
    in_function: bool


def declared_packages() -> list[str]:
    """The packages pyproject.toml ships (an editable install does not expose the mapped
    subpackages through ``tyreroad.__path__``, so the walk starts from each of them)."""
    pyproject = tomllib.loads((REPO / "pyproject.toml").read_text())
    return pyproject["tool"]["setuptools"]["packages"]


def all_modules() -> dict[str, ModuleType]:
    modules: dict[str, ModuleType] = {}
    for package_name in declared_packages():
        package = importlib.import_module(package_name)
        modules[package_name] = package
        for info in pkgutil.walk_packages(package.__path__, package_name + "."):
            modules[info.name] = importlib.import_module(info.name)
    return modules


def parse_imports(name: str, module: ModuleType, known: set[str]) -> list[Import]:
    """Every import statement of ``module``, resolved to a known module when it is tyreroad's.

    ``from pkg import name`` is an import of ``pkg.name`` when that is a module, else of ``pkg``.
    """
    tree = ast.parse(Path(module.__file__).read_text(), filename=module.__file__)
    package = name if hasattr(module, "__path__") else name.rpartition(".")[0]
    found: list[Import] = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inside = in_function or isinstance(
                child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda
            )
            if isinstance(child, ast.Import):
                for alias in child.names:
                    found.append(Import(name, alias.name, child.lineno, in_function))
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package
                    for _ in range(child.level - 1):
                        base = base.rpartition(".")[0]
                    base = f"{base}.{child.module}" if child.module else base
                else:
                    base = child.module or ""
                for alias in child.names:
                    full = f"{base}.{alias.name}"
                    found.append(
                        Import(name, full if full in known else base, child.lineno, in_function)
                    )
            visit(child, inside)

    visit(tree, False)
    return found


@pytest.fixture(scope="module")
def graph() -> tuple[dict[str, ModuleType], list[Import]]:
    modules = all_modules()
    known = set(modules)
    imports = [i for n, m in sorted(modules.items()) for i in parse_imports(n, m, known)]
    return modules, imports


def find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the directed graph as ``[a, b, ..., a]``, or None when it is acyclic.

    Iterative depth-first search with the three colours (unseen, on the stack, done); a back
    edge to a node on the stack closes a cycle.
    """
    nodes = sorted(set(edges) | {t for ts in edges.values() for t in ts})
    state = dict.fromkeys(nodes, 0)  # 0 unseen, 1 on the stack, 2 done
    for root in nodes:
        if state[root]:
            continue
        path = [root]
        pending = [iter(sorted(edges.get(root, ())))]
        state[root] = 1
        while pending:
            nxt = next(pending[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                pending.pop()
            elif state[nxt] == 1:
                return path[path.index(nxt) :] + [nxt]
            elif state[nxt] == 0:
                state[nxt] = 1
                path.append(nxt)
                pending.append(iter(sorted(edges.get(nxt, ()))))
    return None


def describe(cycle: list[str], imports: list[Import], owner=lambda m: m) -> str:
    """The cycle and, for each of its edges, the import lines that make it."""
    lines = [" -> ".join(cycle)]
    for a, b in zip(cycle[:-1], cycle[1:], strict=True):
        for i in imports:
            if owner(i.source) == a and owner(i.target) == b:
                where = "in a function" if i.in_function else "module level"
                lines.append(f"  {i.source}:{i.line} imports {i.target} ({where})")
    return "\n".join(lines)


def child_of(package: str, module: str) -> str | None:
    """The direct child of ``package`` that contains ``module`` (None if outside or the
    package itself)."""
    if not module.startswith(package + "."):
        return None
    return package + "." + module[len(package) + 1 :].split(".")[0]


# --- the cycle finder itself ---------------------------------------------------------------


def test_cycle_finder_finds_a_cycle_in_a_synthetic_graph():
    """a -> b -> c -> a (with a side branch and an acyclic part) is found and named in order."""
    edges = {"a": {"b", "x"}, "b": {"c"}, "c": {"a"}, "x": {"y"}, "p": {"q"}}
    assert find_cycle(edges) == ["a", "b", "c", "a"]
    assert find_cycle({"m": {"n"}, "n": {"m"}}) == ["m", "n", "m"]
    assert find_cycle({"s": {"s"}}) == ["s", "s"]


def test_cycle_finder_accepts_acyclic_graphs():
    """A diamond (two paths to one node) and a chain are not cycles."""
    assert find_cycle({"a": {"b", "c"}, "b": {"d"}, "c": {"d"}, "d": set()}) is None
    assert find_cycle({"a": {"b"}, "b": {"c"}}) is None
    assert find_cycle({}) is None


def test_room_graph_check_fails_on_siblings_importing_each_other():
    """The room aggregation: two modules of sibling packages importing each other's room through
    different modules (no module-level cycle) is still a room cycle."""
    imports = [
        Import("t.p.a", "t.q.c", 1, False),
        Import("t.q.d", "t.p.b", 2, True),
    ]
    module_edges: dict[str, set[str]] = {}
    for i in imports:
        module_edges.setdefault(i.source, set()).add(i.target)
    assert find_cycle(module_edges) is None
    rooms: dict[str, set[str]] = {}
    for i in imports:
        a, b = child_of("t", i.source), child_of("t", i.target)
        if a and b and a != b:
            rooms.setdefault(a, set()).add(b)
    cycle = find_cycle(rooms)
    assert cycle == ["t.p", "t.q", "t.p"]
    assert "t.q.d:2 imports t.p.b (in a function)" in describe(
        cycle, imports, lambda m: child_of("t", m)
    )


# --- the package ------------------------------------------------------------------------------


def test_every_module_imports_and_every_package_is_shipped(graph):
    """Every module under the declared packages imports (all_modules imported them), and every
    folder with an __init__.py under a shipped package is itself declared in pyproject.toml (else
    the wheel would silently lack it)."""
    modules, _ = graph
    declared = set(declared_packages())
    assert len(modules) > 40  # the package has ~60 modules; a broken walk finds a handful
    missing = sorted(n for n, m in modules.items() if hasattr(m, "__path__") and n not in declared)
    assert not missing, (
        f"packages not listed in pyproject.toml [tool.setuptools] packages: {missing}"
    )


def test_no_module_level_import_cycle(graph):
    modules, imports = graph
    module_level = [i for i in imports if not i.in_function and i.target in modules]
    edges: dict[str, set[str]] = {}
    for i in module_level:
        if i.source != i.target:
            edges.setdefault(i.source, set()).add(i.target)
    cycle = find_cycle(edges)
    assert cycle is None, "module-level import cycle:\n" + describe(cycle, module_level)


def test_no_cycle_among_rooms(graph):
    """At every package, its subpackages and modules import each other in one direction only,
    counting imports inside functions too."""
    modules, imports = graph
    internal = [i for i in imports if i.target in modules]
    for package in sorted(n for n, m in modules.items() if hasattr(m, "__path__")):
        edges: dict[str, set[str]] = {}
        for i in internal:
            a, b = child_of(package, i.source), child_of(package, i.target)
            if a and b and a != b:
                edges.setdefault(a, set()).add(b)
        cycle = find_cycle(edges)
        assert cycle is None, f"import cycle among the rooms of {package}:\n" + describe(
            cycle, internal, lambda m, p=package: child_of(p, m)
        )


def test_no_runtime_module_imports_test_only_packages(graph):
    """mpmath, pytest and hypothesis are test dependencies: no runtime module may import them,
    not even inside a function."""
    _, imports = graph
    bad = [
        f"{i.source}:{i.line} imports {i.target}"
        for i in imports
        if i.target.split(".")[0] in TEST_ONLY
    ]
    assert not bad, "runtime modules import test-only packages:\n" + "\n".join(bad)


def test_nothing_imports_the_old_top_level_names(graph):
    """Inside the package everything is imported as ``tyreroad.…``: a bare ``contact``,
    ``pipeline``, ``tread_model`` or ``data`` import would only work from a checkout."""
    _, imports = graph
    old = {"contact", "pipeline", "tread_model", "data"}
    bad = [
        f"{i.source}:{i.line} imports {i.target}" for i in imports if i.target.split(".")[0] in old
    ]
    assert not bad, "\n".join(bad)
