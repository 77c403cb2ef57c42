"""No public signature of the core says ``Any`` where a concrete type exists (issue 22).

The rule read from the signatures (``inspect``; annotations are strings under
``from __future__ import annotations``): ``Any`` may appear only in forwarded arguments
(``*args: Any``, ``**options: Any``), as the value type of a str-keyed record
(``dict[str, Any]``, the JSON-like ``params``) and in ``IO[Any]`` (text or bytes by mode).
The type checker itself runs in ``make test`` / ``make lint`` (pyproject.toml, [tool.mypy]).
"""

from __future__ import annotations

import importlib
import inspect
import re
from collections.abc import Callable, Iterator
from typing import Any

import pytest

CORE = (
    "mesh",
    "validation",
    "io",
    "io.meshes",
    "io.correspondence",
    "curvature",
    "tensor",
    "operators",
    "linalg",
    "lanczos",
    "factorization",
    "spectrum",
    "diffusion",
    "descriptors",
    "atomic",
    "memory",
    "interrupt",
    "threads",
    "colors",
    "console",
    "output_format",
    "regions.inputs",
)
ALLOWED = re.compile(r"(?:dict|Mapping)\[str, Any\]|IO\[Any\]")
ANY = re.compile(r"\bAny\b")


def _functions(obj: object) -> Iterator[tuple[str, Callable[..., object]]]:
    """The public callables of a public name: itself, and for a class its public methods."""
    if inspect.isclass(obj):
        yield obj.__name__, obj
        for name, member in vars(obj).items():
            if name.startswith("_") and name != "__init__":
                continue
            if isinstance(member, staticmethod | classmethod):
                member = member.__func__
            if isinstance(member, property):
                member = member.fget
            if inspect.isfunction(member):
                yield f"{obj.__name__}.{name}", member
    elif callable(obj):
        yield getattr(obj, "__name__", repr(obj)), obj


def any_annotations(function: Callable[..., object]) -> list[str]:
    """The parameters (and ``return``) of ``function`` annotated with a disallowed ``Any``."""
    try:
        signature = inspect.signature(function)
    except (TypeError, ValueError):  # builtins without a signature
        return []
    found = []
    for parameter in signature.parameters.values():
        if parameter.kind in (parameter.VAR_POSITIONAL, parameter.VAR_KEYWORD):
            continue
        if ANY.search(ALLOWED.sub("", str(parameter.annotation))):
            found.append(f"{parameter.name}: {parameter.annotation}")
    if ANY.search(ALLOWED.sub("", str(signature.return_annotation))):
        found.append(f"return {signature.return_annotation}")
    return found


def test_the_rule_finds_any_and_allows_forwarding_and_records():
    def loose(x: Any, y: list[Any], *args: Any, z: dict[str, Any], **options: Any) -> Any:
        return x

    def tight(x: int, *args: Any, **options: Any) -> dict[str, Any]:
        return {}

    assert any_annotations(loose) == ["x: Any", "y: list[Any]", "return Any"]
    assert any_annotations(tight) == []


@pytest.mark.parametrize("module", ["", *CORE])
def test_public_signatures_name_concrete_types(module: str) -> None:
    imported = importlib.import_module(f"albo.{module}" if module else "albo")
    offenders = [
        f"{imported.__name__}.{label}({', '.join(found)})"
        for public in imported.__all__
        for label, function in _functions(getattr(imported, public))
        if (found := any_annotations(function))
    ]
    assert not offenders, offenders


def test_the_input_aliases_are_concrete_unions():
    from albo.mesh import MeshLike
    from albo.operators import OperatorLike

    for alias in (MeshLike, OperatorLike):
        assert alias is not Any and not ANY.search(str(alias))
    assert "Mesh" in MeshLike and "trimesh.Trimesh" in MeshLike
    assert "Operator" in OperatorLike and "HasMatrices" in OperatorLike
