"""Diffusion-geometric maximally stable components (Litman, Bronstein & Bronstein 2011).

The detector follows VLFeat's image MSER, transplanted to a mesh graph:

1. The *component tree* of a function: every connected component of every sublevel set
   ``{f <= level}`` of the mesh graph, with its area (sum of lumped mass) and its parent
   (the smallest strictly larger component). Vertex-weighted trees use a vertex function f
   (edge level ``max(f_i, f_j)``); edge-weighted trees use a function on the edges directly.
   The tree is the single-linkage dendrogram of a minimum spanning forest of the mesh
   edges (same sublevel components as the full edge set), built without a per-edge
   loop: binary lifting on the rooted forest finds every join's children
   (``_kruskal_children``), one compiled depth-first search a vertex order in which
   every component is contiguous (``_leaf_order``).
2. The *variation* of a component C at level l: ``(area(C_top) - area(C)) / area(C)`` where
   ``C_top`` is the largest ancestor with level ``<= l + delta`` (VLFeat's one-sided form,
   the default), or, with ``stability="two-sided"``, ``(area(C_top) - area(C_bottom)) /
   area(C)`` across ``±delta`` (Matas et al.'s form): ``C_bottom`` is the component at level
   ``l - delta`` on C's main branch, which follows the larger child at every merge (area 0
   if the branch starts above that level).
3. *Maximally stable*: for every node, the node or its parent loses (the parent if the node
   varies strictly less, the node otherwise); the root always loses. What remains are the
   local minima of the variation along each branch.
4. *Filters*: area fraction in ``[min_area, max_area]``, variation ``< max_variation``, and
   duplicate suppression from the largest region down: a region whose nearest kept
   ancestor (the root if there is none) is less than ``min_diversity`` larger, relative
   to the ancestor's area, is dropped in favour of the ancestor.

Levels are compared after rescaling the function linearly to ``[0, 1]``, so ``delta`` is a
fraction of the function's range (VLFeat's default 5 grey levels out of 255 is 0.02).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import (
    breadth_first_order,
    connected_components,
    depth_first_order,
    minimum_spanning_tree,
)

from albo.descriptors import default_times, hks
from albo.mesh import Mesh, MeshLike, as_mesh
from albo.spectrum import Spectrum, eigen

__all__ = [
    "ComponentTree",
    "Regions",
    "component_tree",
    "diffusion_mser",
    "edge_component_tree",
    "mser",
    "resolve_kind",
    "select_stable",
]

Polarity = Literal["min", "max", "both"]
Stability = Literal["one-sided", "two-sided"]
#: The variations :func:`select_stable` measures (see the module docstring, item 2).
STABILITIES: tuple[str, ...] = get_args(Stability)


@dataclass(frozen=True, eq=False)
class ComponentTree:
    """The tree of connected components of all sublevel sets of a function on a graph.

    Node ``i`` is one connected component of ``{level <= level[i]}`` that first appears at
    ``level[i]``; nodes are sorted by level, so every parent comes after its children.

    Attributes
    ----------
    parent : ndarray, shape (N,), int64
        Index of the smallest strictly larger component; roots (one per connected
        component of the graph) point to themselves.
    level : ndarray, shape (N,), float64
        Level at which the component appears, in the units of the input function.
    area : ndarray, shape (N,), float64
        Sum of the vertex areas of the component (mesh units squared).
    size : ndarray, shape (N,), int64
        Number of vertices in the component.
    start : ndarray, shape (N,), int64
        The component's vertices are ``order[start[i] : start[i] + size[i]]``.
    order : ndarray, shape (n,), int64
        A vertex permutation in which every component is a contiguous run.
    """

    parent: np.ndarray
    level: np.ndarray
    area: np.ndarray
    size: np.ndarray
    start: np.ndarray
    order: np.ndarray

    def __len__(self) -> int:
        return len(self.parent)

    def members(self, node: int) -> np.ndarray:
        """Sorted vertex indices of component ``node``, shape (size[node],)."""
        begin = self.start[node]
        return np.sort(self.order[begin : begin + self.size[node]])


@dataclass(frozen=True, eq=False)
class Regions:
    """Maximally stable components of a function on a mesh.

    Attributes
    ----------
    vertices : list of ndarray
        Region ``i`` is the sorted int64 vertex index array ``vertices[i]``; every region is
        a connected set of mesh vertices. Regions may nest and, with both polarities, overlap.
    level : ndarray, shape (r,)
        Level of the function (input units) at which each region is a level-set component.
    area_fraction : ndarray, shape (r,)
        Region area divided by the total mesh area.
    variation : ndarray, shape (r,)
        Relative area change over ``delta`` levels (0 = perfectly stable).
    polarity : ndarray, shape (r,), str
        ``"min"`` for components of sublevel sets ``{f <= level}``, ``"max"`` for
        superlevel sets ``{f >= level}``.
    params : dict
        The detector's parameters (JSON-serializable).
    """

    vertices: list[np.ndarray]
    level: np.ndarray
    area_fraction: np.ndarray
    variation: np.ndarray
    polarity: np.ndarray
    params: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.vertices)


def _vertex_areas(mesh: Mesh, mass: Any) -> np.ndarray:
    """Vertex areas (n,): lumped mass diagonal, a vector, or the mesh's barycentric areas."""
    if mass is None:
        areas = mesh.vertex_areas
        if np.any(areas <= 0):
            raise ValueError(
                f"{int(np.sum(areas <= 0))} vertices have zero area (unreferenced or only in "
                "degenerate faces); load the mesh with repair=True or pass mass="
            )
        return areas
    areas = np.asarray(mass.diagonal() if sp.issparse(mass) else mass, dtype=np.float64)
    if areas.shape != (mesh.n_vertices,):
        raise ValueError(
            f"mass must be an (n, n) matrix or (n,) vector with n = {mesh.n_vertices}, "
            f"got shape {areas.shape}"
        )
    if not np.all(np.isfinite(areas)) or np.any(areas <= 0):
        raise ValueError("vertex areas (mass diagonal) must be finite and positive")
    return areas


