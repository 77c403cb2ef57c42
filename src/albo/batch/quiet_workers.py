"""A Dask worker plugin that leaves Ctrl-C to the client of a local cluster.

Ctrl-C in a terminal sends SIGINT to every process of the foreground group, so the
worker processes of a local cluster receive it too, and each prints distributed's
log lines and a ``KeyboardInterrupt`` traceback while the client, which handles the
interrupt (records the finished tasks, closes the cluster), prints its one line.
Imported only when a batch runs on Dask (the ``batch`` extra).
"""

from __future__ import annotations

import signal
import threading
from typing import Any

from distributed import WorkerPlugin

__all__ = ["IgnoreSigint"]


class IgnoreSigint(WorkerPlugin):
    """Make each worker process ignore SIGINT (the client closes the cluster)."""

    name = "albo-ignore-sigint"

    def setup(self, worker: Any) -> None:
        """Ignore SIGINT in the worker's process (only its main thread may set handlers)."""
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
