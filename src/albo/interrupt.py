"""Ctrl-C during long C-level computations.

Python handles SIGINT only between bytecodes of the main thread: while the main
thread is inside one long C call (a sparse factorization, a dense LAPACK solve)
Ctrl-C waits for the call to return, which can be minutes. Two remedies:

:func:`call_interruptibly`
    Runs the call in a worker thread while the main thread waits in short joins,
    so ``KeyboardInterrupt`` is raised in the main thread within ``poll`` seconds,
    provided the call releases the GIL (SciPy's SuperLU and LAPACK do; CHOLMOD
    through scikit-sparse or cholespy holds it while factorizing, see
    ``benchmarks/README.md``, "Factorization backends"). The abandoned worker keeps
    running until its call returns; its result is discarded.
:func:`sigint_terminates`
    For a command-line process: while the block runs, SIGINT has its default
    action, so the kernel ends the process at once whatever holds the GIL. Only
    for blocks that leave nothing to clean up; file writes go through
    :mod:`albo.atomic`, which restores Python's handler (:func:`sigint_raises`).
:func:`sigint_deferred`
    For a short block that must not be cut in the middle (writing a result file and
    its record): Ctrl-C during the block raises ``KeyboardInterrupt`` when it ends.
    An interrupt inside a zip writer (``numpy.savez``) can otherwise end in
    zipfile's "Can't close the ZIP file while there is an open writing handle"
    instead of ``KeyboardInterrupt``.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

__all__ = ["call_interruptibly", "sigint_deferred", "sigint_raises", "sigint_terminates"]

T = TypeVar("T")


def call_interruptibly(
    func: Callable[..., T], /, *args: Any, poll: float = 0.1, **kwargs: Any
) -> T:
    """``func(*args, **kwargs)`` in a worker thread, interruptible by Ctrl-C.

    Parameters
    ----------
    func : callable
        The long call.
    *args, **kwargs
        Its arguments.
    poll : float, default 0.1
        Seconds between the main thread's checks for a pending signal.

    Returns
    -------
    object
        What ``func`` returned.

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C while waiting (the worker is abandoned).
    Exception
        Whatever ``func`` raised, re-raised in the calling thread.
    """
    if threading.current_thread() is not threading.main_thread():
        return func(*args, **kwargs)
    outcome: dict[str, Any] = {}

    def work() -> None:
        try:
            outcome["value"] = func(*args, **kwargs)
        except BaseException as exc:  # handed to the caller below
            outcome["error"] = exc

    worker = threading.Thread(target=work, name="albo-solve", daemon=True)
    worker.start()
    while worker.is_alive():
        worker.join(poll)
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]


@contextlib.contextmanager
def _replaced_sigint(expected: Any, replacement: Any) -> Iterator[None]:
    """Install ``replacement`` for SIGINT while the block runs, if ``expected`` is installed.

    Only from the main thread (the only one that may set handlers).
    """
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is not expected
    ):
        yield
        return
    previous = signal.signal(signal.SIGINT, replacement)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def sigint_terminates() -> contextlib.AbstractContextManager[None]:
    """While the block runs, Ctrl-C ends the process immediately (SIGINT's default).

    Only Python's own handler is replaced (a handler someone else installed, e.g.
    a notebook kernel's, is left alone), and only from the main thread.
    """
    return _replaced_sigint(signal.default_int_handler, signal.SIG_DFL)


def sigint_raises() -> contextlib.AbstractContextManager[None]:
    """While the block runs, Ctrl-C raises ``KeyboardInterrupt``.

    Undoes :func:`sigint_terminates` for a block that must clean up (a file write).
    """
    return _replaced_sigint(signal.SIG_DFL, signal.default_int_handler)


@contextlib.contextmanager
def sigint_deferred() -> Iterator[None]:
    """While the block runs, Ctrl-C is held back; it raises ``KeyboardInterrupt`` after it.

    Only when Python's handler or the default action is installed, and only from the
    main thread; elsewhere the block runs unchanged. An exception of the block itself
    wins over a held-back interrupt.
    """
    current = signal.getsignal(signal.SIGINT)
    if threading.current_thread() is not threading.main_thread() or current not in (
        signal.default_int_handler,
        signal.SIG_DFL,
    ):
        yield
        return
    received: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: received.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if received:
        raise KeyboardInterrupt