def _function_values(values: Any, count: int, what: str) -> np.ndarray:
    """Validate a finite float vector of the given length."""
    values = np.asarray(values, dtype=np.float64)
    if values.shape != (count,):
        raise ValueError(f"{what} must have shape ({count},), got {values.shape}")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{what} contains NaN or infinite values")
    return values


def _rooted(n_vertices: int, heads: np.ndarray, tails: np.ndarray) -> np.ndarray:
    """Which endpoint of every forest edge is the child when each tree is rooted.

    Parameters
    ----------
    n_vertices : int
        Number of vertices n.
    heads, tails : ndarray, shape (m,), int
        Edges of a forest.

    Returns
    -------
    ndarray, shape (m,), bool
        True where ``tails`` is the child (``heads`` its parent), False where ``heads`` is.
    """
    forest = sp.coo_matrix((np.ones(len(heads)), (heads, tails)), shape=(n_vertices,) * 2)
    _, tree_label = connected_components(forest, directed=False)
    _, representative = np.unique(tree_label, return_index=True)
    # One breadth-first search from an extra vertex n joined to one vertex of every tree.
    hub = np.full(len(representative), n_vertices)
    rows = np.concatenate([heads, hub])
    cols = np.concatenate([tails, representative])
    graph = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n_vertices + 1,) * 2)
    _, predecessor = breadth_first_order(
        graph, n_vertices, directed=False, return_predecessors=True
    )
    return predecessor[tails] == heads


def _pointer_jump(pointer: np.ndarray) -> np.ndarray:
    """Follow ``pointer`` to its fixed point from every index (log2 of the chain length)."""
    while True:
        jumped = pointer[pointer]
        if np.array_equal(jumped, pointer):
            return pointer
        pointer = jumped


