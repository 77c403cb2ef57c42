"""Two independent steps of one build at once, on two cores.

NumPy releases the GIL inside its array loops, sorts and gathers, so two large
vectorized steps with no data in common overlap on a second core. The steps fill
caches (see :func:`albo.mesh.cached`), so the results are the same,
bit for bit, whether or not they ran concurrently.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from typing import Any, TypeVar

__all__ = [
    "run_both",
    "usable_cpus",
]

B = TypeVar("B")
F = TypeVar("F")


def usable_cpus() -> int:
    """CPUs this process may use: its affinity mask, capped by ``OMP_NUM_THREADS`` if set.

    ``OMP_NUM_THREADS=1`` (what Dask workers and many cluster schedulers set for
    one-thread-per-task jobs) keeps every albo build on the calling thread.
    """
    if hasattr(os, "sched_getaffinity"):
        count = len(os.sched_getaffinity(0))
    else:
        count = os.cpu_count() or 1
    requested = os.environ.get("OMP_NUM_THREADS", "").strip()
    if requested.isdigit() and int(requested) > 0:
        count = min(count, int(requested))
    return count


def run_both(background: Callable[[], B], foreground: Callable[[], F]) -> tuple[B, F]:
    """Call ``background()`` on a helper thread and ``foreground()`` here; wait for both.

    Parameters
    ----------
    background, foreground : callable
        Steps with no data in common; neither may compute what the other computes.

    Returns
    -------
    tuple
        ``(background(), foreground())``.

    Notes
    -----
    With a single usable CPU (:func:`usable_cpus`) both run here, one after the
    other. An exception from either step is raised here once both have ended (the
    foreground's first).
    """
    outcome: dict[str, Any] = {}

    def guarded() -> None:
        try:
            outcome["value"] = background()
        except BaseException as exc:  # re-raised in the calling thread
            outcome["error"] = exc

    if usable_cpus() < 2:
        guarded()
        result = foreground()
    else:
        thread = threading.Thread(target=guarded, name="albo-background", daemon=True)
        thread.start()
        try:
            result = foreground()
        finally:
            thread.join()
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"], result
