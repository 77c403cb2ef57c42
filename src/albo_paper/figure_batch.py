"""The qualitative figures of ``albo reproduce`` as ``albo.batch`` tasks, stored between runs.

Three groups of figures, one task each, whose shapes share spectra: Fig. 2 on the plan's
curvature shapes, Figs. 3 and 6 on its horse, Figs. 4 and 1 on its two poses. A task's
input is the group's first shape; its step, ``paper_figures`` (registered here), names the
other shapes with their SHA-256 and the settings, so its content key follows every input.
The stored arrays keep the figures' fields and numbers exactly, and the group's meshes as
the step read them (repaired), so rendering needs no file read again.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from albo.batch import STEP_KINDS, Step, StepKind, file_sha256, plan, register_step
from albo.datasets import PairFiles
from albo.mesh import Mesh
from albo_paper.figures import (
    Panels,
    fig1_consensus,
    fig2_curvature,
    fig3_heat,
    fig4_eigenfunction,
    fig6_mser,
)
from albo_paper.pair_batch import Batch
from albo_paper.plan import load_shape
from albo_paper.spectra import SpectrumCache

__all__ = ["FIGURE_STEP", "FigureGroup", "compute_figures", "figure_arrays", "figure_batch"]

Shape = tuple[Path, bool]
"""A shape's file and whether it is loaded with repair (:func:`albo_paper.plan.load_shape`)."""


def _pose_files(pose: dict[str, Any], path: str) -> PairFiles:
    truth = pose["truth"]
    return PairFiles(
        pose["dataset"],
        pose["shape_class"],
        Path(path).stem,
        Path(pose["null"]),
        Path(path),
        pose["kind"],
        pose["strength"],
        None if truth is None else Path(truth),
    )


def compute_figures(
    path: str,
    *,
    group: str,
    repair: bool,
    others: list[list[Any]],
    pose: dict[str, Any] | None,
    k: int,
    k_regions: int,
    seed: int,
) -> tuple[list[Mesh], tuple[Panels, ...]]:
    """The batch step: the figures of one group, with a spectrum cache of their own.

    Parameters
    ----------
    path : str
        The group's first shape (the task's input).
    group : {"curvature", "horse", "poses"}
        Fig. 2; Figs. 3 and 6; Figs. 4 and 1 (``pose`` given).
    repair : bool
        How the input is loaded (:func:`albo_paper.plan.load_shape`).
    others : list of [path, repair, sha256]
        Fig. 2's further shapes.
    pose : dict or None
        The poses' :class:`~albo.datasets.PairFiles` fields (``null``, ``truth``, ...),
        the input being the deformed pose.
    k, k_regions, seed
        The plan's eigenpairs (figures; MSER) and seed.

    Returns
    -------
    meshes : list of Mesh
        The group's shapes (panels refer to them by position).
    figures : tuple of Panels
    """
    cache = SpectrumCache(k)
    if pose is not None:
        pair = _pose_files(pose, path).load()
        return [pair.null, pair.deformed], (
            fig4_eigenfunction(pair.null, pair.deformed, cache, pair.truth),
            fig1_consensus(pair.null, pair.deformed, pair.truth, cache, seed=seed),
        )
    meshes = [load_shape(Path(p), r) for p, r, _ in [[path, repair, ""], *others]]
    if group == "curvature":
        return meshes, (fig2_curvature(meshes, cache),)
    return meshes, (fig3_heat(meshes[0], cache), fig6_mser(meshes[0], cache, k=k_regions))


def figure_arrays(name: str, result: tuple[list[Mesh], tuple[Panels, ...]]) -> dict:
    """The figures' fields, numbers and texts as arrays (``name`` unused)."""
    meshes, figures = result
    arrays: dict[str, np.ndarray] = {
        "n_figures": np.array(len(figures)),
        "mesh_names": np.array([mesh.name for mesh in meshes], dtype=str),
    }
    for j, mesh in enumerate(meshes):
        arrays[f"mesh{j}_vertices"], arrays[f"mesh{j}_faces"] = mesh.vertices, mesh.faces
    for i, panels in enumerate(figures):
        prefix = f"fig{i}_"
        arrays[prefix + "text"] = np.array([panels.name, panels.caption, panels.kind, panels.cmap])
        arrays[prefix + "titles"] = np.array(panels.titles)
        arrays[prefix + "meshes"] = np.array(
            [next(j for j, m in enumerate(meshes) if m is mesh) for mesh in panels.meshes]
        )
        if panels.clim is not None:
            arrays[prefix + "clim"] = np.array(
                [(np.nan, np.nan) if c is None else c for c in panels.clim], dtype=np.float64
            )
        arrays[prefix + "number_names"] = np.array(list(panels.numbers), dtype=str)
        arrays[prefix + "number_values"] = np.array(list(panels.numbers.values()), dtype=float)
        arrays |= {f"{prefix}field{j}": field for j, field in enumerate(panels.fields)}
    return arrays


