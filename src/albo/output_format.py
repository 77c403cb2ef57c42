"""One rule for every output file: its extension picks the format.

A command declares the formats it can write (extension → description);
:func:`check_output` is called on every output path before any computation,
so a name the command cannot honour (``spectrum -o s.txt``) or a folder that
does not exist is refused in milliseconds, with the choices in the message.
The writer then writes exactly the format the extension names, at exactly the
path given, and the command prints that path.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

__all__ = ["OutputFormatError", "check_output", "describe_formats"]


class OutputFormatError(ValueError):
    """An output path the command cannot write (extension or folder)."""


def describe_formats(formats: Mapping[str, str]) -> str:
    """The choices as text: ``".npz (NumPy archive) or .csv (text table)"``.

    Parameters
    ----------
    formats : mapping of str to str
        Extension with its leading dot (lower case) → what it holds.

    Returns
    -------
    str
    """
    items = [f"{suffix} ({description})" for suffix, description in formats.items()]
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " or " + items[-1]


def check_output(path: str | os.PathLike[str], formats: Mapping[str, str], *, what: str) -> str:
    """The format ``path`` asks for, or a refusal before any work is done.

    Parameters
    ----------
    path : str or path-like
        The output path given on the command line.
    formats : mapping of str to str
        Extension with its leading dot (lower case) → what it holds; the only ones accepted.
    what : str
        What the file is, for the message (``"albo spectrum output"``).

    Returns
    -------
    str
        The lower-case extension of ``path``, one of ``formats``.

    Raises
    ------
    OutputFormatError
        If the extension is not one of ``formats``, ``path`` is a folder, or its
        folder does not exist or is not writable.
    """
    target = Path(path)
    suffix = target.suffix.lower()
    if suffix not in formats:
        found = f"'{suffix}'" if suffix else "no extension"
        raise OutputFormatError(
            f"{what} {str(target)!r} has {found}: the extension picks the format, "
            f"choose {describe_formats(formats)}"
        )
    if target.is_dir():
        raise OutputFormatError(f"{what} {str(target)!r} is a folder; give a file name")
    folder = target.parent
    if not folder.is_dir():
        raise OutputFormatError(
            f"{what} {str(target)!r}: the folder {str(folder)!r} does not exist; create it first"
        )
    if not os.access(folder, os.W_OK):
        raise OutputFormatError(
            f"{what} {str(target)!r}: the folder {str(folder)!r} is not writable"
        )
    return suffix
