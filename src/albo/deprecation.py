"""Deprecation helpers: old call forms keep working for one release, with a warning.

The policy (``docs/design.md``, Conventions): anything public that is renamed or made
keyword-only keeps its old form for one release, with a ``DeprecationWarning`` naming
the new form, and a test of both.
"""

from __future__ import annotations

import functools
import inspect
import warnings
from collections.abc import Callable
from typing import Any, TypeVar

__all__ = ["keyword_only_after", "renamed_keywords", "warn_renamed"]

F = TypeVar("F", bound=Callable[..., Any])


def keyword_only_after(count: int) -> Callable[[F], F]:
    """Let a function whose options became keyword-only still take them by position.

    Parameters
    ----------
    count : int
        Number of leading positional parameters the function keeps.

    Returns
    -------
    decorator
        Wraps the function so that positional arguments beyond the first ``count`` are
        passed as its keyword-only parameters, in signature order, with a
        ``DeprecationWarning``; the signature seen by ``inspect`` is the new one.
    """

    def decorate(function: F) -> F:
        keyword_only = [
            parameter.name
            for parameter in inspect.signature(function).parameters.values()
            if parameter.kind is inspect.Parameter.KEYWORD_ONLY
        ]

        @functools.wraps(function)
        def call(*args: Any, **kwargs: Any) -> Any:
            if len(args) > count:
                extra = args[count:]
                if len(extra) > len(keyword_only):
                    raise TypeError(
                        f"{function.__name__}() takes at most {count + len(keyword_only)} "
                        f"arguments by position, got {len(args)}"
                    )
                names = keyword_only[: len(extra)]
                for name in names:
                    if name in kwargs:
                        raise TypeError(f"{function.__name__}() got {name!r} twice")
                warnings.warn(
                    f"passing {', '.join(names)} to {function.__name__}() by position is "
                    "deprecated; pass them by keyword",
                    DeprecationWarning,
                    stacklevel=2,
                )
                kwargs.update(zip(names, extra, strict=True))
                args = args[:count]
            return function(*args, **kwargs)

        return call  # type: ignore[return-value]

    return decorate


def warn_renamed(old: str, new: str, *, stacklevel: int = 3) -> None:
    """Emit the DeprecationWarning for a use of the old name ``old`` of ``new``."""
    warnings.warn(
        f"{old} is deprecated and will be removed in the next release; use {new}",
        DeprecationWarning,
        stacklevel=stacklevel,
    )


def renamed_keywords(**renames: str) -> Callable[[F], F]:
    """Accept the old names of renamed keyword arguments, with a DeprecationWarning.

    Parameters
    ----------
    **renames
        ``old="new"`` for every renamed keyword. The decorated function's signature (as
        :func:`inspect.signature` reports it) shows only the new names.

    Returns
    -------
    callable
        The decorator.

    Raises
    ------
    TypeError
        At call time, if both the old and the new name are given.
    """

    def decorate(function: F) -> F:
        @functools.wraps(function)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            for old, new in renames.items():
                if old in kwargs:
                    if new in kwargs:
                        raise TypeError(
                            f"{function.__name__}() got both {old}= (deprecated) and {new}="
                        )
                    warn_renamed(f"{function.__name__}({old}=...)", f"{new}=")
                    kwargs[new] = kwargs.pop(old)
            return function(*args, **kwargs)

        return wrapper  # type: ignore[return-value]

    return decorate
