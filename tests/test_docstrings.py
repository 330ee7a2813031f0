"""Every public function, method and class of the package is documented, numpydoc style.

Read from the source (ast), so nothing is imported: a public name needs a docstring, and a
function that takes parameters needs a ``Parameters`` section naming each of them. Private names
(a leading underscore), functions nested in functions and private modules (``_kernels``) are
exempt.
"""

from __future__ import annotations

import ast
import inspect
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# The repository folders that install as the tyreroad namespace (pyproject.toml package-dir).
PACKAGE_FOLDERS = ("tyreroad", "tread_model", "contact", "pipeline", "data")
# Pending: the solver branch rewrites these modules and writes their docstrings with them.
PENDING: tuple[str, ...] = ()

SECTION_HEADERS = {
    "Parameters",
    "Returns",
    "Yields",
    "Raises",
    "Warns",
    "Attributes",
    "Examples",
    "Notes",
    "See Also",
    "References",
    "Methods",
    "Other Parameters",
}


def package_modules() -> list[Path]:
    paths = []
    for folder in PACKAGE_FOLDERS:
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if rel.startswith(PENDING):
                continue
            if path.stem.startswith("_") and path.name != "__init__.py":
                continue
            paths.append(path)
    return paths


def parameter_names(node: ast.FunctionDef | ast.AsyncFunctionDef) -> list[str]:
    args = node.args
    names = [a.arg for a in (*args.posonlyargs, *args.args, *args.kwonlyargs)]
    if args.vararg:
        names.append(args.vararg.arg)
    if args.kwarg:
        names.append(args.kwarg.arg)
    return [n for n in names if n not in ("self", "cls")]


def documented_parameters(doc: str) -> set[str] | None:
    """Names listed in the docstring's ``Parameters`` section; None when it has none."""
    lines = inspect.cleandoc(doc).splitlines()
    for i in range(len(lines) - 1):
        if lines[i].strip() == "Parameters" and re.fullmatch(r"-{3,}", lines[i + 1].strip()):
            break
    else:
        return None
    names: set[str] = set()
    for j in range(i + 2, len(lines)):
        line = lines[j]
        if line.strip() in SECTION_HEADERS and j + 1 < len(lines) and lines[j + 1].startswith("--"):
            break
        if line and not line[0].isspace():
            head = line.split(" : ", 1)[0]
            names.update(n.strip().lstrip("*") for n in head.split(","))
    return names


def problems_in(source: str, where: str) -> list[str]:
    """Every public function, method or class of ``source`` that breaks the rule."""
    found = []

    def visit(body: list[ast.stmt], prefix: str) -> None:
        for node in body:
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                if not ast.get_docstring(node):
                    found.append(f"{where}: class {prefix}{node.name} has no docstring")
                visit(node.body, f"{prefix}{node.name}.")
            elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                if node.name.startswith("_"):
                    continue
                name = f"{prefix}{node.name}"
                doc = ast.get_docstring(node)
                if not doc:
                    found.append(f"{where}: {name}() has no docstring")
                    continue
                params = parameter_names(node)
                if not params:
                    continue
                listed = documented_parameters(doc)
                if listed is None:
                    found.append(f"{where}: {name}() has no Parameters section")
                elif missing := [p for p in params if p not in listed]:
                    found.append(f"{where}: {name}() does not document {', '.join(missing)}")

    visit(ast.parse(source).body, "")
    return found


def test_the_check_finds_what_it_must():
    bad = '''
def undocumented(x):
    pass

def no_section(x):
    """Says what it does, not what x is."""

def partial(x, y):
    """Half of it.

    Parameters
    ----------
    x : float
        The first [m].
    """

class Bare:
    def method(self, z):
        """Nothing on z."""

def _private(x):
    pass
'''
    found = problems_in(bad, "bad.py")
    assert found == [
        "bad.py: undocumented() has no docstring",
        "bad.py: no_section() has no Parameters section",
        "bad.py: partial() does not document y",
        "bad.py: class Bare has no docstring",
        "bad.py: Bare.method() has no Parameters section",
    ]
    good = '''
def fine(a, b, *rest, **options):
    """Both.

    Parameters
    ----------
    a, b : float
        Lengths [m].
    *rest : float
        More lengths [m].
    **options
        Passed on.
    """
'''
    assert problems_in(good, "good.py") == []


@pytest.mark.parametrize("path", package_modules(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_public_functions_have_numpydoc_parameters(path):
    found = problems_in(path.read_text(), path.relative_to(ROOT).as_posix())
    assert not found, "\n".join(found)


def test_no_pointer_to_a_design_file_outside_the_repository():
    # The project documents itself (docs/, docstrings); a reader must never be sent to a file
    # that does not ship with it. Spelled in two parts so that this test does not match itself.
    outside = "DESIGN" + ".md"
    files = [ROOT / "README.md", ROOT / "pyproject.toml"]
    for folder in (*PACKAGE_FOLDERS, "tests", "docs"):
        files += sorted((ROOT / folder).rglob("*"))
    hits = []
    for path in files:
        rel = path.relative_to(ROOT).as_posix()
        if path.suffix not in (".py", ".md", ".toml", ".txt") or rel.startswith(PENDING):
            continue
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if outside in line:
                hits.append(f"{rel}:{number}: {line.strip()}")
    assert not hits, "\n".join(hits)
