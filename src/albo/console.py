"""What the ``albo`` command prints on stderr: warnings, notes and progress bars.

Rules (every subcommand):

- A warning is one line, ``albo: warning: MESSAGE``, never the Python source path
  and code line that :func:`warnings.showwarning` prints (:func:`clean_warnings`).
- ``--quiet`` silences warnings, notes and progress bars; errors still print.
- Progress bars are drawn only when stderr is a terminal (:func:`progress`); a
  warning or note printed while a bar is drawn goes above the bar, on its own line.
- A closed stdout (``albo info MESH | head -3``) ends the command quietly
  (:func:`quiet_broken_pipe`), with the exit status of a process killed by SIGPIPE.
"""

from __future__ import annotations

import contextlib
import os
import sys
import warnings
from collections.abc import Iterable, Iterator
from typing import TYPE_CHECKING, Any, TextIO

if TYPE_CHECKING:
    from tqdm import tqdm

__all__ = [
    "BROKEN_PIPE_EXIT",
    "Console",
    "clean_warnings",
    "format_warning",
    "progress",
    "quiet_broken_pipe",
]

#: Exit status after stdout's reader went away: 128 + SIGPIPE, as a shell reports it.
BROKEN_PIPE_EXIT = 141


def format_warning(message: Warning | str) -> str:
    """The one line printed for a warning: ``albo: warning: MESSAGE``.

    Parameters
    ----------
    message : Warning or str
        The warning; only its text is used (multi-line text is joined with "; ").

    Returns
    -------
    str
        The line, without a trailing newline.
    """
    text = "; ".join(part.strip() for part in str(message).splitlines() if part.strip())
    return f"albo: warning: {text}"


class Console:
    """stderr for one command run.

    Parameters
    ----------
    quiet : bool, default False
        Silence warnings, notes and progress bars.
    stream : text stream, optional
        Where to print; default ``sys.stderr`` at the time of each print.
    """

    def __init__(self, *, quiet: bool = False, stream: TextIO | None = None) -> None:
        self.quiet = quiet
        self._stream = stream
        self._noted: set[str] = set()

    @property
    def stream(self) -> TextIO:
        """The text stream lines go to."""
        return self._stream if self._stream is not None else sys.stderr

    def is_terminal(self) -> bool:
        """Whether the stream is an interactive terminal."""
        isatty = getattr(self.stream, "isatty", None)
        return bool(isatty and isatty())

    def _line(self, text: str) -> None:
        """Print one line; above the progress bars when some are drawn."""
        tqdm = getattr(sys.modules.get("tqdm"), "tqdm", None)  # no bar without tqdm loaded
        if tqdm is not None and getattr(tqdm, "_instances", None):
            tqdm.write(text, file=self.stream)
            self.stream.flush()
        else:
            print(text, file=self.stream, flush=True)

    def warning(self, message: Warning | str) -> None:
        """Print ``albo: warning: MESSAGE`` unless quiet."""
        if not self.quiet:
            self._line(format_warning(message))

    def note(self, message: str) -> None:
        """Print ``albo: MESSAGE`` (which backend runs, what was skipped) unless quiet."""
        if not self.quiet:
            self._line(f"albo: {message}")

    def note_once(self, message: str) -> None:
        """:meth:`note`, but each distinct message only the first time."""
        if message not in self._noted:
            self._noted.add(message)
            self.note(message)

    def error(self, command: str, message: str) -> None:
        """Print ``albo COMMAND: MESSAGE`` (always, also when quiet)."""
        print(f"albo {command}: {message}", file=self.stream, flush=True)


@contextlib.contextmanager
def clean_warnings(console: Console) -> Iterator[None]:
    """While the block runs, every warning is printed once by ``console.warning``.

    Parameters
    ----------
    console : Console
        Prints each warning as one line (or drops it when quiet).

    Notes
    -----
    Replaces :func:`warnings.showwarning` (which prints the file, line number and
    source line) and lets each distinct warning through once per location, as
    Python's "default" filter does.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("default")

        def show(message: Warning | str, *_args: Any, **_kwargs: Any) -> None:
            console.warning(message)

        warnings.showwarning = show
        yield


def progress(iterable: Iterable[object] | None = None, *, console: Console, **options: Any) -> tqdm:
    """A tqdm progress bar on the console's stream, drawn only on a terminal.

    Parameters
    ----------
    iterable : iterable, optional
        What to iterate over (or ``None`` and ``total=`` with manual ``update``).
    console : Console
        No bar when it is quiet or its stream is not a terminal.
    **options
        Passed to ``tqdm`` (``total``, ``desc``, ``unit``, ``leave``, ...).

    Returns
    -------
    tqdm
        A disabled bar (iterates, updates and closes silently) off a terminal.
    """
    from tqdm.auto import tqdm

    disable = console.quiet or not console.is_terminal()
    return tqdm(iterable, file=console.stream, disable=disable, **options)


@contextlib.contextmanager
def quiet_broken_pipe() -> Iterator[None]:
    """Turn a ``BrokenPipeError`` on stdout into a quiet ``SystemExit(141)``.

    After the reader of stdout has gone, Python would report the error once more
    when it flushes stdout at exit; stdout is pointed at ``os.devnull`` so that
    the process ends without a word.
    """
    try:
        yield
        sys.stdout.flush()
    except BrokenPipeError:
        with contextlib.suppress(OSError, ValueError):
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        raise SystemExit(BROKEN_PIPE_EXIT) from None
