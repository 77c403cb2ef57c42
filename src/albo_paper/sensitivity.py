"""Sensitivity of the repeatability comparison (§3.1, Fig. 7) to the MSER settings.

The paper gives no MSER settings, so a verdict on its repeatability claim could be an
artifact of albo's defaults. :func:`repeatability_grid` reruns the comparison of LB with
the anisotropic operators over a small grid a reader would try:

- diffusion time: albo's default (``4 ln 10 / sqrt(λ₁ λ_k)``, see
  :func:`albo.regions.diffusion_mser`) and ``t = c / λ_k`` for c in :data:`TIME_FACTORS`
  (λ_k the largest of the k eigenvalues used, so c sets the finest scale kept);
- vertex-weighted (autodiffusivity) and edge-weighted (diffusion distance) trees;
- k ∈ :data:`EIGENPAIRS` eigenpairs;
- α ∈ :data:`ALPHAS` for ALB and Kim et al.

Every cell gives one repeatability value per pair (at overlap :data:`OVERLAP`), from which
:func:`grid_comparisons` decides the claim per cell with
:func:`albo.evaluation.statistics.compare`. Nothing here picks a "best" cell.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from tqdm.auto import tqdm

from albo.evaluation.protocols import best_overlaps, repeatability_curve
from albo.evaluation.statistics import Comparison, compare
from albo.mesh import Mesh
from albo.pairs import ShapePair
from albo.regions import diffusion_mser
from albo_paper.spectra import LB, OperatorSpec, SpectrumCache

__all__ = [
    "ALPHAS",
    "EIGENPAIRS",
    "OVERLAP",
    "TIME_FACTORS",
    "WEIGHTINGS",
    "Grid",
    "MserSetting",
    "grid_comparisons",
    "grid_settings",
    "repeatability_grid",
]

TIME_FACTORS: tuple[float | None, ...] = (None, 10.0, 30.0, 100.0)
"""c of t = c / λ_k; None is albo's default time."""
WEIGHTINGS: tuple[str, ...] = ("vertex", "edge")
EIGENPAIRS: tuple[int, ...] = (50, 100)
ALPHAS: tuple[float, ...] = (5.0, 10.0, 20.0)
OVERLAP = 0.5
"""Overlap level ν at which repeatability is compared (as in the report's verdict)."""


@dataclass(frozen=True)
class MserSetting:
    """One choice of the MSER settings the paper leaves open.

    Attributes
    ----------
    time_factor : float or None
        c of t = c / λ_k (λ_k the largest eigenvalue used); None = albo's default time.
    weighting : {"vertex", "edge"}
    k : int
        Eigenpairs of the diffusion.
    """

    time_factor: float | None
    weighting: str
    k: int

    @property
    def label(self) -> str:
        """E.g. ``"t default, vertex, k=50"`` or ``"t = 30/λ_k, edge, k=100"``."""
        time = "t default" if self.time_factor is None else f"t = {self.time_factor:g}/λ_k"
        return f"{time}, {self.weighting}, k={self.k}"

    def detect(
        self, mesh: Mesh, cache: SpectrumCache, spec: OperatorSpec
    ) -> tuple[np.ndarray, ...]:
        """Regions (vertex index arrays) of ``mesh`` under operator ``spec``."""
        spectrum = cache.spectrum(mesh, spec, self.k)
        t = None if self.time_factor is None else self.time_factor / float(spectrum.values[-1])
        mass = cache.operator(mesh, spec).mass
        return diffusion_mser(spectrum, mesh, t=t, weighting=self.weighting, areas=mass).regions


def grid_settings(
    time_factors: Sequence[float | None] = TIME_FACTORS,
    weightings: Sequence[str] = WEIGHTINGS,
    eigenpairs: Sequence[int] = EIGENPAIRS,
) -> list[MserSetting]:
    """Every combination of the given times, weightings and eigenpair counts."""
    return [
        MserSetting(factor, weighting, int(k))
        for factor, weighting, k in itertools.product(time_factors, weightings, eigenpairs)
    ]


