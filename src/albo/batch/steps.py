"""The step registry: what each pipeline step calls, needs and stores, and pipeline checks.

A step kind (:class:`StepKind`) names the function a step calls, the earlier result its
first argument receives (``"path"``, ``"mesh"``, ``"operator"``, ``"spectrum"``), the
task results it receives as keywords (the mesh, the operator's mass) and the arrays of its
result that go into the task's npz file. :data:`STEP_KINDS` holds the built-in kinds;
:func:`register_step` adds one (the tests add a fault-injection step this way).
"""

from __future__ import annotations

import contextlib
import inspect
import json
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from albo.batch.model import CONTEXT_VALUES, Step, StepKind
from albo.io import load_mesh, load_repaired
from albo.operators import OPERATOR_KINDS

__all__ = [
    "DESCRIPTOR_STEPS",
    "REGION_FUNCTIONS",
    "STEP_KINDS",
    "json_value",
    "keep",
    "load",
    "keyword_args",
    "normalize_pipeline",
    "register_step",
    "result_params",
    "step_function",
    "step_kind",
]

DESCRIPTOR_STEPS = ("hks", "wks", "sihks", "gps")
"""Steps computing a point signature (n, d) from the spectrum (:mod:`albo.descriptors`)."""

REGION_FUNCTIONS = {"mser": "diffusion_mser", "consensus": "consensus_segmentation"}
"""Steps computing stable regions from the spectrum, and their :mod:`albo.regions` function:
diffusion-geometric MSER (Litman et al. 2011) and consensus segmentation (Rodolà et al. 2014).
"""


def _spectrum_arrays(name: str, result: Any) -> dict[str, np.ndarray]:
    return {
        "eigenvalues": np.asarray(result.values),
        "eigenvectors": np.asarray(result.vectors),
        "residuals": np.asarray(result.residuals),
    }


def _signature_arrays(name: str, result: Any) -> dict[str, np.ndarray]:
    return {name: np.asarray(result)}


def _region_arrays(name: str, result: Any) -> dict[str, np.ndarray]:
    """The region set's arrays (:meth:`albo.regions.RegionSet.to_arrays`, prefix ``name``)."""
    return result.to_arrays(name)


def load(path: str, repair: bool = False) -> Any:
    """The ``load`` step: the mesh, or its repaired ``(mesh, index_map)`` with ``repair``.

    :func:`albo.load_mesh`, or :func:`albo.io.load_repaired` when ``repair`` is True.
    """
    return load_repaired(path) if repair else load_mesh(path)


STEP_KINDS: dict[str, StepKind] = {
    "load": StepKind("load", "path", load, provides="mesh"),
    # the operator registry of albo.operators, chosen by the step's ``kind`` parameter
    "operator": StepKind("operator", "mesh", OPERATOR_KINDS),
    "spectrum": StepKind(
        "spectrum", "operator", "albo.spectrum:eigen", context=("mesh",), arrays=_spectrum_arrays
    ),
    **{
        name: StepKind(name, "spectrum", f"albo.descriptors:{name}", arrays=_signature_arrays)
        for name in DESCRIPTOR_STEPS
    },
    **{
        name: StepKind(
            name,
            "spectrum",
            f"albo.regions:{function}",
            context=("mesh", "areas"),
            arrays=_region_arrays,
        )
        for name, function in REGION_FUNCTIONS.items()
    },
}
"""Every step kind by name: the built-in ones and those added by :func:`register_step`."""


def register_step(kind: StepKind, *, replace: bool = False) -> StepKind:
    """Make a new kind of step available to pipelines planned in this process.

    Parameters
    ----------
    kind : StepKind
        The step; its ``function`` must be importable by worker processes (a module-level
        function or a ``"module:name"`` string), since tasks carry it to them.
    replace : bool, default False
        Allow replacing a registered kind of the same name.

    Returns
    -------
    StepKind
        ``kind``, so that a module can keep it as a constant.

    Raises
    ------
    ValueError
        If the name is taken (and ``replace`` is False).
    """
    if kind.name in STEP_KINDS and not replace:
        raise ValueError(f"a step named {kind.name!r} is registered already")
    STEP_KINDS[kind.name] = kind
    return kind


def step_kind(name: str) -> StepKind:
    """The registered kind of step ``name``; ValueError naming the known steps if none."""
    if name not in STEP_KINDS:
        raise ValueError(f"unknown step {name!r}; steps are {', '.join(STEP_KINDS)}")
    return STEP_KINDS[name]


def step_function(step: Step, kind: StepKind | None = None) -> Callable[..., Any]:
    """The function a step calls; its first parameter receives the step's input."""
    return (kind or step_kind(step.name)).resolve(step.params)


