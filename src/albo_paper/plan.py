"""What a reproduction run computes: the :class:`Plan`, the named plans and the data selection.

A :class:`Plan` says what one run computes (shapes, strengths, eigenpairs, limits on the
real pairs); :data:`PLANS` holds the named plans (``"full"``, ``"quick"``) that ``albo
reproduce`` offers. :func:`real_selection` picks the real pairs of Fig. 7 middle/right
among those :func:`albo.datasets.discover` finds.

Extending: a new plan is one more :class:`Plan` value (``dataclasses.replace`` of an
existing one) added to :data:`PLANS`; real pairs of a new dataset enter Fig. 7 middle/right
as soon as :func:`albo.datasets.discover` returns them, and ``Plan.real_datasets`` limits
a run to some datasets.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType

from albo.datasets import PairFiles, sample_path
from albo.io import load_mesh, load_repaired, off_vertex_count
from albo.mesh import Mesh

__all__ = [
    "BUNDLED",
    "FULL",
    "PAPER_DATASETS",
    "PLANS",
    "QUICK",
    "Plan",
    "dropped_notes",
    "find_shape",
    "find_shape_file",
    "load_shape",
    "pose_files",
    "real_selection",
    "select_real",
]


@dataclass(frozen=True)
class Plan:
    """What one reproduction run computes.

    Attributes
    ----------
    quick : bool
        The reduced run (fewer shapes and strengths, fewer eigenpairs).
    k : int
        Eigenpairs for the figures and the HKS of Fig. 7 left.
    k_regions : int
        Eigenpairs for the MSER autodiffusivity (Fig. 6, Fig. 7 middle/right).
    hks_alphas : tuple of float
        α of the anisotropic HKS curves.
    hit_samples : int
        Farthest-point samples for the hit ratio.
    synthetic_strengths : tuple of int
        Strengths of the synthetic deformations.
    synthetic_kinds : tuple of str or None
        Synthetic deformation types (None = every type of
        :data:`albo.evaluation.deformations.KINDS`).
    synthetic_null : str
        File stem of the null shape the synthetic deformations are generated from.
    hit_poses : tuple of str
        Stems of the null and deformed TOSCA poses of Fig. 7 left.
    figure_poses : tuple of str
        Stems of the two TOSCA poses of Figs. 1 and 4.
    horse : str
        Stem of the shape of Figs. 3 and 6.
    curvature_shapes : tuple of str
        Stems of the shapes of Fig. 2.
    max_vertices : int
        Real pairs with a larger shape are left out of Fig. 7 middle/right.
    real_strengths : tuple of int or None
        SHREC'10 / KIDS strengths used (None = all).
    real_per_dataset : int or None
        At most this many pairs per dataset and class (None = all).
    seed : int
        Seeds the hit-ratio sampling, the consensus runs and the synthetic deformations.
    real_datasets : tuple of str or None
        Datasets (``PairFiles.dataset``) whose pairs enter Fig. 7 middle/right (None =
        every dataset found).
    hit_kinds : tuple of str
        Real pairs of Fig. 7 middle/right of these deformation types (SHREC'16 partial
        shapes) also get the hit ratio of Fig. 7 left, beside ``hit_poses``.
    consensus_max_vertices : int
        Near-isometric real pairs get the Fig. 4 measure; those up to this size also the
        (costly) consensus segmentation of Fig. 1.
    """

    quick: bool
    k: int
    k_regions: int
    hks_alphas: tuple[float, ...]
    hit_samples: int
    synthetic_strengths: tuple[int, ...]
    synthetic_kinds: tuple[str, ...] | None
    synthetic_null: str
    hit_poses: tuple[str, str]
    figure_poses: tuple[str, str]
    horse: str
    curvature_shapes: tuple[str, ...]
    max_vertices: int
    real_strengths: tuple[int, ...] | None
    real_per_dataset: int | None
    seed: int = 0
    real_datasets: tuple[str, ...] | None = None
    hit_kinds: tuple[str, ...] = ("holes", "cuts")
    consensus_max_vertices: int = 30_000


PAPER_DATASETS = ("tosca", "shrec10", "kids", "shrec16")
"""The collections of the paper's protocol (SHREC'10-style deformations with dense truth). The
``.vts`` collections (FAUST_r, TOSCA non-isometric: 900 landmark rows) are correspondence
benchmarks (``benchmarks/bench_correspondence.py``); the report names them as left out."""

FULL = Plan(
    quick=False,
    k=100,
    k_regions=50,
    hks_alphas=(1.0, 5.0, 10.0, 20.0),
    hit_samples=1000,
    synthetic_strengths=(1, 2, 3, 4, 5),
    synthetic_kinds=None,
    synthetic_null="wolf0",
    hit_poses=("michael0", "michael1"),
    figure_poses=("horse0", "horse5"),
    horse="horse0",
    curvature_shapes=("horse0", "michael0"),
    max_vertices=60_000,
    real_strengths=None,
    real_per_dataset=None,
    real_datasets=PAPER_DATASETS,
)
QUICK = replace(
    FULL,
    quick=True,
    k=30,
    k_regions=30,
    hks_alphas=(10.0,),
    hit_samples=300,
    synthetic_strengths=(2, 4),
    figure_poses=("wolf0", "wolf1"),
    curvature_shapes=("horse0", "wolf0"),
    max_vertices=20_000,
    real_strengths=(1,),
    real_per_dataset=1,
)
"""The reduced run of ``albo reproduce --quick``: :data:`FULL` with fewer shapes,
strengths and eigenpairs."""


PLANS: Mapping[str, Plan] = MappingProxyType({"full": FULL, "quick": QUICK})
"""The named plans ``albo reproduce`` offers (``--quick`` chooses ``"quick"``)."""


def real_selection(
    entries: Sequence[PairFiles], plan: Plan
) -> tuple[list[PairFiles], list[tuple[PairFiles, str]]]:
    """Real pairs of Fig. 7 middle/right under the plan's limits, and those left out.

    Returns
    -------
    chosen : list
        The entries used, in the order given.
    dropped : list of (entry, str)
        Every other entry with the reason, e.g. ``"25,010 vertices, above the plan's
        20,000"``, for the report.
    """
    chosen, dropped, per_class = [], [], {}
    for entry in entries:
        size = max(off_vertex_count(entry.null_path), off_vertex_count(entry.deformed_path))
        key = (entry.dataset, entry.shape_class)
        if size > plan.max_vertices:
            reason = f"{size:,} vertices, above the plan's {plan.max_vertices:,}"
        elif plan.real_strengths is not None and entry.strength not in (0, *plan.real_strengths):
            reason = f"strength {entry.strength}, not among the plan's {plan.real_strengths}"
        elif plan.real_datasets is not None and entry.dataset not in plan.real_datasets:
            reason = f"dataset {entry.dataset}, not among the plan's {plan.real_datasets}"
        elif plan.real_per_dataset is not None and per_class.get(key, 0) >= plan.real_per_dataset:
            reason = f"the plan keeps {plan.real_per_dataset} pair(s) per class"
        else:
            per_class[key] = per_class.get(key, 0) + 1
            chosen.append(entry)
            continue
        dropped.append((entry, reason))
    return chosen, dropped


def select_real(entries: Sequence[PairFiles], plan: Plan) -> list[PairFiles]:
    """Real pairs of Fig. 7 middle/right under the plan's size and strength limits."""
    return real_selection(entries, plan)[0]


