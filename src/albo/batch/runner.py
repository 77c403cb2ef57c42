"""Planning and running a batch: inputs, tasks with their content keys, and the run loop."""

from __future__ import annotations

import contextlib
import glob
import hashlib
import numbers
import os
from collections.abc import Iterable, Sequence
from dataclasses import replace
from pathlib import Path
from time import perf_counter
from typing import cast

from albo import __version__
from albo.batch.executors import (
    dask_results,
    progress_bar,
    require_distributed,
    serial_results,
)
from albo.batch.model import SUMMARY_FILE, Step, Summary, Task, TaskRecord, canonical_json
from albo.batch.steps import normalize_pipeline, step_kind
from albo.batch.store import (
    KEY_LENGTH,
    completed_record,
    file_sha256,
    remove_incomplete_files,
    write_result,
    write_summary_csv,
)
from albo.io import READ_FORMATS

__all__ = ["expand_inputs", "plan", "run", "run_tasks"]


def expand_inputs(inputs: str | os.PathLike | Iterable[str | os.PathLike]) -> list[Path]:
    """Expand files, directories and glob patterns into a list of mesh files.

    Parameters
    ----------
    inputs : path, pattern, or iterable of them
        A file is taken as is; a directory contributes every mesh file below it
        (suffixes :data:`albo.io.READ_FORMATS`); anything else is a glob pattern
        (``**`` matches any depth).

    Returns
    -------
    list of Path
        Without duplicates, in the order given (patterns and directories sorted).

    Raises
    ------
    FileNotFoundError
        If a named file does not exist, a folder holds no mesh file or a pattern
        matches no file.

    """
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    found: dict[Path, None] = {}
    for item in inputs:
        path = Path(item)
        if path.is_file():
            matches = [path]
        elif path.is_dir():
            matches = sorted(p for p in path.rglob("*") if p.suffix.lower() in READ_FORMATS)
            if not matches:
                raise FileNotFoundError(
                    f"no mesh file ({', '.join(READ_FORMATS)}) in the folder {str(item)!r}"
                )
        else:
            matches = sorted(Path(p) for p in glob.glob(str(item), recursive=True))
            # A dangling symlink is kept: it becomes a failed task, never a silent gap.
            matches = [p for p in matches if p.is_file() or p.is_symlink()]
            if not matches:
                raise FileNotFoundError(f"no input file matches {str(item)!r}")
        found.update(dict.fromkeys(matches))
    return list(found)


def plan(
    inputs: str | os.PathLike | Iterable[str | os.PathLike],
    steps: Sequence[Step] | Sequence[Sequence[Step]],
) -> list[Task]:
    """List the tasks of a batch without running anything.

    Parameters
    ----------
    inputs : path, pattern, or iterable of them
        See :func:`expand_inputs`.
    steps : sequence of Step, or sequence of such sequences
        One parameter set, or several (each gives one task per shape).

    Returns
    -------
    list of Task
        Shapes in input order, parameter sets in the order given for each shape.

    Raises
    ------
    ValueError
        If a step is unknown, misses its prerequisite step, repeats, or has a parameter
        its function does not take (raised before any work starts).

    """
    pipelines = [normalize_pipeline(p) for p in _as_pipelines(steps)]
    tasks = []
    for path in expand_inputs(inputs):
        try:
            digest, unreadable = file_sha256(path), ""
        except OSError as exc:  # recorded as a failed task by run, never raised
            digest, unreadable = "", f"{type(exc).__name__}: {exc}"
            if path.is_symlink() and not path.exists():
                unreadable = (
                    f"broken symbolic link: {path} points to {os.readlink(path)}, "
                    "which does not exist"
                )
        for normalized in pipelines:
            kinds = tuple(step_kind(step.name) for step in normalized)
            params = [step.to_json() for step in normalized]
            source = {"input_sha256": digest} if digest else {"unreadable_path": str(path)}
            # the suffix picks the parser: the same bytes as .off and .obj are two inputs
            source["format"] = path.suffix.lower()
            key_source: dict[str, object] = {"albo": __version__, **source, "steps": params}
            revisions = {kind.name: kind.revision for kind in kinds if kind.revision}
            if revisions:  # absent while 0, so that the keys of unrevised steps stay
                key_source["revisions"] = revisions
            key = hashlib.sha256(canonical_json(key_source).encode()).hexdigest()[:KEY_LENGTH]
            tasks.append(
                Task(
                    str(path.resolve()),
                    _display(path),
                    digest,
                    normalized,
                    key,
                    kinds,
                    unreadable=unreadable,
                )
            )
    return tasks


