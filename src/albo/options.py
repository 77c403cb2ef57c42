"""Option objects beside flat keywords: one rule for the functions that take both.

A function whose options also come grouped in a frozen dataclass (``Anisotropy``,
``CurvatureSettings``, ``MapWeights``) takes either form (docs/design.md, Conventions):
the object, or the flat keywords, never one option in both. With the object given, every
flat keyword it covers must be left at its default; one that is not raises ``TypeError``
naming it. Without the object, the flat keywords build it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, TypeVar

__all__ = ["resolve_options"]

OptionsT = TypeVar("OptionsT")


def resolve_options(
    kind: type[OptionsT],
    given: OptionsT | None,
    flat: Mapping[str, tuple[str, object]],
    *,
    caller: str,
    keyword: str,
) -> OptionsT:
    """The option object of one call, from ``given`` or from the flat keywords.

    Parameters
    ----------
    kind : dataclass type
        The option object's class; its field defaults are the flat keywords' defaults.
    given : kind or None
        The object passed (``keyword=``), if any.
    flat : mapping
        ``{flat keyword: (field name, value passed)}`` for every field of ``kind``.
    caller, keyword : str
        The function's name and the object's keyword, for the error message.

    Returns
    -------
    kind
        ``given``, or ``kind`` built from the flat values.

    Raises
    ------
    TypeError
        If ``given`` is not a ``kind``, or a flat keyword differs from its default while
        ``given`` is passed.
    """
    if given is None:
        return kind(**{name: value for name, value in flat.values()})
    if not isinstance(given, kind):
        raise TypeError(
            f"{caller}(): {keyword}= takes a {kind.__name__}, got {type(given).__name__}"
        )
    defaults: dict[str, Any] = {
        field.name: field.default
        for field in dataclasses.fields(kind)  # type: ignore[arg-type]
    }
    clashes = [
        keyword_name
        for keyword_name, (name, value) in flat.items()
        if not _same(value, defaults[name])
    ]
    if clashes:
        raise TypeError(
            f"{caller}() got {', '.join(clashes)} and {keyword}=; give each option once, "
            f"as a keyword or in the {kind.__name__}"
        )
    return given


def _same(value: object, default: object) -> bool:
    """Whether a flat keyword was left at its default (callables by identity)."""
    if value is default:
        return True
    if callable(value) or callable(default):
        return False
    return bool(value == default)
