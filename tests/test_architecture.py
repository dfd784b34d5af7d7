"""The house rules that code review keeps missing: no import circle inside the package and no
module over 600 lines outside ``clampopt/kernels/`` (issue 29).

The import graph is built from the source with :mod:`ast`, not by importing: every
``import clampopt.x`` and ``from clampopt.x import y`` anywhere in a module counts, at module level
and inside functions alike (a function-level import hides a circle from the interpreter at import
time but not from the reader, and it breaks as soon as someone moves the import up). An edge goes
to the module named, or to ``clampopt.x.y`` when ``y`` is a submodule; the parent packages that
Python initialises on the way are not edges (else every package that re-exports its submodules
would be a circle with them). Imports under ``if TYPE_CHECKING:`` are left out (they never run).
Modules a registry loads by name (:mod:`clampopt.registry`) are strings, not imports, and so are
not edges either.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "clampopt"
MAX_LINES = 600


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    return skip


def import_graph() -> dict[str, set[str]]:
    """``module -> modules of clampopt it imports`` (rules in the module docstring)."""
    modules = _modules()
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(), str(path))
        skip = _type_checking_nodes(tree)
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(up + ([base] if base else []))
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            else:
                continue
            for t in targets:
                while t and t not in modules:  # `import clampopt.x.y` of a name inside a module
                    t = t.rpartition(".")[0]
                if t and t != name and t.startswith("clampopt"):
                    graph[name].add(t)
    return graph


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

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
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_graph_sees_function_level_and_relative_imports():
    graph = import_graph()
    # function-level: the simulate run imports the chatter package inside its functions
    assert "clampopt.checks.chatter" in graph["clampopt.runs.simulate"]
    assert "clampopt.io.plots.style" in graph["clampopt.io.plots.static"]
    assert import_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_circles():
    cycles = import_cycles(import_graph())
    assert not cycles, "import circles: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_modules_stay_below_600_lines_outside_kernels():
    too_long = {}
    for name, path in _modules().items():
        if name.startswith("clampopt.kernels"):
            continue
        n = len(path.read_text().splitlines())
        if n > MAX_LINES:
            too_long[name] = n
    assert not too_long, f"modules over {MAX_LINES} lines (split them by concept): {too_long}"


def test_one_modes_class():
    """The rigid model and the meshed workpiece share one ``Modes`` (shapes as rows): two
    classes of the name had transposed ``shapes``."""
    where = [name for name, path in _modules().items()
             for node in ast.parse(path.read_text()).body if isinstance(node, ast.ClassDef) and node.name == "Modes"]
    assert where == ["clampopt.model.dynamics"]


def test_cli_reference_is_current():
    """docs/cli.md is generated from the Typer app; an option added, renamed or re-documented
    without regenerating it fails here (as docs/configuration.md does in test_study.py)."""
    from clampopt.cli.reference import cli_reference

    text = (PACKAGE.parent / "docs" / "cli.md").read_text()
    assert text == cli_reference(), "docs/cli.md is out of date: python -m clampopt.cli.reference > docs/cli.md"
    for command in ("optimize", "schedule", "report", "toolpath"):
        assert f"## clampopt {command}" in text
    assert "HTML file (default results/<stem>/report.html)" in text  # report -o writes HTML, not .h5
