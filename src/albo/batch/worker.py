"""One task, run in the calling process (on a Dask worker or serially): its record and arrays."""

from __future__ import annotations

import os
import traceback
import warnings
from time import perf_counter
from typing import Any

import numpy as np

from albo import __version__
from albo.batch.model import Task
from albo.batch.probes import peak_rss_bytes, reset_peak_rss
from albo.batch.steps import keep, keyword_args, result_params, step_kind

__all__ = ["UnconvergedSpectrum", "execute", "lost_task_record"]

_TRACEBACK_FRAMES = 8  # innermost frames kept in a failed task's record


class UnconvergedSpectrum(Exception):
    """Some eigenpair is above its residual limit, so ``albo spectrum`` would refuse it.

    The task's status is then ``"unconverged"`` and no later step runs.
    """


def _check_converged(spectrum: Any) -> None:
    """Raise :class:`UnconvergedSpectrum` when some eigenpair failed its residual check."""
    failed = int(getattr(spectrum, "params", {}).get("n_unconverged", 0))
    if failed:
        raise UnconvergedSpectrum(
            f"{failed} of {spectrum.k} eigenpairs did not converge (worst relative residual "
            f"{float(spectrum.residuals.max()):.2e}, tol {spectrum.params['tol']:.0e}); "
            "the task's results are not stored"
        )


def execute(task: Task) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Run one task in this process and report, never raising for a failure of the task.

    Parameters
    ----------
    task : Task

    Returns
    -------
    record : dict
        The JSON record (see the module docstring); ``status`` is ``"error"`` with
        ``error``, ``failed_step`` and ``traceback`` when a step raised, and
        ``"unconverged"`` (with ``error`` and ``failed_step`` ``"spectrum"``) when some
        eigenpair failed its residual check, as ``albo spectrum`` would refuse it.
    arrays : dict of str to ndarray
        The results to store (empty on error).

    """
    timings: dict[str, float] = {}
    arrays: dict[str, np.ndarray] = {}
    state: dict[str, Any] = {"path": task.path}
    current = "load"
    error, failure_trace, status = "", "", "ok"
    peak_scope = "task" if reset_peak_rss() else "process"
    started = perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            kinds = task.kinds or tuple(step_kind(step.name) for step in task.steps)
            for step, kind in zip(task.steps, kinds, strict=True):
                current = step.name
                step_started = perf_counter()
                function = kind.resolve(step.params)
                result = function(state[kind.needs], **keyword_args(step, state, kind))
                keep(step, kind, result, state, arrays)
                timings[step.name] = perf_counter() - step_started
                if step.name == "spectrum":
                    _check_converged(result)
        except UnconvergedSpectrum as exc:
            error, status, arrays = f"unconverged: {exc}", "unconverged", {}
        except Exception as exc:  # every failure of a task is recorded, none stops the batch
            error, status = f"{type(exc).__name__}: {exc}", "error"
            failure_trace = "".join(traceback.format_exception(exc, limit=-_TRACEBACK_FRAMES))
            arrays = {}
    mesh = state.get("mesh")
    record = {
        "key": task.key,
        "albo_version": __version__,
        "input": {
            "path": task.path,
            "shape": task.shape,
            "sha256": task.input_sha256,
            "n_vertices": None if mesh is None else int(mesh.vertices.shape[0]),
            "n_faces": None if mesh is None else int(mesh.faces.shape[0]),
        },
        "params": task.params,
        "label": task.label,
        "status": status,
        "error": error,
        "failed_step": current if error else None,
        "traceback": failure_trace,
        "timings": timings,
        "seconds": perf_counter() - started,
        "peak_rss_bytes": peak_rss_bytes(),
        "peak_rss_scope": peak_scope,
        "warnings": sorted({f"{w.category.__name__}: {w.message}" for w in caught}),
        "arrays": {name: list(array.shape) for name, array in arrays.items()},
        "result_params": result_params(task.steps, state),
        "pid": os.getpid(),
    }
    return record, arrays


def lost_task_record(task: Task, exc: BaseException) -> dict[str, Any]:
    """Record for a task whose execution did not report back (its worker died, ...)."""
    cause = f"{type(exc).__name__}: {exc}"
    if type(exc).__name__ == "KilledWorker":
        cause = f"KilledWorker: the worker process died while running this task ({exc})"
    return {
        "key": task.key,
        "albo_version": __version__,
        "input": {"path": task.path, "shape": task.shape, "sha256": task.input_sha256},
        "params": task.params,
        "label": task.label,
        "status": "error",
        "error": cause,
        "failed_step": None,
        "traceback": "",
        "timings": {},
        "seconds": 0.0,
    }