FIGURE_STEP = STEP_KINDS.get("paper_figures") or register_step(
    # revision 1: the task stores its meshes (a cache of older code lacks them)
    StepKind("paper_figures", "path", compute_figures, arrays=figure_arrays, revision=1)
)
"""The batch step of one group of figures."""


def _panels(arrays: dict[str, np.ndarray], i: int, meshes: Sequence[Mesh]) -> Panels:
    prefix = f"fig{i}_"
    name, caption, kind, cmap = (str(x) for x in arrays[prefix + "text"])
    clim = None
    if prefix + "clim" in arrays:
        clim = [
            None if np.isnan(lo) else (float(lo), float(hi)) for lo, hi in arrays[prefix + "clim"]
        ]
    fields = [arrays[f"{prefix}field{j}"] for j in range(len(arrays[prefix + "titles"]))]
    numbers = dict(
        zip(
            (str(x) for x in arrays[prefix + "number_names"]),
            map(float, arrays[prefix + "number_values"]),
            strict=True,
        )
    )
    return Panels(
        name=name,
        caption=caption,
        meshes=[meshes[int(j)] for j in arrays[prefix + "meshes"]],
        fields=fields,
        titles=[str(x) for x in arrays[prefix + "titles"]],
        kind=kind,
        cmap=cmap,
        clim=clim,
        numbers=numbers,
    )


class FigureGroup:
    """One group of figures: its first shape and the parameters of its step."""

    def __init__(
        self,
        group: str,
        first: Shape,
        *,
        others: Sequence[Shape] = (),
        pose: PairFiles | None = None,
    ) -> None:
        self.group, self.first, self.others, self.pose = group, first, list(others), pose

    def step(self, *, k: int, k_regions: int, seed: int) -> Step:
        """The ``paper_figures`` step of this group."""
        pose = None
        if self.pose is not None:
            truth = self.pose.correspondence_path
            pose = {
                "null": str(self.pose.null_path.resolve()),
                "null_sha256": file_sha256(self.pose.null_path),
                "truth": None if truth is None else str(truth.resolve()),
                "truth_sha256": "" if truth is None else file_sha256(truth),
                "dataset": self.pose.dataset,
                "shape_class": self.pose.shape_class,
                "kind": self.pose.kind,
                "strength": self.pose.strength,
            }
        params = {
            "group": self.group,
            "repair": self.first[1],
            "others": [[str(p.resolve()), r, file_sha256(p)] for p, r in self.others],
            "pose": pose,
            "k": k,
            "k_regions": k_regions,
            "seed": seed,
        }
        return Step("paper_figures", params)


def figure_batch(
    groups: Sequence[FigureGroup], *, k: int, k_regions: int, seed: int
) -> Batch[list[Panels]]:
    """The figures of every group as batch tasks (:func:`albo_paper.pair_batch.run_batches`).

    Parameters
    ----------
    groups : sequence of FigureGroup
    k, k_regions, seed
        The plan's eigenpairs (figures; MSER) and seed.

    Returns
    -------
    Batch of list of Panels
        Decoded in the order of the groups, each group's figures in its own order.
    """
    tasks = [
        task
        for group in groups
        for task in plan([group.first[0]], [group.step(k=k, k_regions=k_regions, seed=seed)])
    ]

    def decode(stored: list[dict[str, np.ndarray]]) -> list[Panels]:
        figures = []
        for arrays in stored:
            meshes = [
                Mesh(arrays[f"mesh{j}_vertices"], arrays[f"mesh{j}_faces"], name=str(name))
                for j, name in enumerate(arrays["mesh_names"])
            ]
            figures += [_panels(arrays, i, meshes) for i in range(int(arrays["n_figures"]))]
        return figures

    return Batch(tasks, decode)
