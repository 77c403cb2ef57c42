"""The package's layout rules, checked on the source with ``ast`` (issue 13, must-hold 3).

- no private name crosses a module boundary: ``from albo.x import _y`` or ``albo.x._y``
  (through any name bound to an albo module) in a module other than ``albo.x``;
- every module states its public names in ``__all__``;
- the source never cites "SPEC" (a document outside the repository; cite the paper's
  equations or ``docs/``).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGES = (SRC / "albo", SRC / "albo_paper")  # the library and the paper's reproduction
MODULES = sorted(path for package in PACKAGES for path in package.rglob("*.py"))


def module_name(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def is_module(name: str) -> bool:
    path = SRC.joinpath(*name.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def resolve(module: str, level: int, current: str, is_package: bool) -> str:
    """The absolute module of a (possibly relative) ``from ... import``."""
    if level == 0:
        return module
    base = current.split(".") if is_package else current.split(".")[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join([*base, module] if module else base)


def private_imports(path: Path) -> list[str]:
    """Every private name this module takes from another albo module."""
    current = module_name(path)
    tree = ast.parse(path.read_text(), filename=str(path))
    found, module_aliases = [], {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            source = resolve(node.module or "", node.level, current, path.name == "__init__.py")
            if not source.startswith("albo"):
                continue
            for alias in node.names:
                bound = alias.asname or alias.name
                if is_module(f"{source}.{alias.name}"):
                    module_aliases[bound] = f"{source}.{alias.name}"
                elif is_private(alias.name) and source != current:
                    found.append(f"line {node.lineno}: from {source} import {alias.name}")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("albo"):
                    bound = alias.asname or alias.name.split(".")[0]
                    module_aliases[bound] = alias.name if alias.asname else "albo"
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Attribute) and is_private(node.attr)):
            continue
        chain, value = [], node.value
        while isinstance(value, ast.Attribute):
            chain.append(value.attr)
            value = value.value
        if isinstance(value, ast.Name) and value.id in module_aliases:
            owner = ".".join([module_aliases[value.id], *reversed(chain)])
            if is_module(owner) and owner != current:
                found.append(f"line {node.lineno}: {owner}.{node.attr}")
    return found


def has_all(path: Path) -> bool:
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else [getattr(node, "target", None)]
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
            return True
    return False


@pytest.mark.parametrize("path", MODULES, ids=lambda p: module_name(p))
def test_no_private_name_crosses_a_module_boundary(path):
    assert private_imports(path) == []


@pytest.mark.parametrize("path", MODULES, ids=lambda p: module_name(p))
def test_every_module_states_its_public_names(path):
    assert has_all(path), f"{module_name(path)} has no __all__"


def test_the_source_cites_no_spec_document():
    files = [
        p for package in PACKAGES for p in package.rglob("*") if p.is_file() and p.suffix != ".pyc"
    ]
    citing = [
        f"{path.relative_to(SRC)}:{number}"
        for path in sorted(files)
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1)
        if "SPEC" in line
    ]
    assert citing == []


def test_the_checks_catch_what_they_look_for(tmp_path, monkeypatch):
    # the private-import and __all__ checks fail on a module that breaks them
    fake = tmp_path / "albo"
    (fake / "sub").mkdir(parents=True)
    (fake / "__init__.py").write_text("")
    (fake / "sub" / "__init__.py").write_text("")
    (fake / "sub" / "inner.py").write_text("_hidden = 1\n__all__ = []\n")
    bad = fake / "user.py"
    bad.write_text(
        "from albo.sub.inner import _hidden\n"
        "from .sub import inner\n"
        "import albo.sub.inner as alias\n"
        "x = inner._hidden + alias._hidden\n"
    )
    monkeypatch.setattr(__import__(__name__), "SRC", tmp_path)
    problems = private_imports(bad)
    assert len(problems) == 3, problems
    assert not has_all(bad) and has_all(fake / "sub" / "inner.py")


def test_no_public_function_shares_its_name_with_a_submodule():
    # importing albo.NAME (a submodule) would rebind albo.NAME from the function to the
    # module: albo.point_curvature(cloud) then failed on its second call in a process
    import pkgutil

    import albo

    modules = {module.name for module in pkgutil.iter_modules(albo.__path__)}
    assert (
        sorted(
            modules
            & set(albo.__all__) - {"regions", "evaluation", "datasets", "viz", "batch", "matching"}
        )
        == []
    )
    import albo.cloud_curvature  # noqa: F401  (what the operators import)

    assert callable(albo.point_curvature)
