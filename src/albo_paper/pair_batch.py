"""The pair loops of ``albo reproduce`` on ``albo.batch``'s engine and cache.

The real pairs of one null shape are one batch task (:func:`albo.batch.run_tasks`): its
input is the null shape's file, its one step, ``paper_pairs`` (registered here), loads
each pair (:meth:`albo.datasets.PairFiles.load`) and measures it
(:func:`albo_paper.pair_measures.measure_pair`), the null shape's spectra and regions
computed once for all of them. The synthetic pairs of one deformation type are one task
too: its input is the null shape's file, its step ``paper_synthetic`` generates the
deformation at each strength (:func:`albo.evaluation.deformations.deform`) and measures
it, the null shape's spectra and regions again computed once. A real pair's parameters
name the null and truth files *with their SHA-256*, and every task's parameters hold every
setting the measures depend on, so a task's content key changes when any file or setting
does: a rerun, after a crash or with one more dataset, recomputes only the null shapes
whose pairs changed (and the new ones). Tasks
run on a local Dask cluster (one single-threaded worker per core) or, for a single task to
run, in this process.

The stored arrays (``<key>.npz``) hold the measures exactly (float64 bits), so a warm run
gives the same numbers as the cold one.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Generic, TypeVar

import numpy as np

from albo.batch import (
    STEP_KINDS,
    Step,
    StepKind,
    Task,
    file_sha256,
    load_result,
    plan,
    register_step,
)
from albo.batch import run_tasks as run_batch_tasks
from albo.console import Console
from albo.datasets import NullFile, PairFiles
from albo.evaluation.deformations import DeformationUnavailable, deform
from albo_paper.fig7 import HitRatio, PairOverlaps
from albo_paper.figures import PoseMeasures
from albo_paper.pair_measures import PairCaches, PairMeasures, PairSettings, measure_pair
from albo_paper.plan import load_shape

__all__ = [
    "HIT_WORK",
    "PAIR_STEP",
    "SYNTHETIC_STEP",
    "Batch",
    "from_arrays",
    "from_group_arrays",
    "group_arrays",
    "measure_pair_files",
    "measure_real_pairs",
    "measure_synthetic_file",
    "pair_work",
    "real_pair_batch",
    "run_batches",
    "run_stored",
    "synthetic_pair_batch",
    "to_arrays",
]

T = TypeVar("T")


def measure_pair_files(
    path: str,
    *,
    pairs: list[dict[str, Any]],
    k: int,
    k_regions: int,
    hks_alphas: list[float],
    hit_samples: int,
    seed: int,
    consensus_max_vertices: int,
) -> list[PairMeasures]:
    """The batch step: measure every pair of the null shape in ``path``, in order.

    Parameters
    ----------
    path : str
        The null shape's file.
    pairs : list of dict
        Per pair: ``deformed``, ``truth`` (None = identity), their ``*_sha256`` (not
        read here: they make the task's key follow the files' content), ``dataset``,
        ``shape_class``, ``kind``, ``strength`` and ``hit`` (also the hit ratio).
    k, k_regions, hks_alphas, hit_samples, seed, consensus_max_vertices
        The :class:`~albo_paper.pair_measures.PairSettings`.

    Returns
    -------
    list of PairMeasures
        The pairs share the null shape's spectra and regions (:class:`PairCaches`).
    """
    settings = PairSettings(
        k, k_regions, tuple(hks_alphas), hit_samples, seed, consensus_max_vertices
    )
    caches = PairCaches(settings)
    null = NullFile.read(path)  # parsed and repaired once for all its pairs
    measured = []
    for pair in pairs:
        truth = pair["truth"]
        files = PairFiles(
            pair["dataset"],
            pair["shape_class"],
            Path(pair["deformed"]).stem,
            Path(path),
            Path(pair["deformed"]),
            pair["kind"],
            pair["strength"],
            None if truth is None else Path(truth),
        )
        pair_shapes = files.load(null=null)
        measured.append(measure_pair(pair_shapes, settings, hit=pair["hit"], caches=caches))
    return measured


def measure_synthetic_file(
    path: str,
    *,
    repair: bool,
    deformation: str,
    strengths: list[int],
    k: int,
    k_regions: int,
    hks_alphas: list[float],
    hit_samples: int,
    seed: int,
    consensus_max_vertices: int,
) -> list[PairMeasures | str]:
    """The batch step of one deformation type: deform the null shape in ``path``, measure.

    Every strength's pair shares the null shape's spectra and regions
    (:class:`PairCaches`, the numbers being those of the pair alone).

    Returns
    -------
    list of PairMeasures or str
        Per strength, in order; the reason where the deformation cannot be applied.
    """
    null = load_shape(Path(path), repair)
    settings = PairSettings(
        k, k_regions, tuple(hks_alphas), hit_samples, seed, consensus_max_vertices
    )
    caches = PairCaches(settings)
    measured: list[PairMeasures | str] = []
    for strength in strengths:
        try:
            pair = deform(null, deformation, strength, seed)
        except DeformationUnavailable as exc:
            measured.append(f"skipped: {exc}")
            continue
        measured.append(measure_pair(pair, settings, caches=caches))
    return measured


def group_arrays(name: str, results: Sequence[PairMeasures | str]) -> dict[str, np.ndarray]:
    """The arrays of several pairs' measures, pair i's names prefixed ``p<i>_``."""
    arrays = {"n_pairs": np.array(len(results))}
    for i, result in enumerate(results):
        arrays |= {f"p{i}_{key}": value for key, value in to_arrays(name, result).items()}
    return arrays


def from_group_arrays(arrays: dict[str, np.ndarray]) -> list[PairMeasures | str]:
    """The measures (or reasons) :func:`group_arrays` stored."""
    measured = []
    for i in range(int(arrays["n_pairs"])):
        prefix = f"p{i}_"
        measured.append(
            from_arrays({k[len(prefix) :]: v for k, v in arrays.items() if k.startswith(prefix)})
        )
    return measured


def to_arrays(name: str, result: PairMeasures | str) -> dict[str, np.ndarray]:
    """The arrays of a pair's measures for the task's npz file (``name`` unused)."""
    if isinstance(result, str):
        return {"unavailable": np.array(result)}
    overlaps = result.overlaps
    labels = list(overlaps.overlaps)
    arrays = {
        "pair_text": np.array([overlaps.name, overlaps.row, overlaps.kind]),
        "pair_synthetic": np.array(overlaps.synthetic),
        "overlap_labels": np.array(labels),
    }
    arrays |= {f"overlaps_{i}": overlaps.overlaps[label] for i, label in enumerate(labels)}
    if result.pose is not None:
        pose_labels = list(result.pose.correlation)
        arrays["pose_labels"] = np.array(pose_labels)
        arrays["pose_correlation"] = np.array([result.pose.correlation[x] for x in pose_labels])
        if result.pose.agreement is not None:
            arrays["pose_agreement"] = np.array([result.pose.agreement[x] for x in pose_labels])
    if result.hit is not None:
        hit_labels = list(result.hit.curves)
        arrays["hit_labels"] = np.array(hit_labels)
        arrays["hit_curves"] = np.array([result.hit.curves[x] for x in hit_labels])
        arrays["hit_fractions"] = result.hit.fractions
        arrays["hit_n_samples"] = np.array(result.hit.n_samples)
        arrays["hit_names"] = np.array([result.hit.null, result.hit.deformed])
    return arrays


def from_arrays(arrays: dict[str, np.ndarray]) -> PairMeasures | str:
    """The measures :func:`to_arrays` stored, bit for bit (or why there are none)."""
    if "unavailable" in arrays:
        return str(arrays["unavailable"])
    name, row, kind = (str(x) for x in arrays["pair_text"])
    labels = [str(x) for x in arrays["overlap_labels"]]
    overlaps = PairOverlaps(
        name,
        row,
        kind,
        bool(arrays["pair_synthetic"]),
        {label: arrays[f"overlaps_{i}"] for i, label in enumerate(labels)},
    )
    pose = None
    if "pose_labels" in arrays:
        pose_labels = [str(x) for x in arrays["pose_labels"]]
        agreement = arrays.get("pose_agreement")
        pose = PoseMeasures(
            dict(zip(pose_labels, map(float, arrays["pose_correlation"]), strict=True)),
            None
            if agreement is None
            else dict(zip(pose_labels, map(float, agreement), strict=True)),
        )
    hit = None
    if "hit_labels" in arrays:
        null, deformed = (str(x) for x in arrays["hit_names"])
        hit = HitRatio(
            arrays["hit_fractions"],
            dict(zip((str(x) for x in arrays["hit_labels"]), arrays["hit_curves"], strict=True)),
            int(arrays["hit_n_samples"]),
            null,
            deformed,
        )
    return PairMeasures(overlaps, pose, hit)


PAIR_STEP = STEP_KINDS.get("paper_pairs") or register_step(
    # revision 1: regions of a pair with the hit ratio from its spectra (PairCaches)
    StepKind("paper_pairs", "path", measure_pair_files, arrays=group_arrays, revision=1)
)
"""The batch step of the real pairs of one null shape."""

SYNTHETIC_STEP = STEP_KINDS.get("paper_synthetic") or register_step(
    StepKind("paper_synthetic", "path", measure_synthetic_file, arrays=group_arrays)
)
"""The batch step of the synthetic pairs of one deformation type."""


def _settings_params(settings: PairSettings) -> dict[str, object]:
    return {**asdict(settings), "hks_alphas": [float(a) for a in settings.hks_alphas]}


def run_stored(
    tasks: Sequence[Task], cache_dir: Path, *, progress: bool, workers: int | None = None
) -> list[dict[str, np.ndarray]]:
    """Run the tasks not stored in ``cache_dir`` yet; every task's stored arrays, in order.

    On a local cluster of ``workers`` processes (default one per core) when more than one
    task is to run, else (or with ``workers=0``) in this process.

    Raises
    ------
    RuntimeError
        When a task failed (its batch record names the error and keeps the traceback).
    """
    pending = sum(not (cache_dir / f"{task.key}.json").is_file() for task in tasks)
    summary = run_batch_tasks(
        tasks,
        cache_dir,
        workers=workers if pending > 1 else 0,
        progress=progress and Console().is_terminal(),  # bars only on a terminal
    )
    failed = [r for r in summary.records if r.status != "ok"]
    if failed:
        raise RuntimeError(
            f"{len(failed)} task(s) failed, e.g. {failed[0].task.shape}: "
            f"{failed[0].error} (records in {cache_dir})"
        )
    return [load_result(cache_dir / f"{task.key}.npz").arrays for task in tasks]


@dataclass(frozen=True, eq=False)
class Batch(Generic[T]):
    """One part of a run as batch tasks, and how to read their stored arrays back.

    Attributes
    ----------
    tasks : list of Task
    decode : callable
        From the tasks' stored arrays (in the order of ``tasks``) to the part's result.
    """

    tasks: list[Task]
    decode: Callable[[list[dict[str, np.ndarray]]], T]


def run_batches(
    batches: Sequence[Batch[Any]],
    cache_dir: Path,
    *,
    progress: bool,
    workers: int | None = None,
) -> list[Any]:
    """Run the tasks of every batch at once (:func:`run_stored`); each batch's result.

    One cluster for all of them: its workers take the next task of any batch as soon as
    they are free, so no part waits for the slowest task of the part before it.
    """
    stored = run_stored(
        [task for batch in batches for task in batch.tasks],
        cache_dir,
        progress=progress,
        workers=workers,
    )
    results, start = [], 0
    for batch in batches:
        results.append(batch.decode(stored[start : start + len(batch.tasks)]))
        start += len(batch.tasks)
    return results


def _pair_params(entry: PairFiles, *, hit: bool) -> dict[str, Any]:
    truth = entry.correspondence_path
    return {
        "deformed": str(entry.deformed_path.resolve()),
        "deformed_sha256": file_sha256(entry.deformed_path),
        "truth": None if truth is None else str(truth.resolve()),
        "truth_sha256": "" if truth is None else file_sha256(truth),
        "dataset": entry.dataset,
        "shape_class": entry.shape_class,
        "kind": entry.kind,
        "strength": entry.strength,
        "hit": hit,
    }


HIT_WORK = 3.0
"""Work on a shape measured with the hit ratio, relative to one without (five spectra of
``k`` eigenpairs, two of which also serve its regions, and Kim's of ``k_regions``, against
three of ``k_regions``): sets the order in which the cluster starts the tasks
(:attr:`albo.batch.Task.weight`)."""


def pair_work(null: Path, deformed: Sequence[Path], hit: Sequence[bool]) -> float:
    """Expected work of one null shape's pairs, in bytes of mesh file read.

    Each file's size, times :data:`HIT_WORK` for a deformed shape measured with the hit
    ratio and for the null shape when any of them is.
    """
    factors = [HIT_WORK if h else 1.0 for h in hit]
    work = sum(f * path.stat().st_size for f, path in zip(factors, deformed, strict=True))
    return work + max(factors, default=1.0) * null.stat().st_size


def real_pair_batch(
    entries: Sequence[PairFiles], settings: PairSettings, *, hit: Sequence[bool]
) -> Batch[list[PairMeasures]]:
    """The real pairs as tasks, one per null shape (its pairs share its spectra).

    Each task's weight is its :func:`pair_work`, so the cluster starts the longest first.

    Parameters
    ----------
    entries : sequence of PairFiles
    settings : PairSettings
    hit : sequence of bool
        Per entry: also the hit ratio of Fig. 7 left.

    Returns
    -------
    Batch of list of PairMeasures
        Decoded in the order of ``entries``.
    """
    by_null: dict[Path, list[int]] = {}
    for i, entry in enumerate(entries):
        by_null.setdefault(entry.null_path, []).append(i)
    tasks = [
        replace(
            task,
            weight=pair_work(
                null, [entries[i].deformed_path for i in members], [hit[i] for i in members]
            ),
        )
        for null, members in by_null.items()
        for task in plan(
            [null],
            [
                Step(
                    "paper_pairs",
                    {
                        "pairs": [_pair_params(entries[i], hit=hit[i]) for i in members],
                        **_settings_params(settings),
                    },
                )
            ],
        )
    ]

    def decode(stored: list[dict[str, np.ndarray]]) -> list[PairMeasures]:
        measured: list[PairMeasures | None] = [None] * len(entries)
        for members, arrays in zip(by_null.values(), stored, strict=True):
            for i, result in zip(members, from_group_arrays(arrays), strict=True):
                assert not isinstance(result, str)  # real pairs are always measured
                measured[i] = result
        return [m for m in measured if m is not None]

    return Batch(tasks, decode)


def measure_real_pairs(
    entries: Sequence[PairFiles],
    settings: PairSettings,
    *,
    hit: Sequence[bool],
    cache_dir: Path,
    progress: bool = False,
    workers: int | None = None,
) -> list[PairMeasures]:
    """Measure every pair, on the batch engine with its cache in ``cache_dir``.

    Parameters
    ----------
    entries, settings, hit
        As in :func:`real_pair_batch`.
    cache_dir : Path
        The batch output folder (kept between runs).
    progress : bool
        A progress bar on stderr when it is a terminal.
    workers : int, optional
        Worker processes (:func:`run_stored`).

    Returns
    -------
    list of PairMeasures
        In the order of ``entries``.

    Raises
    ------
    RuntimeError
        When a pair failed (its batch record names the error and keeps the traceback).
    """
    batch = real_pair_batch(entries, settings, hit=hit)
    return run_batches([batch], cache_dir, progress=progress, workers=workers)[0]


def synthetic_pair_batch(
    null: Path,
    *,
    repair: bool,
    kinds: Sequence[str],
    strengths: Sequence[int],
    settings: PairSettings,
) -> Batch[list[PairMeasures | str]]:
    """Every (kind, strength) deformation of the null shape in ``null``, one task per kind.

    Parameters
    ----------
    null : Path
        The null shape's file.
    repair : bool
        Load it with :func:`albo.io.load_repaired` (a shape of the data) or as it is (a
        bundled sample).
    kinds, strengths : sequence
        In the order kinds × strengths.
    settings : PairSettings
        Its ``seed`` also seeds the deformations.

    Returns
    -------
    Batch of list of PairMeasures or str
        A string where the deformation cannot be applied to this shape (the reason).
    """
    steps = [
        [
            Step(
                "paper_synthetic",
                {
                    "repair": repair,
                    "deformation": kind,
                    "strengths": [int(s) for s in strengths],
                    **_settings_params(settings),
                },
            )
        ]
        for kind in kinds
    ]
    return Batch(
        plan([null], steps),
        lambda stored: [result for arrays in stored for result in from_group_arrays(arrays)],
    )
