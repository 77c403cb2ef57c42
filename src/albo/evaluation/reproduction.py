"""Reproducing the paper's experiments: the plan of a run, data selection and orchestration.

A :class:`Plan` says what one run computes (shapes, strengths, eigenpairs, limits on the
real pairs); :data:`PLANS` holds the named plans (``"full"``, ``"quick"``) that ``albo
reproduce`` offers. :func:`run_reproduction` runs every experiment of a plan on a data
folder (:func:`albo.datasets.discover`), renders the figures and curves and writes
``report.md`` (:func:`albo.report.write_report`).

Extending: a new plan is one more :class:`Plan` value (``dataclasses.replace`` of an
existing one) added to :data:`PLANS`; real pairs of a new dataset enter Fig. 7 middle/right
as soon as :func:`albo.datasets.discover` returns them, and ``Plan.real_datasets`` limits
a run to some datasets.
"""

from __future__ import annotations

import re
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from functools import partial
from pathlib import Path
from types import MappingProxyType
from typing import Any

from albo import __version__
from albo.evaluation import experiments as ex

__all__ = [
    "BUNDLED",
    "COLORS",
    "FULL",
    "NOTES",
    "PLANS",
    "QUICK",
    "SENSITIVITY_MAX_VERTICES",
    "Plan",
    "PoseScores",
    "find_shape",
    "pose_pair",
    "render_figure",
    "run_reproduction",
    "dropped_notes",
    "real_selection",
    "run_sensitivity",
    "select_real",
    "write_hit_ratio_outputs",
    "write_repeatability_outputs",
]