def _kruskal_children(
    n_vertices: int, heads: np.ndarray, tails: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Children of every join of the binary merge tree of forest edges joined in order.

    Node ids: ``0..n-1`` are the vertices, ``n + t`` the join of edge t; the children of
    join t are the nodes of the components of its endpoints in the forest of edges
    ``< t`` (a component's node is its last join, or its vertex when it has no edge).

    Without a union-find: root every tree, and call *top* of join s the highest vertex
    of its component (climbing from the child end of s through parent edges of rank
    ``<= s``). The components whose top is a vertex r are nested (all contain r), so for
    any rank e the component of r in the edges ``< e`` is the join of largest rank below
    e among those with top r, or r alone if there is none. The child end of edge e is
    the top of its own component below e; the parent end's component has the top reached
    by climbing through ranks ``< e``. Climbs use binary lifting (tables of 2^k-th
    ancestors and the largest rank on the way), the lookups one sort and
    ``searchsorted``: O(m log m) in compiled passes.

    Parameters
    ----------
    n_vertices : int
        Number of graph vertices n.
    heads, tails : ndarray, shape (m,), int
        Endpoints of the forest edges, in joining order (a forest: no edge closes a cycle).

    Returns
    -------
    first, second : ndarray, shape (m,), int64
        Node ids of the two children of every join (the child end's side first).
    """
    n_edges = len(heads)
    rank = np.arange(n_edges)
    tail_is_child = _rooted(n_vertices, heads, tails)
    child = np.where(tail_is_child, tails, heads).astype(np.int64)
    parent = np.where(tail_is_child, heads, tails).astype(np.int64)
    # Tables in int32 (half the memory of int64; n and m are far below 2^31).
    ancestor = np.arange(n_vertices, dtype=np.int32)
    ancestor[child] = parent
    highest = np.full(n_vertices, n_edges, dtype=np.int32)  # parent edge rank; roots: m
    highest[child] = rank
    tables = [(ancestor, highest)]
    while not np.array_equal(jumped := ancestor[ancestor], ancestor):
        highest = np.maximum(highest, highest[ancestor])
        ancestor = jumped
        tables.append((ancestor, highest))

    def climb(start: np.ndarray, below: np.ndarray) -> np.ndarray:
        """Highest ancestor of each start reached through parent edges of rank < below."""
        current = start
        for jump, largest in reversed(tables):
            current = np.where(largest[current] < below, jump[current], current)
        return current.astype(np.int64)

    stride = max(n_edges, 1)
    keys = np.sort(climb(child, rank + 1) * stride + rank)  # (top, rank) of every join

    def latest_join_below(top: np.ndarray, below: np.ndarray) -> np.ndarray:
        """Node of the component of ``top`` in the edges of rank < below."""
        position = np.searchsorted(keys, top * stride + below) - 1
        found = keys[np.maximum(position, 0)]
        exists = (position >= 0) & (found // stride == top)
        return np.where(exists, n_vertices + found % stride, top)

    first = latest_join_below(child, rank)
    second = latest_join_below(climb(parent, rank), rank)
    return first, second


def _leaf_order(
    n_vertices: int, first: np.ndarray, second: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A vertex order in which every node of a binary merge forest is a contiguous run.

    One compiled depth-first search (:func:`scipy.sparse.csgraph.depth_first_order`)
    over the merge forest, its trees chained under extra joins so that every node has
    at most two children; the leaves in pre-order are the order. A node's run starts at
    its first leaf in pre-order and ends at its rightmost leaf, found by pointer jumping
    along the child visited last.

    Parameters
    ----------
    n_vertices : int
        Number of leaves n.
    first, second : ndarray, shape (m,), int64
        Children of the joins (node ``n + t`` is join t), from :func:`_kruskal_children`.

    Returns
    -------
    order : ndarray, shape (n,), int64
        Vertex permutation.
    start : ndarray, shape (n + m,), int64
        Position in ``order`` of the first vertex of every node.
    size : ndarray, shape (n + m,), int64
        Number of vertices of every node.
    """
    n_nodes = n_vertices + len(first)
    has_parent = np.zeros(n_nodes, dtype=bool)
    has_parent[first] = True
    has_parent[second] = True
    roots = np.flatnonzero(~has_parent)
    # Extra join j (node n_nodes + j) joins the chain so far with roots[j + 1].
    chain = n_nodes - 1 + np.arange(len(roots) - 1)
    chain[:1] = roots[0]
    children = np.concatenate(
        [np.stack([first, second], axis=1), np.stack([chain, roots[1:]], axis=1)]
    )
    n_all = n_nodes + len(chain)
    row_start = np.concatenate(
        [np.zeros(n_vertices + 1, dtype=np.int64), 2 * np.arange(1, n_all - n_vertices + 1)]
    )
    graph = sp.csr_matrix(
        (np.ones(children.size), children.ravel(), row_start), shape=(n_all, n_all)
    )
    preorder = depth_first_order(graph, n_all - 1, directed=True, return_predecessors=False)
    is_leaf = preorder < n_vertices
    order = preorder[is_leaf].astype(np.int64)
    leaves_before = np.cumsum(is_leaf) - is_leaf
    start = np.empty(n_all, dtype=np.int64)
    start[preorder] = leaves_before
    visited = np.empty(n_all, dtype=np.int64)
    visited[preorder] = np.arange(n_all)
    last_child = np.arange(n_all)
    later = visited[children[:, 1]] > visited[children[:, 0]]
    last_child[n_vertices:] = np.where(later, children[:, 1], children[:, 0])
    rightmost = _pointer_jump(last_child)
    size = start[rightmost] - start + 1
    return order, start[:n_nodes], size[:n_nodes]


def _merge_tree(
    n: int,
    edges: np.ndarray,
    edge_level: np.ndarray,
    vertex_level: np.ndarray,
    vertex_area: np.ndarray,
) -> ComponentTree:
    """Component tree of a graph whose vertices and edges enter at given levels.

    Requires ``edge_level[e] >= vertex_level`` of both endpoints of e.
    """
    # Kruskal over a minimum spanning forest: the same sublevel components as all edges.
    # The MST is taken on the (positive) ranks of the edge levels, ties sharing a rank.
    unique_levels, rank = np.unique(edge_level, return_inverse=True)
    graph = sp.coo_matrix((rank + 1.0, (edges[:, 0], edges[:, 1])), shape=(n, n)).tocsr()
    forest = minimum_spanning_tree(graph).tocoo()
    forest_order = np.argsort(forest.data, kind="stable")
    merge_level = unique_levels[forest.data[forest_order].astype(np.int64) - 1]

    # Binary merge tree (the single-linkage dendrogram of the forest): nodes 0..n-1 are
    # the vertices, node n+t is the t-th join; every node is a contiguous run of order.
    first, second = _kruskal_children(n, forest.row[forest_order], forest.col[forest_order])
    order, start, size = _leaf_order(n, first, second)
    n_nodes = len(size)
    node_index = np.arange(n_nodes)
    parent = node_index.copy()
    parent[first] = np.arange(n, n_nodes)
    parent[second] = np.arange(n, n_nodes)
    level = np.concatenate([vertex_level, merge_level])

    # Canonical nodes: a node at the same level as its parent is the same level-set
    # component as (part of) the parent; keep only the top node of each such chain.
    same_as_parent = (level == level[parent]) & (parent != node_index)
    top = _pointer_jump(np.where(same_as_parent, parent, node_index))
    canonical = np.flatnonzero(top == node_index)
    canonical = canonical[np.lexsort((size[canonical], level[canonical]))]
    new_index = np.empty(n_nodes, dtype=np.int64)
    new_index[canonical] = np.arange(len(canonical))

    cumulative_area = np.concatenate([[0.0], np.cumsum(vertex_area[order])])
    begin = start[canonical]
    return ComponentTree(
        parent=new_index[top[parent[canonical]]],
        level=level[canonical],
        area=cumulative_area[begin + size[canonical]] - cumulative_area[begin],
        size=size[canonical],
        start=begin,
        order=order,
    )


def component_tree(mesh: MeshLike, f: np.ndarray, mass: Any = None) -> ComponentTree:
    """Vertex-weighted component tree: components of the sublevel sets ``{v : f[v] <= level}``.

    Parameters
    ----------
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        The graph is the mesh's edge graph (n vertices).
    f : array_like, shape (n,)
        Finite vertex function.
    mass : sparse matrix (n, n) or array_like (n,), optional
        Lumped mass (its diagonal gives the vertex areas); default the mesh's barycentric
        vertex areas.

    Returns
    -------
    ComponentTree
        Every distinct connected component of every sublevel set, with areas.
    """
    mesh = as_mesh(mesh)
    f = _function_values(f, mesh.n_vertices, "f")
    edges = mesh.edges
    edge_level = np.maximum(f[edges[:, 0]], f[edges[:, 1]])
    return _merge_tree(mesh.n_vertices, edges, edge_level, f, _vertex_areas(mesh, mass))


def edge_component_tree(mesh: MeshLike, edge_values: np.ndarray, mass: Any = None) -> ComponentTree:
    """Edge-weighted component tree: components of the graphs ``{e : w[e] <= level}``.

    A vertex enters at the smallest value among its edges, so every node with more than
    one vertex is held together by edges at or below its level.

    Parameters
    ----------
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        Its unique edge list ``mesh.edges`` (e, 2) indexes ``edge_values``.
    edge_values : array_like, shape (e,)
        Finite value per mesh edge (e.g. a diffusion distance between its endpoints).
    mass : sparse matrix (n, n) or array_like (n,), optional
        Lumped mass for the vertex areas; default the mesh's barycentric vertex areas.

    Returns
    -------
    ComponentTree
    """
    mesh = as_mesh(mesh)
    edges = mesh.edges
    edge_level = _function_values(edge_values, len(edges), "edge_values")
    vertex_level = np.full(mesh.n_vertices, np.inf)
    np.minimum.at(vertex_level, edges[:, 0], edge_level)
    np.minimum.at(vertex_level, edges[:, 1], edge_level)
    isolated = ~np.isfinite(vertex_level)
    vertex_level[isolated] = edge_level.min() if len(edge_level) else 0.0
    return _merge_tree(mesh.n_vertices, edges, edge_level, vertex_level, _vertex_areas(mesh, mass))


def _farthest_along(pointer: np.ndarray, holds: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """For every node, the farthest node on its ``pointer`` path where ``holds`` still holds.

    Binary lifting: ``pointer`` (N,) maps each node to the next one on its path (a path ends
    at a node pointing to itself), and ``holds(nodes)`` (bool, per node) must hold on a
    prefix of every path, the start included.
    """
    jump = pointer
    tables = [jump]
    for _ in range(max(int(len(pointer)).bit_length(), 1)):
        jump = jump[jump]
        tables.append(jump)
    current = np.arange(len(pointer))
    for jump in reversed(tables):
        candidate = jump[current]
        current = np.where(holds(candidate), candidate, current)
    return current


def _ancestor_within(tree: ComponentTree, limit: np.ndarray) -> np.ndarray:
    """For every node, its highest ancestor (or itself) whose level is ``<= limit[node]``."""
    return _farthest_along(tree.parent, lambda nodes: tree.level[nodes] <= limit)


def _main_branch_below(tree: ComponentTree, limit: np.ndarray) -> np.ndarray:
    """For every node, the node of its main branch alive at level ``limit[node]``, or -1.

    The main branch descends from a node through the larger child (by area; the lower
    index on a tie) at every merge. The node alive at level ``l`` is the highest one on
    that branch whose level is ``<= l``; -1 when the branch's leaf appears above ``l``.
    """
    node = np.arange(len(tree))
    children = np.flatnonzero(tree.parent != node)
    by_parent = children[np.lexsort((children, -tree.area[children], tree.parent[children]))]
    parents, first = np.unique(tree.parent[by_parent], return_index=True)
    larger_child = node.copy()  # leaves point to themselves
    larger_child[parents] = by_parent[first]
    # levels only fall down a branch, so "above the limit" holds on a prefix of it
    lowest_above = _farthest_along(larger_child, lambda nodes: tree.level[nodes] > limit)
    below = larger_child[lowest_above]
    return np.where(below == lowest_above, -1, below)


def select_stable(
    tree: ComponentTree,
    delta: float,
    min_area: float = 0.0,
    max_area: float = 0.75,
    max_variation: float = 0.25,
    min_diversity: float = 0.2,
    total_area: float | None = None,
    stability: Stability = "one-sided",
) -> tuple[np.ndarray, np.ndarray]:
    """Maximally stable nodes of a component tree (VLFeat's selection and filters).

    Parameters
    ----------
    tree : ComponentTree
        Levels in any units; ``delta`` is in the same units.
    delta : float
        Level step for the variation ``(area(top) - area) / area``, where ``top`` is the
        largest ancestor with level ``<= level + delta``.
    min_area, max_area : float
        Bounds on the area fraction (of ``total_area``) of a kept region.
    max_variation : float
        Regions with variation ``>= max_variation`` are dropped.
    min_diversity : float
        Duplicate suppression, largest regions first: a region whose nearest kept
        ancestor (the root if none) has ``(area(ancestor) - area) / area(ancestor) <
        min_diversity`` is dropped.
    total_area : float, optional
        Area the fractions refer to; default the summed area of the tree's roots.
    stability : {"one-sided", "two-sided"}, default "one-sided"
        ``"one-sided"``: VLFeat's variation above. ``"two-sided"``: ``(area(top) -
        area(bottom)) / area`` with ``bottom`` the component at ``level - delta`` on the
        node's main branch (the larger child at every merge; area 0 if none).

    Returns
    -------
    nodes : ndarray, shape (r,), int64
        Selected node indices, ascending.
    variation : ndarray, shape (N,)
        Variation of every node.
    """
    if not delta > 0:
        raise ValueError(f"delta must be positive, got {delta}")
    if stability not in STABILITIES:
        raise ValueError(f"stability must be one of {STABILITIES}, got {stability!r}")
    node = np.arange(len(tree))
    is_root = tree.parent == node
    if total_area is None:
        total_area = float(tree.area[is_root].sum())
    top = _ancestor_within(tree, tree.level + delta)
    lower = tree.area
    if stability == "two-sided":
        bottom = _main_branch_below(tree, tree.level - delta)
        lower = np.where(bottom >= 0, tree.area[bottom], 0.0)
    variation = (tree.area[top] - lower) / tree.area

    # Each node competes with its parent; the loser is not maximally stable. The root
    # compares with itself and always loses.
    stable = np.ones(len(tree), dtype=bool)
    parent_loses = variation < variation[tree.parent]
    stable[tree.parent[parent_loses]] = False
    stable[~parent_loses] = False

    fraction = tree.area / total_area
    kept = stable & (fraction >= min_area) & (fraction <= max_area) & (variation < max_variation)
    # Duplicates, largest first (VLFeat's vl_mser_process): a candidate is dropped when
    # (area(A) - area) < min_diversity * area(A), A its nearest kept ancestor (the root if
    # none). Along any downward path from a kept region, the candidates are dropped until
    # the first one that is diverse enough, which is kept and becomes the reference of
    # the ones below it. So every round settles, below each current reference, the
    # candidates down to and including the first diverse one on each path (pointer
    # jumping over the candidates' nesting forest); the rounds number the nesting depth
    # of the kept regions, not the candidates (thousands on a large mesh).
    candidates = np.flatnonzero(kept)  # the root always loses, so no root is a candidate
    nodes = np.concatenate([candidates, np.flatnonzero(is_root)])
    compact = np.empty(len(tree), dtype=np.int64)
    compact[nodes] = np.arange(len(nodes))
    nearest_candidate = _pointer_jump(np.where(kept | is_root, node, tree.parent))
    up = compact[nearest_candidate[tree.parent[nodes]]]  # roots point to themselves
    own = np.arange(len(nodes))
    area = tree.area[nodes]
    undecided = own < len(candidates)
    accepted = ~undecided  # the roots are every candidate's last reference
    while np.any(undecided):
        reference = _pointer_jump(np.where(accepted, own, up))[up]
        diverse = (area[reference] - area) >= min_diversity * area[reference]
        stop = accepted | (undecided & diverse)
        settled = undecided & accepted[_pointer_jump(np.where(stop, own, up))[up]]
        accepted |= settled & diverse
        undecided &= ~settled
    kept[candidates] = accepted[: len(candidates)]
    return np.flatnonzero(kept), variation


def _check_fraction(name: str, value: float) -> None:
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{name} must be in [0, 1], got {value}")


def _polarities(polarity: str) -> list[str]:
    if polarity not in ("min", "max", "both"):
        raise ValueError(f"polarity must be 'min', 'max' or 'both', got {polarity!r}")
    return ["min", "max"] if polarity == "both" else [polarity]


@dataclass(frozen=True)
class _Selection:
    """The selection settings shared by :func:`mser` and :func:`diffusion_mser`.

    Attributes
    ----------
    delta : float
        Level step as a fraction of the function's range.
    min_area, max_area : float
        Allowed region area as a fraction of the mesh area.
    max_variation : float
        Largest allowed relative area change over ``delta``.
    min_diversity : float
        Duplicate suppression threshold.
    polarity : {"both", "min", "max"}
        Which sublevel (``"min"``) or superlevel (``"max"``) trees to search.
    stability : {"one-sided", "two-sided"}
        The variation measured (:func:`select_stable`).
    """

    delta: float
    min_area: float
    max_area: float
    max_variation: float
    min_diversity: float
    polarity: str
    stability: str

    def params(self, **leading: Any) -> dict[str, Any]:
        """The ``Regions.params`` record: ``leading`` entries first, then the settings.

        Parameters
        ----------
        **leading
            Detector-specific entries (weighting, kind, time) placed before the settings.

        Returns
        -------
        dict
            ``leading`` followed by delta, min_area, max_area, max_variation,
            min_diversity, polarity and stability, as given.
        """
        return {
            **leading,
            "delta": self.delta,
            "min_area": self.min_area,
            "max_area": self.max_area,
            "max_variation": self.max_variation,
            "min_diversity": self.min_diversity,
            "polarity": self.polarity,
            "stability": self.stability,
        }


def _detect(
    build_tree: Callable[[np.ndarray], ComponentTree],
    values: np.ndarray,
    areas: np.ndarray,
    selection: _Selection,
    params: dict[str, Any],
) -> Regions:
    """Run the selection on the tree of ``values`` (and of ``-values``) and collect regions.

    Parameters
    ----------
    build_tree : callable
        Maps level values (``values`` or ``-values``) to their component tree.
    values : ndarray
        The vertex or edge function.
    areas : ndarray, shape (n,)
        Vertex areas; their sum is the total area the fractions refer to.
    selection : _Selection
        Area, variation, diversity and polarity settings.
    params : dict
        Stored as ``Regions.params``.

    Returns
    -------
    Regions
        Minimum-polarity regions first, then maximum-polarity ones.
    """
    min_area, max_area = selection.min_area, selection.max_area
    for name, value in (("min_area", min_area), ("max_area", max_area)):
        _check_fraction(name, value)
    if min_area > max_area:
        raise ValueError(f"min_area ({min_area}) exceeds max_area ({max_area})")
    sides = _polarities(selection.polarity)
    total_area = float(areas.sum())
    value_range = float(values.max() - values.min()) if values.size else 0.0
    vertices, level, fraction, variation, signs = [], [], [], [], []
    for side in sides if value_range > 0.0 else []:  # a constant function has no regions
        sign = 1.0 if side == "min" else -1.0
        tree = build_tree(sign * values)
        nodes, node_variation = select_stable(
            tree,
            selection.delta * value_range,
            min_area=min_area,
            max_area=max_area,
            max_variation=selection.max_variation,
            min_diversity=selection.min_diversity,
            total_area=total_area,
            stability=selection.stability,
        )
        vertices.extend(tree.members(i) for i in nodes)
        level.append(sign * tree.level[nodes])
        fraction.append(tree.area[nodes] / total_area)
        variation.append(node_variation[nodes])
        signs.append(np.full(len(nodes), side))
    return Regions(
        vertices=vertices,
        level=np.concatenate(level) if level else np.zeros(0),
        area_fraction=np.concatenate(fraction) if fraction else np.zeros(0),
        variation=np.concatenate(variation) if variation else np.zeros(0),
        polarity=np.concatenate(signs) if signs else np.zeros(0, dtype="<U3"),
        params=params,
    )


def mser(
    mesh: MeshLike,
    f: np.ndarray,
    delta: float = 0.02,
    min_area: float = 0.005,
    max_area: float = 0.75,
    max_variation: float = 0.25,
    min_diversity: float = 0.2,
    polarity: Polarity = "both",
    mass: Any = None,
    stability: Stability = "one-sided",
) -> Regions:
    """Maximally stable components of the level sets of a vertex function.

    Parameters
    ----------
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        Triangle mesh with n vertices; its edge graph defines connectivity.
    f : array_like, shape (n,)
        Finite vertex function (e.g. the heat kernel signature at one time).
    delta : float, default 0.02
        Level step, as a fraction of the range ``max f - min f``.
    min_area, max_area : float
        Allowed region area as a fraction of the mesh area.
    max_variation : float, default 0.25
        Largest allowed relative area change over ``delta``.
    min_diversity : float, default 0.2
        Duplicate suppression threshold (relative area difference to the nearest maximally
        stable ancestor).
    polarity : {"both", "min", "max"}
        ``"min"``: components of ``{f <= l}`` (around minima); ``"max"``: of ``{f >= l}``.
    mass : sparse matrix (n, n) or array_like (n,), optional
        Lumped mass whose diagonal gives the vertex areas (e.g. ``Operator.mass``); default
        the mesh's barycentric vertex areas.
    stability : {"one-sided", "two-sided"}, default "one-sided"
        VLFeat's variation over ``+delta``, or the area change across ``±delta``
        (:func:`select_stable`).

    Returns
    -------
    Regions
        Minimum-polarity regions first, then maximum-polarity ones.
    """
    mesh = as_mesh(mesh)
    f = _function_values(f, mesh.n_vertices, "f")
    areas = _vertex_areas(mesh, mass)
    selection = _Selection(
        delta, min_area, max_area, max_variation, min_diversity, polarity, stability
    )
    return _detect(
        lambda values: component_tree(mesh, values, mass=areas),
        f,
        areas,
        selection,
        selection.params(weighting="vertex"),
    )


def _spectrum_and_areas(
    op_or_spectrum: Any, mesh: Mesh, mass: Any, n_eigen: int
) -> tuple[Spectrum, np.ndarray]:
    """The eigenpairs to use (computed for an Operator) and the vertex areas (n,)."""
    if isinstance(op_or_spectrum, Spectrum):
        spectrum = op_or_spectrum
    elif hasattr(op_or_spectrum, "stiffness") and hasattr(op_or_spectrum, "mass"):
        spectrum = eigen(op_or_spectrum, k=n_eigen)
        if mass is None:
            mass = op_or_spectrum.mass
    else:
        raise TypeError(
            "diffusion_mser needs an albo Operator or Spectrum, "
            f"got {type(op_or_spectrum).__name__}"
        )
    if spectrum.vectors.shape[0] != mesh.n_vertices:
        raise ValueError(
            f"the spectrum has {spectrum.vectors.shape[0]} rows but the mesh has "
            f"{mesh.n_vertices} vertices"
        )
    return spectrum, _vertex_areas(mesh, mass)


def _edge_distances(spectrum: Spectrum, edges: np.ndarray, kind: str, t: float) -> np.ndarray:
    """Spectral distance between the endpoints of each edge, shape (e,).

    Eigenpairs whose filter is below 1e-14 of the largest are left out (their share of
    any distance is below double precision); edges are processed in cache-sized chunks.
    """
    values = spectrum.values
    if kind == "commute":  # every non-constant eigenfunction weighted by 1/lambda
        nonzero = ~spectrum.zero_mask
        filters = np.where(nonzero, 1.0 / np.where(nonzero, values, 1.0), 0.0)
    else:
        filters = np.exp(-(2.0 if kind == "diffusion" else 1.0) * values * t)
    used = filters > 1e-14 * filters.max()
    scaled = spectrum.vectors[:, used] * np.sqrt(filters[used])
    result = np.empty(len(edges))
    chunk = 8192
    for begin in range(0, len(edges), chunk):
        head = scaled[edges[begin : begin + chunk, 0]]
        tail = scaled[edges[begin : begin + chunk, 1]]
        if kind == "heat":
            result[begin : begin + chunk] = np.einsum("ek,ek->e", head, tail)
        else:
            result[begin : begin + chunk] = np.sqrt(np.einsum("ek,ek->e", head - tail, head - tail))
    if kind == "heat":
        if np.any(result <= 0):
            raise ValueError(
                f"the truncated heat kernel is not positive on {int(np.sum(result <= 0))} "
                "edges at this t; use a larger t or more eigenpairs"
            )
        return 1.0 / result
    return result


def resolve_kind(weighting: str, kind: str | None) -> str:
    """Check a weighting/kind pair of :func:`diffusion_mser` and fill in the default kind.

    Returns ``kind``, or ``"hks"`` (vertex) / ``"diffusion"`` (edge) when it is None.
    """
    if weighting not in ("vertex", "edge"):
        raise ValueError(f"weighting must be 'vertex' or 'edge', got {weighting!r}")
    kind = kind or ("hks" if weighting == "vertex" else "diffusion")
    allowed = ("hks",) if weighting == "vertex" else ("commute", "diffusion", "heat")
    if kind not in allowed:
        raise ValueError(
            f"kind {kind!r} does not go with {weighting} weighting; use one of {allowed}"
        )
    return kind


def diffusion_mser(
    op_or_spectrum: Any,
    mesh: MeshLike,
    t: float | None = None,
    weighting: Literal["vertex", "edge"] = "vertex",
    kind: Literal["hks", "commute", "diffusion", "heat"] | None = None,
    delta: float = 0.02,
    min_area: float = 0.005,
    max_area: float = 0.75,
    max_variation: float = 0.25,
    min_diversity: float = 0.2,
    polarity: Polarity | None = None,
    mass: Any = None,
    n_eigen: int = 100,
    stability: Stability = "one-sided",
) -> Regions:
    """Diffusion-geometric maximally stable components of a shape.

    Parameters
    ----------
    op_or_spectrum : Operator or Spectrum
        An operator (eigenpairs are computed with :func:`albo.eigen`, its mass gives the
        areas) or precomputed eigenpairs (:class:`albo.Spectrum`).
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        The shape (n vertices) the operator lives on; gives the edge graph.
    t : float, optional
        Diffusion time (units of area). Default ``4 ln 10 / sqrt(lambda_1 lambda_max)``,
        the geometric middle of the default HKS time range
        (:func:`albo.descriptors.default_times`). It depends on the number of eigenpairs
        (``lambda_max = lambda_k``) and is a coarse scale: about ``1 / lambda_1`` for
        k = 50, where on TOSCA horse0 only 6 eigenfunctions weigh more than 1 % of the
        first non-constant one, so the regions are low-frequency blobs.
    weighting : {"vertex", "edge"}
        Vertex-weighted tree of a diffusion function, or edge-weighted tree of a distance
        between edge endpoints.
    kind : {"hks", "commute", "diffusion", "heat"}, optional
        ``"hks"`` (vertex weighting, the default there): autodiffusivity
        ``h_t(x, x) = sum_i exp(-lambda_i t) phi_i(x)^2``. Edge weighting (default
        ``"diffusion"``): diffusion distance ``sqrt(sum_i exp(-2 lambda_i t) (phi_i(x) -
        phi_i(y))^2)``, commute-time distance ``sqrt(sum_{i>=1} (phi_i(x) - phi_i(y))^2 /
        lambda_i)`` or the inverse heat kernel ``1 / h_t(x, y)``.
    delta, min_area, max_area, max_variation, min_diversity
        As in :func:`mser`.
    polarity : {"both", "min", "max"}, optional
        Default ``"both"`` for vertex weighting, ``"min"`` (components joined by short
        distances) for edge weighting.
    mass : sparse matrix (n, n) or array_like (n,), optional
        Lumped mass for vertex areas; default the operator's mass, else the mesh's
        barycentric vertex areas.
    n_eigen : int, default 100
        Number of eigenpairs computed when an Operator is given.
    stability : {"one-sided", "two-sided"}, default "one-sided"
        As in :func:`mser`.

    Returns
    -------
    Regions
    """
    mesh = as_mesh(mesh)
    kind = resolve_kind(weighting, kind)
    spectrum, areas = _spectrum_and_areas(op_or_spectrum, mesh, mass, n_eigen)
    if t is None:
        t = float(default_times(spectrum, 3)[1])
    if not t > 0:
        raise ValueError(f"diffusion time t must be positive, got {t}")
    polarity = polarity or ("both" if weighting == "vertex" else "min")
    selection = _Selection(
        delta, min_area, max_area, max_variation, min_diversity, polarity, stability
    )
    if weighting == "vertex":
        function = hks(spectrum, times=[t])[:, 0]

        def build_tree(level_values: np.ndarray) -> ComponentTree:
            return component_tree(mesh, level_values, mass=areas)

    else:
        function = _edge_distances(spectrum, mesh.edges, kind, t)

        def build_tree(level_values: np.ndarray) -> ComponentTree:
            return edge_component_tree(mesh, level_values, mass=areas)

    return _detect(
        build_tree,
        function,
        areas,
        selection,
        selection.params(weighting=weighting, kind=kind, t=float(t)),
    )
