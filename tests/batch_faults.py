"""A fault-injection step for the batch tests, added through ``albo.batch.register_step``.

``Step("crash", {"only": PATTERN})`` ends the process running the task with
``os._exit(CRASH_EXIT_CODE)`` when the input file name matches the ``fnmatch`` pattern; in
serial mode that is the calling process. Tasks carry their step kinds, so Dask workers run
it without importing this module first (they import it to unpickle the function, which
needs this directory on their ``sys.path``, as spawned workers inherit it).
"""

from __future__ import annotations

import fnmatch
import os
from pathlib import Path

from albo.batch import STEP_KINDS, StepKind, register_step

__all__ = ["CRASH", "CRASH_EXIT_CODE", "crash"]

CRASH_EXIT_CODE = 70
"""Exit status of a process ended by the ``crash`` step."""


def crash(path: str, only: str = "*") -> None:
    """End this process at once if the file name of ``path`` matches ``only``."""
    if fnmatch.fnmatch(Path(path).name, only):
        os._exit(CRASH_EXIT_CODE)


CRASH = STEP_KINDS.get("crash") or register_step(StepKind("crash", "path", crash))
