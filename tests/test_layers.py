"""The layer rule of docs/design.md, checked on the real import graph (issue 22, must-hold 2).

Every ``import`` and ``from ... import`` of every module of ``albo`` and ``albo_paper`` is
read with ``ast`` — function-level and ``TYPE_CHECKING`` imports included — and resolved to
the module it names (``from albo.x import y`` names ``albo.x.y`` when that is a module,
else ``albo.x``). The rules: no module of the library imports the reproduction package,
and the graph of the library's modules has no cycle (neither has the whole graph).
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


def import_graph(src: Path = SRC, roots: tuple[str, ...] = (LIBRARY, PAPER)) -> dict:
    """Module → the set of modules of ``roots`` it imports (anywhere in its source)."""
    paths = {module_name(path, src): path for root in roots for path in (src / root).rglob("*.py")}

    def target(name: str) -> str | None:
        while name and name not in paths:
            name = name.rpartition(".")[0]
        return name or None

    graph = {}
    for name, path in paths.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges = set()
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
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


def test_the_library_never_imports_the_reproduction(graph):
    offenders = {
        module: sorted(t for t in targets if t.split(".")[0] == PAPER)
        for module, targets in graph.items()
        if module.split(".")[0] == LIBRARY
    }
    assert {m: t for m, t in offenders.items() if t} == {}


def test_the_library_has_no_import_cycle(graph):
    library = {
        m: {t for t in ts if t.split(".")[0] == LIBRARY}
        for m, ts in graph.items()
        if m.split(".")[0] == LIBRARY
    }
    assert find_cycle(library) == []


def test_the_whole_graph_has_no_import_cycle(graph):
    assert find_cycle(graph) == []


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
    graph = import_graph(tmp_path)
    assert graph["albo.a"] == {"albo.sub.b"}  # a function-level import counts
    assert graph["albo.sub.b"] == {"albo.a", "albo_paper.c"}  # relative, and the paper
    assert find_cycle(graph)[0] == find_cycle(graph)[-1]
    assert find_cycle({"x": {"y"}, "y": set()}) == []