def run(
    inputs: str | os.PathLike | Iterable[str | os.PathLike],
    steps: Sequence[Step] | Sequence[Sequence[Step]],
    out: str | os.PathLike,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    force: bool = False,
    progress: bool = True,
) -> Summary:
    """Run every (shape, parameter set) task, skipping those already done.

    Parameters
    ----------
    inputs : path, pattern, or iterable of them
        Mesh files, directories or glob patterns (see :func:`expand_inputs`).
    steps : sequence of Step, or sequence of such sequences
        One parameter set, or several; see :class:`Step` and :func:`pipeline`.
    out : path
        Output directory (created): ``<key>.npz``, ``<key>.json``, ``summary.csv``.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://HOST:PORT``), or ``"serial"`` to
        run in this process without Dask. Default: a new local cluster.
    workers : int, optional
        Worker processes of the local cluster (one thread each); default the number of
        CPUs; 0 runs serially. Ignored with a scheduler address.
    force : bool
        Recompute tasks whose results exist.
    progress : bool
        Show a progress bar on standard error.

    Returns
    -------
    Summary
        Every task's status and time; also written to ``<out>/summary.csv``.

    Raises
    ------
    ValueError, FileNotFoundError, NotADirectoryError
        For invalid steps, inputs or output folder, before any task runs.
    ImportError
        When Dask's ``distributed`` is missing and the run is not serial. Failures of single tasks
        never raise: they are recorded.

    """
    return run_tasks(
        plan(inputs, steps),
        out,
        scheduler=scheduler,
        workers=workers,
        force=force,
        progress=progress,
    )


def run_tasks(
    tasks: Sequence[Task],
    out: str | os.PathLike,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    force: bool = False,
    progress: bool = True,
) -> Summary:
    """Run planned tasks, skipping those already done: :func:`run` for tasks from several plans.

    Parameters
    ----------
    tasks : sequence of Task
        From :func:`plan` (e.g. one call per input file with its own parameter set).
    out, scheduler, workers, force, progress
        As in :func:`run`.

    Returns
    -------
    Summary
        Every task's status and time, in the order given; also written to
        ``<out>/summary.csv``.
    """
    integral = isinstance(workers, numbers.Integral) and not isinstance(workers, bool)
    if workers is not None and not (integral and workers >= 0):
        raise ValueError(f"workers must be a non-negative integer, got {workers!r}")
    started = perf_counter()
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"the output folder {str(out)!r} is a file; give a folder")
    serial = scheduler == "serial" or workers == 0
    if not serial:
        require_distributed()
    tasks = list(tasks)
    out.mkdir(parents=True, exist_ok=True)
    remove_incomplete_files(out)
    records: dict[str, TaskRecord] = {}
    to_run: dict[str, Task] = {}
    for task in tasks:
        done = None if force or task.unreadable else completed_record(out, task.key)
        if task.unreadable:
            records[task.key] = TaskRecord(task, "error", False, 0.0, task.unreadable)
        elif done is not None:
            records[task.key] = TaskRecord(task, "ok", True, float(done["seconds"]))
        else:
            to_run.setdefault(task.key, task)
    executions = serial_results if serial or not to_run else dask_results
    failed = 0
    try:
        with (
            progress_bar(len(to_run), progress) as bar,
            contextlib.closing(executions(list(to_run.values()), scheduler, workers)) as results,
        ):
            for task, record, arrays in results:
                write_result(out, record, arrays)
                records[task.key] = TaskRecord(
                    task, record["status"], False, record["seconds"], record["error"]
                )
                failed += record["status"] != "ok"
                bar.update()
                bar.set_postfix(failed=failed)
    finally:
        ordered = [
            records.get(task.key) or TaskRecord(task, "interrupted", False, 0.0) for task in tasks
        ]
        # tasks sharing a key (identical files) share one result, each naming its own file
        ordered = [_for_task(record, task) for record, task in zip(ordered, tasks, strict=True)]
        summary = Summary(ordered, len(to_run), out, perf_counter() - started)
        write_summary_csv(out / SUMMARY_FILE, summary.records)
    return summary


def _for_task(record: TaskRecord, task: Task) -> TaskRecord:
    """A record shared by identical files, as the record of ``task`` (its error names it)."""
    error = record.error
    if record.task.path != task.path:
        error = error.replace(Path(record.task.path).name, Path(task.path).name)
    return replace(record, task=task, error=error)


def _display(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def _as_pipelines(steps: Sequence[Step] | Sequence[Sequence[Step]]) -> list[Sequence[Step]]:
    if isinstance(steps, Step):
        return [[steps]]
    given = list(steps)
    if not given:
        raise ValueError("no steps given")
    if isinstance(given[0], Step):
        return [cast(list[Step], given)]
    return cast(list[Sequence[Step]], given)