def dropped_notes(dropped: Sequence[tuple[PairFiles, str]]) -> list[str]:
    """One report note per reason, naming every real pair left out for it."""
    by_reason: dict[str, list[str]] = {}
    for entry, reason in dropped:
        name = f"{entry.null_path.stem} → {entry.deformed_path.stem} ({entry.dataset})"
        by_reason.setdefault(reason, []).append(name)
    return [
        f"{len(names)} real pair(s) not used in Fig. 7 middle/right and the Fig. 1/4 measures "
        f"({reason}): {', '.join(names)}"
        for reason, names in by_reason.items()
    ]


BUNDLED = {"horse0": "horse", "wolf0": "wolf"}
"""Shapes the package ships (identical to the TOSCA files), used when the data lack them."""


def find_shape_file(entries: Sequence[PairFiles], stem: str) -> tuple[Path, bool]:
    """The file with stem ``stem`` among the discovered pairs, else a bundled sample's.

    Returns
    -------
    path : Path
    repair : bool
        True for a file of the data (loaded with :func:`albo.io.load_repaired`), False for
        a bundled sample (loaded as it is).
    """
    for entry in entries:
        for path in (entry.null_path, entry.deformed_path):
            if path.stem == stem:
                return path, True
    if stem in BUNDLED:
        return sample_path(BUNDLED[stem]), False
    raise FileNotFoundError(f"shape {stem!r} is not in the data folder")


def load_shape(path: Path, repair: bool) -> Mesh:
    """A shape :func:`find_shape_file` found."""
    return load_repaired(path).mesh if repair else load_mesh(path)


def find_shape(entries: Sequence[PairFiles], stem: str) -> Mesh:
    """The mesh with file stem ``stem`` among the discovered pairs, else a bundled sample."""
    return load_shape(*find_shape_file(entries, stem))


def pose_files(entries: Sequence[PairFiles], null_stem: str, deformed_stem: str) -> PairFiles:
    """The pair ``null_stem`` → ``deformed_stem`` among the discovered pairs."""
    for entry in entries:
        if entry.null_path.stem == null_stem and entry.deformed_path.stem == deformed_stem:
            return entry
    raise FileNotFoundError(f"no ground-truth pair {null_stem} → {deformed_stem} in the data")
