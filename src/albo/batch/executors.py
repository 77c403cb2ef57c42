"""Running many tasks: serially in this process, or on a local or remote Dask cluster."""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Generator, Iterable, Iterator, Sequence
from typing import Any

import numpy as np

from albo.batch.model import Task
from albo.batch.worker import execute, lost_task_record

__all__ = [
    "Results",
    "dask_results",
    "interruptible",
    "progress_bar",
    "require_distributed",
    "serial_results",
    "start_order",
]

Results = Generator[tuple[Task, dict[str, Any], dict[str, np.ndarray]], None, None]


def serial_results(tasks: list[Task], scheduler: str | None, workers: int | None) -> Results:
    """Run tasks one after the other in this process, each with one BLAS/OpenMP thread.

    One thread per task is what Dask workers get (their nanny sets OMP_NUM_THREADS=1 and
    the like), so results agree across backends, and a multi-threaded BLAS does not
    oversubscribe cores that other work is using.
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        for task in tasks:
            yield (task, *execute(task))


def require_distributed() -> None:
    """Import Dask's ``distributed`` now, or raise an ImportError naming the install line.

    Called before a batch plans or runs anything, so a missing package costs no work.
    """
    try:
        import distributed  # noqa: F401
    except ImportError as exc:
        raise ImportError(
            f"albo batch runs on Dask, and {exc.name or 'distributed'} is not installed: "
            "pip install 'dask[distributed]>=2024.1' (or run in this process with --workers 0)"
        ) from exc


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int | None) -> Iterator[Any]:
    """A client of the scheduler at ``scheduler``, or of a new local cluster of ``workers``."""
    import dask
    from distributed import Client, LocalCluster

    from albo.batch.quiet_workers import IgnoreSigint

    if scheduler is not None:
        with Client(scheduler, timeout="30s") as client:
            yield client
        return
    # a task may kill at most two workers before it is reported as KilledWorker
    with (
        dask.config.set(
            {
                "distributed.scheduler.allowed-failures": 1,
                # glibc's own malloc trimming: Dask's 64 KiB threshold returns every freed
                # array to the system, so the next one page-faults in again (docs/design.md, batch/)
                "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
            }
        ),
        # the workers' log lines below ERROR (an interrupt's cancelled tasks) are not shown
        LocalCluster(
            n_workers=workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            # no dashboard; the scheduler's metrics endpoint on any free local port
            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        # Ctrl-C reaches the workers too (one process group); only the client handles it
        client.register_plugin(IgnoreSigint())
        yield client


def start_order(tasks: Sequence[Task]) -> list[Task]:
    """The tasks, heaviest first (:attr:`Task.expected_work`; ties keep their order)."""
    return sorted(tasks, key=lambda task: task.expected_work, reverse=True)


def dask_results(tasks: list[Task], scheduler: str | None, workers: int | None) -> Results:
    """Run tasks on Dask, never more at once than there are worker threads.

    Keeping each worker at one task means that when a worker dies, the only task the
    scheduler holds responsible is the one that was running on it. The heaviest tasks
    (:attr:`Task.expected_work`) go first, so that the last tasks to finish are short ones.
    """
    from distributed import as_completed

    queue = iter(start_order(tasks))
    with dask_client(scheduler, workers) as client:
        running: dict[Any, Task] = {}
        completions = as_completed()

        def submit_while_idle_threads() -> None:
            capacity = max(1, sum(client.nthreads().values()))
            while len(running) < capacity and (task := next(queue, None)) is not None:
                future = client.submit(execute, task, key=f"albo-batch-{task.key}", pure=False)
                running[future] = task
                completions.add(future)

        submit_while_idle_threads()
        for future in interruptible(completions):
            task = running.pop(future)
            # result(), not status: a finished result held by a worker that then dies is
            # recomputed, and result() waits for it; execute() itself never raises, so an
            # exception here means the task could not be run (KilledWorker, cancelled, ...)
            try:
                record, arrays = future.result()
            except Exception as exc:
                record, arrays = lost_task_record(task, exc), {}
            future.release()
            submit_while_idle_threads()
            yield task, record, arrays


def interruptible(iterable: Iterable[Any]) -> Iterator[Any]:
    """Iterate ``iterable``; a Ctrl-C inside a lock wait stays a KeyboardInterrupt.

    distributed's ``as_completed`` waits on a ``threading.Condition``; a SIGINT that lands
    inside that wait can leave the condition's lock released, and leaving its ``with``
    block then raises ``RuntimeError("cannot release un-acquired lock")`` with the
    KeyboardInterrupt as its context, which ``albo batch`` would report as a crash.
    """
    iterator = iter(iterable)
    while True:
        try:
            item = next(iterator)
        except StopIteration:
            return
        except RuntimeError as exc:
            if isinstance(exc.__context__, KeyboardInterrupt):
                raise KeyboardInterrupt from None
            raise
        yield item


def progress_bar(total: int, enabled: bool) -> Any:
    """A tqdm progress bar on standard error (shown after half a second), or a silent one."""
    from tqdm.auto import tqdm

    return tqdm(total=total, desc="albo batch", unit="task", disable=not enabled, delay=0.5)
