"""The batch data model: steps, tasks, their records and the summary of a batch."""

from __future__ import annotations

import importlib
import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "CONTEXT_VALUES",
    "SUMMARY_COLUMNS",
    "SUMMARY_FILE",
    "Step",
    "StepKind",
    "Summary",
    "Task",
    "TaskRecord",
    "canonical_json",
    "pipeline",
    "pipeline_label",
]

SUMMARY_FILE = "summary.csv"
SUMMARY_COLUMNS = ("shape", "parameters", "status", "cached", "seconds", "error", "key", "params")


def canonical_json(value: Any) -> str:
    """Compact JSON with sorted keys (the form hashed into result keys)."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


CONTEXT_VALUES: dict[str, Callable[[Mapping[str, Any]], Any]] = {
    "mesh": lambda state: state["mesh"],
    "areas": lambda state: state["operator"].mass,
}
"""Keyword arguments a step may take from the task's earlier results instead of its
parameters: the mesh (Dirichlet boundaries, region graphs) and the vertex areas (the
operator's lumped mass)."""

FunctionRef = str | Callable[..., Any]


@dataclass(frozen=True)
class StepKind:
    """A kind of pipeline step.

    Parameters
    ----------
    name : str
        The name a :class:`Step` uses.
    needs : str
        What the function's first argument receives: ``"path"`` (the input file) or the
        result of an earlier step (``"mesh"``, ``"operator"``, ``"spectrum"``, ...).
    function : str, callable, or mapping of str to either
        The function, or ``"module:name"`` imported when first used. A mapping chooses
        the function by the step's ``kind`` parameter (default: the first key), which is
        not passed on.
    provides : str, optional
        Name of the result for later steps (default ``name``).
    context : tuple of str
        Keywords filled from :data:`CONTEXT_VALUES` rather than from parameters.
    arrays : callable, optional
        ``arrays(name, result) -> dict of ndarray``: what the result adds to the npz file.
    revision : int
        Raised by the step's author when its results change for the same parameters and
        files; part of every task's key, so that no stored result of older code is read.
    """

    name: str
    needs: str
    function: FunctionRef | Mapping[str, FunctionRef]
    provides: str | None = None
    context: tuple[str, ...] = ()
    arrays: Callable[[str, Any], dict[str, np.ndarray]] | None = None
    revision: int = 0
    kinds: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        unknown = set(self.context) - set(CONTEXT_VALUES)
        if unknown:
            raise ValueError(f"unknown context {sorted(unknown)}; use {list(CONTEXT_VALUES)}")
        kinds = tuple(self.function) if isinstance(self.function, Mapping) else ()
        object.__setattr__(self, "kinds", kinds)

    def resolve(self, params: Mapping[str, Any]) -> Callable[..., Any]:
        """The function a step with these parameters calls."""
        function = self.function
        if isinstance(function, Mapping):
            kind = params.get("kind", self.kinds[0])
            if kind not in function:
                raise ValueError(
                    f"unknown {self.name} kind {kind!r}; choose one of {list(self.kinds)}"
                )
            function = function[kind]
        if callable(function):
            return function
        module, _, name = function.partition(":")
        try:
            return getattr(importlib.import_module(module), name)
        except (ImportError, AttributeError) as exc:
            raise ValueError(f"this albo has no {module}.{name} ({exc})") from exc


@dataclass(frozen=True)
class Step:
    """One step of a task's pipeline.

    Parameters
    ----------
    name : str
        ``"load"`` (:func:`albo.load_mesh` arguments; first, added when absent),
        ``"operator"`` (params: ``kind`` in ``"alb"``, ``"lb"``, ``"kim"`` plus the keyword
        arguments of that :mod:`albo.operators` function), ``"spectrum"``
        (:func:`albo.spectrum.eigen` arguments), a descriptor (``"hks"``, ``"wks"``,
        ``"sihks"``, ``"gps"``), a region step (``"mser"``, ``"consensus"``; see
        :data:`albo.batch.REGION_FUNCTIONS`), or a step added with
        :func:`albo.batch.register_step`.
    params : mapping
        JSON-serializable keyword arguments. Omitted ones take the function's defaults,
        which are written into the record (and the cache key) explicitly.

    """

    name: str
    params: Mapping[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """Return ``{"name": ..., "params": {...}}`` (the form stored in records)."""
        return {"name": self.name, "params": dict(self.params)}


@dataclass(frozen=True)
class Task:
    """One (shape, parameter set) unit of work, as sent to a worker.

    Attributes
    ----------
    path : str
        Absolute path of the mesh file.
    shape : str
        The path as shown in summaries (relative to the working directory when inside it).
    input_sha256 : str
        SHA-256 of the file's bytes (hex).
    steps : tuple of Step
        The normalized pipeline (every parameter explicit).
    key : str
        Content-addressed name of the result files.
    kinds : tuple of StepKind
        What each step runs (:class:`albo.batch.StepKind`), resolved when the task was
        planned; they travel with the task, so a worker runs steps registered only in the
        process that planned it.
    unreadable : str
        ``"ExceptionType: message"`` when the file could not be read at planning time
        (a dangling symlink, no permission); the task is then recorded as failed
        without running, and its key is derived from the path instead of the content.
    weight : float, optional
        Expected work, in the unit of its default, the input file's size in bytes: a
        cluster starts the heaviest tasks first, so that the last to finish are short.
        Not part of the key. A planner that knows better (a task reading many files)
        sets it with :func:`dataclasses.replace`.

    """

    path: str
    shape: str
    input_sha256: str
    steps: tuple[Step, ...]
    key: str
    kinds: tuple[StepKind, ...] = ()
    unreadable: str = ""
    weight: float | None = None

    @property
    def expected_work(self) -> float:
        """:attr:`weight`, or the input file's size in bytes (0 when it cannot be read)."""
        if self.weight is not None:
            return self.weight
        try:
            return float(os.path.getsize(self.path))
        except OSError:
            return 0.0

    @property
    def params(self) -> list[dict[str, Any]]:
        """The pipeline as JSON-ready dictionaries."""
        return [step.to_json() for step in self.steps]

    @property
    def label(self) -> str:
        """Short human description of the parameter set, e.g. ``alb α=10 k=100 hks,wks``."""
        return pipeline_label(self.steps)


@dataclass(frozen=True)
class TaskRecord:
    """Outcome of one task, as listed in the summary.

    Attributes
    ----------
    task : Task
    status : {"ok", "error", "unconverged", "interrupted"}
        ``unconverged``: some eigenpair failed its residual check (``albo spectrum``
        refuses such a spectrum; nothing is stored); ``interrupted``: the run stopped
        before the task finished.
    cached : bool
        The result existed from an earlier run and no task was submitted.
    seconds : float
        Compute time of the task in seconds (the earlier run's time when cached).
    error : str
        ``"ExceptionType: message"`` when the status is ``error``; the residuals when
        it is ``unconverged``.

    """

    task: Task
    status: str
    cached: bool
    seconds: float
    error: str = ""

    def csv_row(self) -> dict[str, str]:
        """The record as a row of ``summary.csv``."""
        return {
            "shape": self.task.shape,
            "parameters": self.task.label,
            "status": self.status,
            "cached": "yes" if self.cached else "no",
            "seconds": f"{self.seconds:.3f}",
            "error": self.error,
            "key": self.task.key,
            "params": canonical_json(self.task.params),
        }


@dataclass(frozen=True)
class Summary:
    """Everything a batch did.

    Attributes
    ----------
    records : list of TaskRecord
        One per (shape, parameter set), in input order then parameter-set order.
    submitted : int
        Number of tasks actually executed (0 on a rerun with everything cached).
    out : Path
        The output directory (holding ``summary.csv``).
    wall_seconds : float
        Elapsed time of the whole batch.

    """

    records: list[TaskRecord]
    submitted: int
    out: Path
    wall_seconds: float

    def count(self, status: str) -> int:
        """Number of records with this status."""
        return sum(record.status == status for record in self.records)

    @property
    def n_failed(self) -> int:
        """Tasks without a usable result: ``error`` and ``unconverged``."""
        return self.count("error") + self.count("unconverged")

    @property
    def n_cached(self) -> int:
        """Number of tasks whose earlier result was reused."""
        return sum(record.cached for record in self.records)

    def __str__(self) -> str:
        header = (
            f"{len(self.records)} tasks: {self.count('ok')} ok ({self.n_cached} cached), "
            f"{self.count('error')} failed"
        )
        if self.count("unconverged"):
            header += f", {self.count('unconverged')} unconverged"
        if self.count("interrupted"):
            header += f", {self.count('interrupted')} interrupted"
        header += (
            f"; {self.submitted} executed in {self.wall_seconds:.1f} s; "
            f"results in {self.out} ({SUMMARY_FILE})"
        )
        shape_width = max([5, *(len(r.task.shape) for r in self.records)])
        label_width = max([10, *(len(r.task.label) for r in self.records)])
        lines = [
            header,
            f"{'status':<11} {'seconds':>8}  {'shape':<{shape_width}}  "
            f"{'parameters':<{label_width}}  error",
        ]
        for record in self.records:
            status = record.status + (" (cached)" if record.cached else "")
            lines.append(
                f"{status:<11} {record.seconds:>8.2f}  {record.task.shape:<{shape_width}}  "
                f"{record.task.label:<{label_width}}  {record.error}".rstrip()
            )
        return "\n".join(lines)


def pipeline(
    operator: str = "alb",
    *,
    k: int | None = None,
    descriptors: Sequence[str] = ("hks",),
    regions: Sequence[str] = (),
    repair: bool = False,
    **operator_params: Any,
) -> tuple[Step, ...]:
    """Build the usual pipeline: load, operator, spectrum, descriptors, regions.

    Parameters
    ----------
    operator : {"alb", "lb", "kim"}
        Operator kind (see :data:`albo.operators.OPERATOR_KINDS`).
    k : int, optional
        Number of eigenpairs; default :func:`albo.eigen`'s.
    descriptors : sequence of str
        Names among :data:`albo.batch.DESCRIPTOR_STEPS`, computed with default parameters.
    regions : sequence of str
        Names among :data:`albo.batch.REGION_FUNCTIONS`, computed with default parameters.
    repair : bool
        Load with :func:`albo.io.load_repaired` (the npz then holds
        ``index_map``, file vertex → mesh vertex, −1 where removed).
    **operator_params
        Keyword arguments of the operator function (``alpha``, ``angle`` in radians, ...).

    Returns
    -------
    tuple of Step

    """
    return (
        Step("load", {"repair": repair}),
        Step("operator", {"kind": operator, **operator_params}),
        Step("spectrum", {} if k is None else {"k": k}),
        *(Step(name) for name in descriptors),
        *(Step(name) for name in regions),
    )


def pipeline_label(steps: Sequence[Step]) -> str:
    """Short description of a normalized pipeline, e.g. ``alb α=10 θ=30° k=100 hks,wks``."""
    words, outputs = [], []
    for step in steps:
        params = step.params
        if step.name == "load":
            words.extend(["repair"] if params.get("repair") else [])
        elif step.name == "operator":
            words.append(params["kind"])
            if "alpha" in params:
                words.append(f"α={params['alpha']:g}")
            if params.get("angle"):
                words.append(f"θ={math.degrees(params['angle']):g}°")
        elif step.name == "spectrum":
            words.append(f"k={params['k']}")
        else:
            outputs.append(step.name)
    return " ".join([*words, ",".join(outputs)]).strip()