def keyword_args(
    step: Step, state: Mapping[str, Any] | None = None, kind: StepKind | None = None
) -> dict[str, Any]:
    """The step's parameters that its function receives (all but a chooser ``kind``).

    With ``state`` (the task's results so far), also its context arguments.
    """
    kind = kind or step_kind(step.name)
    kwargs = {
        name: value for name, value in step.params.items() if not (kind.kinds and name == "kind")
    }
    if state is not None:
        kwargs.update({name: CONTEXT_VALUES[name](state) for name in kind.context})
    return kwargs


def json_value(value: Any, what: str) -> Any:
    """``value`` as plain JSON data (tuples become lists); ValueError if it is not JSON."""
    try:
        return json.loads(json.dumps(value, allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"parameter {what} must be a finite JSON value (number, string, list), got {value!r}"
        ) from exc


def _explicit_params(step: Step, kind: StepKind) -> dict[str, Any]:
    function = kind.resolve(step.params)
    given = keyword_args(step, kind=kind)
    accepted = [
        parameter
        for parameter in list(inspect.signature(function).parameters.values())[1:]
        if parameter.kind in (parameter.POSITIONAL_OR_KEYWORD, parameter.KEYWORD_ONLY)
        and parameter.name not in kind.context
    ]
    unknown = set(given) - {parameter.name for parameter in accepted}
    if unknown:
        raise ValueError(
            f"step {step.name!r} has no parameter {', '.join(sorted(unknown))}; "
            f"it takes {', '.join(p.name for p in accepted)}"
        )
    explicit = {"kind": step.params.get("kind", kind.kinds[0])} if kind.kinds else {}
    for parameter in accepted:
        if parameter.name in given:
            value = json_value(given[parameter.name], f"{step.name}.{parameter.name}")
            if isinstance(parameter.default, float) and type(value) is int:
                value = float(value)
            explicit[parameter.name] = value
        elif parameter.default is parameter.empty:
            raise ValueError(f"step {step.name!r} needs the parameter {parameter.name!r}")
        else:
            with contextlib.suppress(ValueError):  # non-JSON defaults stay implicit
                explicit[parameter.name] = json_value(parameter.default, parameter.name)
    return explicit


def normalize_pipeline(steps: Sequence[Step]) -> tuple[Step, ...]:
    """Check a pipeline and make every parameter explicit.

    Parameters
    ----------
    steps : sequence of Step
        In execution order; each step's prerequisite (``load`` before ``operator``,
        ``operator`` before ``spectrum``, ``spectrum`` before descriptors) must come
        earlier. Without a ``load`` step, one with default parameters comes first when a
        step needs the mesh or there is no step (steps that read the file themselves run
        without one).

    Returns
    -------
    tuple of Step
        Parameters completed with the functions' defaults and made canonical JSON values
        (tuples become lists; an int given where the default is a float becomes a float).

    Raises
    ------
    ValueError
        Unknown or repeated step, missing prerequisite, unknown parameter, or a value
        that is not JSON-serializable.
    TypeError
        If an entry is not a :class:`Step`.

    """
    steps = list(steps)
    named = [step for step in steps if isinstance(step, Step)]
    if all(step.name != "load" for step in named) and not (
        named and all(step_kind(step.name).needs == "path" for step in named)
    ):
        steps.insert(0, Step("load"))
    done = {"path"}
    normalized = []
    for step in steps:
        if not isinstance(step, Step):
            raise TypeError(f"pipeline entries must be albo.batch.Step, got {type(step).__name__}")
        kind = step_kind(step.name)
        if step.name in done:
            raise ValueError(
                f"step {step.name!r} appears twice in one parameter set; "
                "give two parameter sets instead"
            )
        if kind.needs not in done:
            raise ValueError(f"step {step.name!r} needs a {kind.needs!r} step before it")
        done.update({step.name, kind.provides or step.name})
        normalized.append(Step(step.name, _explicit_params(step, kind)))
    return tuple(normalized)


def keep(
    step: Step,
    kind: StepKind,
    result: Any,
    state: dict[str, Any],
    arrays: dict[str, np.ndarray],
) -> None:
    """Make a step's result available to later steps and add its arrays to the npz file."""
    if step.name == "load":
        # with repair: (mesh, map from file vertex to mesh vertex, -1 if removed)
        mesh, index_map = result if isinstance(result, tuple) else (result, None)
        state["mesh"] = mesh
        if index_map is not None:
            arrays["index_map"] = np.asarray(index_map)
        return
    state[kind.provides or step.name] = result
    if kind.arrays is not None:
        arrays.update(kind.arrays(step.name, result))


def result_params(steps: Sequence[Step], state: Mapping[str, Any]) -> dict[str, Any]:
    """The ``params`` the library reports on each step's result, where JSON-serializable.

    They hold what the step resolved itself, e.g. the shift σ of the eigensolver or the
    diffusion time of MSER.
    """
    reported = {}
    for step in steps:
        params = getattr(state.get(step.name), "params", None)
        if isinstance(params, dict):
            with contextlib.suppress(ValueError):
                reported[step.name] = json_value(params, f"{step.name} result")
    return reported
