"""The layer rule of docs/design.md, checked on the real import graph (issue 22, must-hold 2).

Every ``import`` and ``from ... import`` of every module of ``albo`` and ``albo_paper`` is
read with ``ast`` — function-level imports included — and resolved to the module it names
(``from albo.x import y`` names ``albo.x.y`` when that is a module, else ``albo.x``). The
rules: no module of the library imports the reproduction package, not even for annotations
(``if TYPE_CHECKING:`` imports count there), and the graph of the imports that run has no
cycle in the library (nor in the whole graph). An import under ``if TYPE_CHECKING:`` names a
type for the annotations and never runs, so it is no edge of that graph: a layer may
annotate with a type of the layer above it (``albo.point_normals`` with ``PointCloud``,
whose ``surface_mesh`` calls down into it).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
LIBRARY, PAPER = "albo", "albo_paper"


def module_name(path: Path, src: Path) -> str:
    parts = path.relative_to(src).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def type_checking_imports(tree: ast.AST) -> set[int]:
    """The ids of the import nodes inside ``if TYPE_CHECKING:`` blocks of a module."""
    guarded = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            test = node.test
            name = test.attr if isinstance(test, ast.Attribute) else getattr(test, "id", "")
            if name == "TYPE_CHECKING":
                guarded |= {id(n) for child in node.body for n in ast.walk(child)}
    return guarded


def import_graph(
    src: Path = SRC, roots: tuple[str, ...] = (LIBRARY, PAPER), *, annotations: bool = True
) -> dict:
    """Module → the set of modules of ``roots`` it imports (anywhere in its source).

    With ``annotations=False`` the imports under ``if TYPE_CHECKING:`` are left out.
    """
    paths = {module_name(path, src): path for root in roots for path in (src / root).rglob("*.py")}

    def target(name: str) -> str | None:
        while name and name not in paths:
            name = name.rpartition(".")[0]
        return name or None

    graph = {}
    for name, path in paths.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges = set()
        tree = ast.parse(path.read_text(), filename=str(path))
        skipped = set() if annotations else type_checking_imports(tree)
        for node in ast.walk(tree):
            if id(node) in skipped:
                continue
            if isinstance(node, ast.Import):
                named = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = package.split(".")
                    parts = parts[: len(parts) - (node.level - 1)]
                    base = ".".join([*parts, base] if base else parts)
                named = [
                    f"{base}.{alias.name}" if f"{base}.{alias.name}" in paths else base
                    for alias in node.names
                ]
            else:
                continue
            edges |= {t for t in map(target, named) if t is not None and t != name}
        graph[name] = edges
    return graph


def find_cycle(graph: dict) -> list[str]:
    """One cycle of the graph as a list of modules (first = last), or [] when there is none."""
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    path: list[str] = []

    def visit(node: str) -> list[str]:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        state[node] = 2
        path.pop()
        return []

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return []


@pytest.fixture(scope="module")
def graph() -> dict:
    return import_graph()


@pytest.fixture(scope="module")
def runtime_graph() -> dict:
    return import_graph(annotations=False)


def test_the_library_never_imports_the_reproduction(graph):
    offenders = {
        module: sorted(t for t in targets if t.split(".")[0] == PAPER)
        for module, targets in graph.items()
        if module.split(".")[0] == LIBRARY
    }
    assert {m: t for m, t in offenders.items() if t} == {}


def test_the_library_has_no_import_cycle(runtime_graph):
    library = {
        m: {t for t in ts if t.split(".")[0] == LIBRARY}
        for m, ts in runtime_graph.items()
        if m.split(".")[0] == LIBRARY
    }
    assert find_cycle(library) == []


def test_the_whole_graph_has_no_import_cycle(runtime_graph):
    assert find_cycle(runtime_graph) == []


def test_the_reproduction_imports_the_library(graph):
    # the graph is the real one: the paper's modules do reach the library
    assert "albo.pairs" in graph["albo_paper.fig7"]
    assert "albo.evaluation.statistics" in graph["albo_paper.claims"]


def test_the_checks_catch_what_they_look_for(tmp_path):
    for package in ("albo", "albo/sub", "albo_paper"):
        (tmp_path / package).mkdir(parents=True)
        (tmp_path / package / "__init__.py").write_text("")
    (tmp_path / "albo" / "a.py").write_text("def f():\n    from albo.sub import b\n")
    (tmp_path / "albo" / "sub" / "b.py").write_text("from .. import a\nimport albo_paper.c\n")
    (tmp_path / "albo_paper" / "c.py").write_text("from albo.a import f\n")
    (tmp_path / "albo" / "d.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from albo.a import f\n"
    )
    assert import_graph(tmp_path)["albo.d"] == {"albo.a"}  # for the paper rule
    assert import_graph(tmp_path, annotations=False)["albo.d"] == set()  # not for cycles
    graph = import_graph(tmp_path)
    assert graph["albo.a"] == {"albo.sub.b"}  # a function-level import counts
    assert graph["albo.sub.b"] == {"albo.a", "albo_paper.c"}  # relative, and the paper
    assert find_cycle(graph)[0] == find_cycle(graph)[-1]
    assert find_cycle({"x": {"y"}, "y": set()}) == []
