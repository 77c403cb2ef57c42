"""Atomic output files: the final path holds the previous file or the complete new one.

Every file albo writes goes through :func:`atomic_path` (for writers that take a
path: ``numpy.savez``, trimesh's export) or :func:`atomic_open` (for writers that
take a file object). Both write a temporary file in the destination's folder (so
the rename stays on one file system), flush it to disk (``fsync``), then rename
it onto the final path with ``os.replace``, which is atomic on POSIX and Windows.
If anything goes wrong first, an exception, a full disk (``OSError`` ENOSPC) or
Ctrl-C (``KeyboardInterrupt``), the temporary file is removed, the previous file
at the final path (if any) is left untouched and the exception propagates.

A final path that is a symbolic link is written *through* the link: the
temporary file goes beside the link's target and replaces the target, so the link
stays a link (a dangling link gets its target created).

The temporary name is hidden (leading dot) and ends with the final name's
suffix, so writers that pick the format or append an extension by suffix
(``numpy.savez`` adds ``.npz`` otherwise) write the intended format.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from albo.interrupt import sigint_raises

__all__ = ["atomic_open", "atomic_path", "temporary_name"]


def temporary_name(path: str | os.PathLike[str]) -> Path:
    """A fresh hidden name beside ``path`` with the same suffix.

    Parameters
    ----------
    path : str or path-like
        The final path, e.g. ``out/spec.npz``.

    Returns
    -------
    Path
        E.g. ``out/.spec.npz.tmp-3f9a1c2b.npz``; the random part makes two
        concurrent writers of one path use different temporary files.
    """
    final = Path(path)
    return final.with_name(f".{final.name}.tmp-{secrets.token_hex(4)}{final.suffix}")


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_folder(folder: Path) -> None:
    # The rename is durable once the folder entry is on disk (POSIX only).
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _discard(path: Path) -> None:
    with contextlib.suppress(FileNotFoundError):
        path.unlink()


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path to write; on success it replaces ``path`` atomically.

    Parameters
    ----------
    path : str or path-like
        The final path. Its folder must exist. A symbolic link is followed: its
        target is replaced and the link is kept.

    Yields
    ------
    Path
        The temporary file to write (in the same folder, same suffix). The block
        must leave a complete file there.

    Raises
    ------
    FileNotFoundError
        If the block wrote nothing at the temporary path.
    OSError, KeyboardInterrupt, Exception
        Whatever the block or the final flush raised; the temporary file is removed
        and ``path`` keeps its previous content.

    Examples
    --------
    >>> with atomic_path("spec.npz") as tmp:  # doctest: +SKIP
    ...     np.savez(tmp, values=values)
    """
    final = Path(path)
    if final.is_symlink():  # write through the link; never replace the link by a file
        final = Path(os.path.realpath(final))
    temporary = temporary_name(final)
    # Ctrl-C must raise here (not kill the process) so the cleanup below runs.
    with sigint_raises():
        try:
            yield temporary
            if not temporary.exists():
                raise FileNotFoundError(f"nothing was written to {temporary}")
            _fsync_file(temporary)
            os.replace(temporary, final)
        except BaseException:
            _discard(temporary)
            raise
    _fsync_folder(final.parent)


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """Open a temporary file for writing; on success it replaces ``path`` atomically.

    Parameters
    ----------
    path : str or path-like
        The final path. Its folder must exist.
    mode : {"w", "wb"}, default "w"
        Text or binary.
    **kwargs
        Passed to :func:`open` (``encoding``, ``newline``).

    Yields
    ------
    file object
        Open on the temporary file; closed (and flushed to disk) before the rename.

    Raises
    ------
    ValueError
        If ``mode`` is not a write mode.
    OSError, KeyboardInterrupt, Exception
        As :func:`atomic_path`.
    """
    if mode not in {"w", "wb"}:
        raise ValueError(f"atomic_open writes a new file: mode must be 'w' or 'wb', got {mode!r}")
    if mode == "w":
        kwargs.setdefault("encoding", "utf-8")
    with atomic_path(path) as temporary, open(temporary, mode, **kwargs) as handle:
        yield handle