COLORS = {"LB": "tab:blue", ex.ALB.label: "tab:green", ex.KIM.label: "tab:red"}
"""Fig. 7 right colours of the paper: ALB green, Kim red, LB blue."""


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
        Datasets (``DatasetEntry.dataset``) whose pairs enter Fig. 7 middle/right (None =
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


def render_figure(panels: ex.Panels, out: Path) -> Path:
    """Render a :class:`~albo.evaluation.experiments.Panels` figure to ``out/<name>.png``."""
    from albo import viz

    return viz.render_panels(
        panels.meshes,
        panels.fields,
        out / f"{panels.name}.png",
        panels.titles,
        kind=panels.kind,
        cmap=panels.cmap,
        clim=panels.clim,
        bar_title=panels.bar_title,
    )


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")


def write_hit_ratio_outputs(hit: dict[str, Any], out: Path) -> list[tuple[str, Path]]:
    """Fig. 7 left: PNG plot and CSV of the hit-ratio curves (in %)."""
    from albo import viz
    from albo.report import write_curve_csv

    curves = {name: 100 * curve for name, curve in hit["curves"].items()}
    write_curve_csv(out / "fig7_hit_ratio.csv", "fraction", hit["fractions"], curves)
    colors = {"isotropic HKS": "tab:red"}
    anisotropic = [name for name in curves if name != "isotropic HKS"]
    for position, name in enumerate(anisotropic):  # the paper's blue (α = 1) to green (α = 20)
        share = position / max(len(anisotropic) - 1, 1)
        colors[name] = (0.0, 0.6 * share, 1.0 - share)
    png = viz.plot_curves(
        hit["fractions"],
        curves,
        out / "fig7_hit_ratio.png",
        "% of the deformed shape's points",
        "hit ratio (%)",
        f"Fig. 7 left: {hit['null']} → {hit['deformed']}",
        colors=colors,
        percent_x=True,
    )
    return [("Fig. 7 left: hit ratio, isotropic (red) vs anisotropic HKS", png)]


def write_repeatability_outputs(rep: dict[str, Any], out: Path) -> list[tuple[str, Path]]:
    """Fig. 7 middle (ALB per type) and right (average per operator): PNGs and CSVs."""
    from albo import viz
    from albo.report import write_curve_csv

    thresholds = rep["thresholds"]
    for name, row in rep["rows"].items():
        write_curve_csv(
            out / f"fig7_repeatability_{_slug(name)}.csv", "overlap", thresholds, row["curves"]
        )
    plots = []
    alb_curves = {name: row["curves"][ex.ALB.label] for name, row in rep["rows"].items()}
    write_curve_csv(out / "fig7_middle_alb_per_type.csv", "overlap", thresholds, alb_curves)
    png = viz.plot_curves(
        thresholds,
        alb_curves,
        out / "fig7_middle_alb_per_type.png",
        "overlap",
        "repeatability (%)",
        f"Fig. 7 middle: MSER repeatability, {ex.ALB.label}, per deformation type",
        dashed=[name for name, row in rep["rows"].items() if row["synthetic"]],
    )
    plots.append(("Fig. 7 middle: ALB α=10 repeatability per deformation type", png))
    for group, curves in rep["average"].items():
        stem = f"fig7_right_average_{group}"
        write_curve_csv(out / f"{stem}.csv", "overlap", thresholds, curves)
        label = "real shapes" if group == "real" else "SYNTHETIC deformations"
        png = viz.plot_curves(
            thresholds,
            curves,
            out / f"{stem}.png",
            "overlap",
            "repeatability (%)",
            f"Fig. 7 right: average over {label}",
            colors=COLORS,
        )
        plots.append((f"Fig. 7 right: repeatability averaged over {label}", png))
    return plots


def real_selection(entries: Sequence[Any], plan: Plan) -> tuple[list[Any], list[tuple[Any, str]]]:
    """Real pairs of Fig. 7 middle/right under the plan's limits, and those left out.

    Returns
    -------
    chosen : list
        The entries used, in the order given.
    dropped : list of (entry, str)
        Every other entry with the reason, e.g. ``"25,010 vertices, above the plan's
        20,000"``, for the report.
    """
    from albo.datasets import off_vertex_count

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


def select_real(entries: Sequence[Any], plan: Plan) -> list[Any]:
    """Real pairs of Fig. 7 middle/right under the plan's size and strength limits."""
    return real_selection(entries, plan)[0]


def dropped_notes(dropped: Sequence[tuple[Any, str]]) -> list[str]:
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


def find_shape(entries: Sequence[Any], stem: str) -> Any:
    """The mesh with file stem ``stem`` among the discovered pairs, else a bundled sample."""
    from albo.datasets import sample
    from albo.io import load_repaired

    for entry in entries:
        for path in (entry.null_path, entry.deformed_path):
            if path.stem == stem:
                return load_repaired(path).mesh
    if stem in BUNDLED:
        return sample(BUNDLED[stem])
    raise FileNotFoundError(f"shape {stem!r} is not in the data folder")


def pose_pair(entries: Sequence[Any], null_stem: str, deformed_stem: str) -> ex.DeformationPair:
    """The ground-truth pair ``null_stem`` → ``deformed_stem`` among the discovered pairs."""
    for entry in entries:
        if entry.null_path.stem == null_stem and entry.deformed_path.stem == deformed_stem:
            return ex.load_pair(entry)
    raise FileNotFoundError(f"no ground-truth pair {null_stem} → {deformed_stem} in the data")


def _hit_scores(hit: dict[str, Any], row: str, kind: str) -> Any:
    """The per-pair scores of one :func:`~albo.evaluation.experiments.fig7_hit_ratio` run."""
    from albo.evaluation.claims import PairScores

    return PairScores(hit["deformed"], row, kind, False, hit["scores"])


def _plan_hit_ratio(
    pair: ex.DeformationPair, cache: ex.SpectrumCache, plan: Plan, *, progress: bool = False
) -> dict[str, Any]:
    """Fig. 7 left's hit ratio of one pair with the plan's α values, samples and seed."""
    return ex.fig7_hit_ratio(
        pair.null,
        pair.deformed,
        pair.labels,
        cache,
        alphas=plan.hks_alphas,
        n_samples=plan.hit_samples,
        seed=plan.seed,
        progress=progress,
    )


def _partial_hit_scores(
    real: Sequence[Any], cache: ex.SpectrumCache, plan: Plan, *, progress: bool
) -> list[Any]:
    """Fig. 7 left's hit ratio on the real pairs of the plan's ``hit_kinds``."""
    from tqdm.auto import tqdm

    chosen = [entry for entry in real if entry.kind in plan.hit_kinds]
    scores = []
    for entry in tqdm(
        chosen,
        desc="Fig. 7 left, partial shapes",
        file=sys.stderr,
        leave=False,
        disable=None if progress else True,
    ):
        pair = ex.load_pair(entry)
        hit = _plan_hit_ratio(pair, cache, plan)
        scores.append(_hit_scores(hit, pair.row, pair.kind))
        cache.forget(pair.deformed)
    return scores


class PoseScores:
    """Collects the Fig. 1 / Fig. 4 measures of the near-isometric real pairs of a run.

    Called by :func:`~albo.evaluation.experiments.fig7_repeatability` on every pair, while
    the pair's spectra are still cached.
    """

    def __init__(self, cache: ex.SpectrumCache, plan: Plan) -> None:
        self.cache, self.plan = cache, plan
        self.fig1: list[Any] = []
        self.fig4: list[Any] = []
        #: report notes: the pairs Fig. 1 was not measured on, and why
        self.skipped: list[str] = []

    def __call__(self, pair: ex.DeformationPair) -> None:
        """Measure Figs. 1 and 4 on ``pair`` if it is a near-isometric real pair."""
        from albo.evaluation.claims import ISOMETRIC_KINDS, PairScores

        if pair.synthetic or pair.kind not in ISOMETRIC_KINDS:
            return
        size = max(pair.null.n_vertices, pair.deformed.n_vertices)
        scores = ex.pose_scores(
            pair,
            self.cache,
            k=self.plan.k_regions,
            consensus=size <= self.plan.consensus_max_vertices,
            seed=self.plan.seed,
        )
        name = pair.deformed.name
        self.fig4.append(PairScores(name, pair.row, pair.kind, False, scores["fig4"]))
        if "fig1" in scores:
            self.fig1.append(PairScores(name, pair.row, pair.kind, False, scores["fig1"]))
        else:
            self.skipped.append(
                f"Fig. 1 (consensus) not measured on {pair.null.name} → {name}: {size:,} "
                f"vertices, above the plan's {self.plan.consensus_max_vertices:,}"
            )


class _Stages:
    """The run's stages: a progress bar, and missing shapes recorded instead of fatal."""

    def __init__(self, total: int, *, progress: bool) -> None:
        from tqdm.auto import tqdm

        self.bar = tqdm(
            total=total,
            desc="albo reproduce",
            unit="stage",
            file=sys.stderr,
            disable=None if progress else True,  # None: no bar when stderr is not a terminal
        )
        self.skipped: list[str] = []

    def __enter__(self) -> _Stages:
        return self

    def __exit__(self, *exc_info: object) -> None:
        # closed also when an error ends the run, so that its message gets a line of its own
        self.bar.close()

    def run(self, name: str, work: Callable[[], Any]) -> Any:
        """Run one stage; None (and a note) when the data lack a shape it needs."""
        self.bar.set_postfix_str(name)
        try:
            return work()
        except FileNotFoundError as exc:
            self.skipped.append(f"{name} skipped: {exc}.")
            return None
        finally:
            self.bar.update()


def run_reproduction(data: str | None, out: Path, plan: Plan, *, progress: bool = True) -> Path:
    """Run every experiment of ``plan`` on the data under ``data`` and write the outputs.

    Experiments whose shapes are not in the data folder are skipped and named in the
    report (horse0 and wolf0 fall back to the bundled copies).

    Parameters
    ----------
    data : str or None
        Data folder (see :func:`albo.datasets.data_root`).
    out : Path
        Output folder.
    plan : Plan
    progress : bool, default True
        Progress bars on stderr when it is a terminal (``albo reproduce --quiet``: none).

    Returns
    -------
    Path
        The ``report.md`` written.
    """
    from albo.datasets import data_root, discover
    from albo.evaluation.claims import (
        FIG1_CLAIM,
        FIG4_CLAIM,
        HIT_RATIO_CLAIM,
        hit_ratio_decisions,
        pose_decisions,
        repeatability_decisions,
    )
    from albo.evaluation.deformations import KINDS
    from albo.report import write_report

    start = time.perf_counter()
    root = data_root(data)
    entries = discover(root)
    out.mkdir(parents=True, exist_ok=True)
    cache = ex.SpectrumCache(plan.k)
    # stages: hit ratio, poses, five figures, repeatability
    with _Stages(total=8, progress=progress) as stages:

        def hit_ratio() -> dict[str, Any]:
            return _plan_hit_ratio(
                pose_pair(entries, *plan.hit_poses), cache, plan, progress=progress
            )

        hit = stages.run("Fig. 7 left", hit_ratio)
        real, dropped = real_selection(entries, plan)
        hit_pairs = [] if hit is None else [_hit_scores(hit, "pose (TOSCA)", "pose")]
        hit_pairs += _partial_hit_scores(real, cache, plan, progress=progress)
        horse = find_shape(entries, plan.horse)
        poses = stages.run("loading poses", lambda: pose_pair(entries, *plan.figure_poses))
        figure_work = [
            (
                "Fig. 2",
                lambda: ex.fig2_curvature(
                    [find_shape(entries, s) for s in plan.curvature_shapes], cache
                ),
            ),
            ("Fig. 3", lambda: ex.fig3_heat(horse, cache)),
            ("Fig. 6", lambda: ex.fig6_mser(horse, cache, k=plan.k_regions)),
        ]
        if poses is not None:
            figure_work += [
                (
                    "Fig. 4",
                    lambda: ex.fig4_eigenfunction(poses.null, poses.deformed, cache, poses.labels),
                ),
                (
                    "Fig. 1",
                    lambda: ex.fig1_consensus(
                        poses.null, poses.deformed, poses.labels, cache, seed=plan.seed
                    ),
                ),
            ]
        stages.bar.total = stages.bar.n + len(figure_work) + 1
        figures = []
        for name, work in figure_work:
            panels = stages.run(name, work)
            if panels is not None:
                figures.append((panels, render_figure(panels, out)))

        kinds = KINDS if plan.synthetic_kinds is None else plan.synthetic_kinds
        synthetic_null = find_shape(entries, plan.synthetic_null)

        def pairs():
            for entry in real:
                yield ex.load_pair(entry)
            yield from ex.synthetic_pairs(
                synthetic_null, plan.synthetic_kinds, plan.synthetic_strengths, plan.seed
            )

        poses_measured = PoseScores(cache, plan)
        rep = stages.run(
            "Fig. 7 middle/right",
            lambda: ex.fig7_repeatability(
                pairs(),
                cache,
                progress=progress,
                total=len(real) + len(kinds) * len(plan.synthetic_strengths),
                detector=partial(ex.detect_regions, k=plan.k_regions),
                on_pair=poses_measured,
            ),
        )
    claims = []
    if rep is not None:
        claims += repeatability_decisions(rep["pairs"])
    claims += hit_ratio_decisions(hit_pairs) if hit_pairs else []
    claims += pose_decisions(poses_measured.fig1, poses_measured.fig4)
    undecided = [
        f"claim not decided, no near-isometric real pair measured: {claim}"
        for claim, measured in (
            (FIG1_CLAIM, poses_measured.fig1),
            (FIG4_CLAIM, poses_measured.fig4),
        )
        if not measured
    ]
    if not hit_pairs:
        undecided.append(f"claim not decided, no hit-ratio pair measured: {HIT_RATIO_CLAIM}")
    plots = []
    if hit is not None:
        plots += write_hit_ratio_outputs(hit, out)
    if rep is not None and rep["rows"]:
        plots += write_repeatability_outputs(rep, out)
    minutes = (time.perf_counter() - start) / 60
    run_info = {
        "mode": "QUICK (reduced run: fewer shapes and strengths)" if plan.quick else "full",
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "albo": __version__,
        "data": str(root),
        "eigenpairs": f"k = {plan.k} (figures, HKS), {plan.k_regions} (MSER)",
        "real pairs in Fig. 7 middle/right": (
            f"{len(real)} (shapes up to {plan.max_vertices} vertices)"
        ),
        "synthetic deformations": (
            f"generated from {synthetic_null.name}, strengths "
            f"{', '.join(map(str, plan.synthetic_strengths))}, seed {plan.seed}"
        ),
        "wall time": f"{minutes:.1f} min ({cache.eigen_count} eigendecompositions, "
        f"{cache.eigen_seconds / 60:.1f} min)",
    }
    report = write_report(
        out / "report.md",
        "albo reproduce: Andreux et al. (2014) on real shapes",
        run_info,
        figures=figures,
        plots=plots,
        repeatability=rep,
        hit=hit,
        notes=[
            *stages.skipped,
            *dropped_notes(dropped),
            *poses_measured.skipped,
            *undecided,
            *NOTES,
        ],
        claims=claims,
        hit_pairs=hit_pairs,
    )
    from albo.viz.report_page import write_report_html

    write_report_html(report, figures)  # the same report with a 3D viewer per figure
    return report


NOTES = (
    "Operators: LB = cotangent Laplacian with Voronoi mass; ALB = anisotropic Laplace-Beltrami "
    "operator with ψ(κ) = 1/(1+α|κ|), curvature made dimensionless by the mean edge length, "
    "'own' pairing unless stated; Kim = edge-reweighted Laplacian (Kim et al. 2013) with the "
    "same tensor. Curvature: normal-cycle estimate.",
    "MSER: vertex-weighted component tree of the autodiffusivity h_t(x, x) at the default time "
    "of albo.regions.diffusion_mser, both polarities, default filters.",
    "Repeatability per row pools the best overlaps (Eq. 18) of all regions of all shapes of "
    "that row; the averages are means of the rows' curves.",
    "Synthetic rows are SHREC'10-style deformations generated by albo.evaluation.deformations "
    "from a null shape with exact ground truth; they are not the SHREC'10 data, whose "
    "non-isometry shapes are not available here.",
    "Fig. 3 time: the paper's t = 3·10⁻³ assumes unit area; the run uses t · area.",
)


SENSITIVITY_MAX_VERTICES = 20_000
"""Largest shape of the pairs of ``albo reproduce --sensitivity``."""


def run_sensitivity(
    data: str | None,
    out: Path,
    *,
    settings: Sequence[Any] | None = None,
    alphas: Sequence[float] | None = None,
    progress: bool = True,
) -> Path:
    """The MSER-settings grid of :mod:`albo.evaluation.sensitivity` on the real pairs.

    Pairs: every real non-isometric pair (deformation type not in
    :data:`albo.evaluation.claims.ISOMETRIC_KINDS`) with shapes up to
    :data:`SENSITIVITY_MAX_VERTICES` vertices.

    Parameters
    ----------
    data : str or None
        Data folder (see :func:`albo.datasets.data_root`).
    out : Path
        Output folder (``sensitivity.md``, ``sensitivity.csv``).
    settings : sequence of MserSetting, optional
        Default :func:`albo.evaluation.sensitivity.grid_settings` ().
    alphas : sequence of float, optional
        Default :data:`albo.evaluation.sensitivity.ALPHAS`.
    progress : bool, default True
        Progress bars on stderr when it is a terminal (``albo reproduce --quiet``: none).

    Returns
    -------
    Path
        The ``sensitivity.md`` written.
    """
    from albo.datasets import data_root, discover, off_vertex_count
    from albo.evaluation import sensitivity
    from albo.evaluation.claims import ISOMETRIC_KINDS, REPEATABILITY_MARGIN
    from albo.report import sensitivity_section, write_sensitivity_csv

    start = time.perf_counter()
    root = data_root(data)
    entries = [
        entry
        for entry in discover(root)
        if entry.kind not in ISOMETRIC_KINDS
        and max(off_vertex_count(entry.null_path), off_vertex_count(entry.deformed_path))
        <= SENSITIVITY_MAX_VERTICES
    ]
    if not entries:
        raise FileNotFoundError(
            f"no real non-isometric pair up to {SENSITIVITY_MAX_VERTICES} vertices under {root}"
        )
    settings = sensitivity.grid_settings() if settings is None else settings
    cache = ex.SpectrumCache(max(s.k for s in settings))
    grid = sensitivity.repeatability_grid(
        (ex.load_pair(entry) for entry in entries),
        cache,
        settings,
        alphas=sensitivity.ALPHAS if alphas is None else alphas,
        progress=progress,
        total=len(entries),
    )
    out.mkdir(parents=True, exist_ok=True)
    write_sensitivity_csv(out / "sensitivity.csv", grid)
    rows = list(dict.fromkeys(grid["rows"]))
    scopes = {"all these pairs": None} | {row: [row] for row in rows}
    minutes = (time.perf_counter() - start) / 60
    lines = [
        "# albo reproduce --sensitivity: the repeatability comparison over MSER settings",
        "",
        f"- **date**: {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')}",
        f"- **albo**: {__version__}",
        f"- **data**: {root}",
        f"- **pairs**: {len(entries)} real non-isometric pairs up to "
        f"{SENSITIVITY_MAX_VERTICES} vertices ({', '.join(rows)})",
        f"- **wall time**: {minutes:.1f} min ({cache.eigen_count} eigendecompositions)",
        "",
        *sensitivity_section(grid, scopes, REPEATABILITY_MARGIN),
    ]
    path = out / "sensitivity.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