@dataclass(frozen=True, eq=False)
class Grid:
    """Repeatability at one overlap level, per pair, for every setting and operator.

    Attributes
    ----------
    rows : tuple of str
        Table row of each pair.
    names : tuple of str
        Deformed shape of each pair.
    operators : tuple of str
        Operator labels (LB first).
    settings : tuple of MserSetting
    overlap : float
        Overlap level ν.
    values : mapping of (MserSetting, str) to ndarray, shape (n_pairs,)
        Repeatability in % of each pair.
    """

    rows: tuple[str, ...]
    names: tuple[str, ...]
    operators: tuple[str, ...]
    settings: tuple[MserSetting, ...]
    overlap: float
    values: Mapping[tuple[MserSetting, str], np.ndarray]


def repeatability_grid(
    pairs: Iterable[ShapePair],
    cache: SpectrumCache,
    settings: Sequence[MserSetting],
    *,
    alphas: Sequence[float] = ALPHAS,
    overlap: float = OVERLAP,
    progress: bool = False,
    total: int | None = None,
) -> Grid:
    """Repeatability at one overlap level, per pair, for every setting and operator.

    Parameters
    ----------
    pairs : iterable of ShapePair
    cache : SpectrumCache
        Its ``k`` must be at least the largest ``setting.k`` (spectra are truncated for
        smaller k); deformed shapes are dropped from it after use.
    settings : sequence of MserSetting
    alphas : sequence of float
        α of the ALB and Kim operators (LB is always included).
    overlap : float
        Overlap level ν.
    progress : bool
        Show a progress bar on stderr when it is a terminal.
    total : int, optional
        Number of pairs, for the progress bar.

    Returns
    -------
    Grid
    """
    if max(s.k for s in settings) > cache.k:
        raise ValueError(
            f"the cache computes {cache.k} eigenpairs; the grid needs up to "
            f"{max(s.k for s in settings)}: use SpectrumCache(k=...) with more"
        )
    specs = [LB] + [OperatorSpec(kind, float(a)) for a in alphas for kind in ("alb", "kim")]
    levels = np.array([overlap], dtype=np.float64)
    values: dict[tuple[MserSetting, str], list[float]] = {
        (s, spec.label): [] for s in settings for spec in specs
    }
    null_regions: dict[tuple[str, OperatorSpec, MserSetting], tuple[np.ndarray, ...]] = {}
    rows, names = [], []
    for pair in tqdm(pairs, desc="sensitivity", total=total, disable=None if progress else True):
        rows.append(pair.row)
        names.append(pair.deformed.name)
        null_key = cache.key(pair.null)
        for spec in specs:
            mass = cache.operator(pair.deformed, spec).mass
            for setting in settings:
                key = (null_key, spec, setting)
                if key not in null_regions:
                    null_regions[key] = setting.detect(pair.null, cache, spec)
                regions = setting.detect(pair.deformed, cache, spec)
                best = best_overlaps(null_regions[key], regions, pair.truth, mass)
                values[setting, spec.label].append(float(repeatability_curve(best, levels)[0]))
        cache.forget(pair.deformed)
    return Grid(
        rows=tuple(rows),
        names=tuple(names),
        operators=tuple(spec.label for spec in specs),
        settings=tuple(settings),
        overlap=overlap,
        values={key: np.asarray(v, dtype=np.float64) for key, v in values.items()},
    )


def grid_comparisons(
    grid: Grid, margin: float, *, rows: Sequence[str] | None = None
) -> dict[tuple[MserSetting, str], Comparison]:
    """Each anisotropic operator against LB in every cell of the grid.

    Parameters
    ----------
    grid : Grid
        :func:`repeatability_grid` output.
    margin : float
        The paper's margin in percentage points (superiority claim).
    rows : sequence of str, optional
        Only the pairs of these table rows (default: every pair).

    Returns
    -------
    dict
        {(setting, operator label): Comparison of that operator − LB over the pairs}.
    """
    chosen = np.array([rows is None or row in rows for row in grid.rows], dtype=bool)
    if not chosen.any():
        raise ValueError(f"no pair of the grid belongs to the rows {list(rows or [])}")
    comparisons = {}
    for setting in grid.settings:
        control = grid.values[setting, LB.label][chosen]
        for label in grid.operators:
            if label == LB.label:
                continue
            treatment = grid.values[setting, label][chosen]
            comparisons[setting, label] = compare(treatment, control, margin)
    return comparisons
