"""Component trees of functions on a mesh graph, and the binary-lifting queries on them.

The component tree of a function holds every connected component of every sublevel set
``{f <= level}`` of the mesh graph, with its area (sum of vertex areas) and its parent (the
smallest strictly larger component). Vertex-weighted trees use a vertex function f (edge
level ``max(f_i, f_j)``); edge-weighted trees use a function on the edges directly. The tree
is the single-linkage dendrogram of a minimum spanning forest of the mesh edges (same
sublevel components as the full edge set), built without a per-edge loop: binary lifting on
the rooted forest finds every join's children (``_kruskal_children``), one compiled
depth-first search a vertex order in which every component is contiguous (``_leaf_order``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import (
    breadth_first_order,
    connected_components,
    depth_first_order,
    minimum_spanning_tree,
)

from albo.mesh import MeshLike, as_mesh
from albo.regions.inputs import AreasLike, function_values, vertex_areas

__all__ = [
    "ComponentTree",
    "ancestor_within",
    "component_tree",
    "edge_component_tree",
    "farthest_along",
    "main_branch_below",
    "pointer_jump",
]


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


def pointer_jump(pointer: np.ndarray) -> np.ndarray:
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
    rightmost = pointer_jump(last_child)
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
    top = pointer_jump(np.where(same_as_parent, parent, node_index))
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


def component_tree(mesh: MeshLike, f: np.ndarray, *, areas: AreasLike = None) -> ComponentTree:
    """Vertex-weighted component tree: components of the sublevel sets ``{v : f[v] <= level}``.

    Parameters
    ----------
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        The graph is the mesh's edge graph (n vertices).
    f : array_like, shape (n,)
        Finite vertex function.
    areas : sparse matrix (n, n) or array_like (n,), optional
        Vertex areas, or a lumped mass whose diagonal gives them; default the mesh's
        barycentric vertex areas.

    Returns
    -------
    ComponentTree
        Every distinct connected component of every sublevel set, with areas.
    """
    mesh = as_mesh(mesh)
    f = function_values(f, mesh.n_vertices, "f")
    edges = mesh.edges
    edge_level = np.maximum(f[edges[:, 0]], f[edges[:, 1]])
    return _merge_tree(mesh.n_vertices, edges, edge_level, f, vertex_areas(mesh, areas))


def edge_component_tree(
    mesh: MeshLike, edge_values: np.ndarray, *, areas: AreasLike = None
) -> ComponentTree:
    """Edge-weighted component tree: components of the graphs ``{e : w[e] <= level}``.

    A vertex enters at the smallest value among its edges, so every node with more than
    one vertex is held together by edges at or below its level.

    Parameters
    ----------
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        Its unique edge list ``mesh.edges`` (e, 2) indexes ``edge_values``.
    edge_values : array_like, shape (e,)
        Finite value per mesh edge (e.g. a diffusion distance between its endpoints).
    areas : sparse matrix (n, n) or array_like (n,), optional
        As in :func:`component_tree`.

    Returns
    -------
    ComponentTree
    """
    mesh = as_mesh(mesh)
    edges = mesh.edges
    edge_level = function_values(edge_values, len(edges), "edge_values")
    vertex_level = np.full(mesh.n_vertices, np.inf)
    np.minimum.at(vertex_level, edges[:, 0], edge_level)
    np.minimum.at(vertex_level, edges[:, 1], edge_level)
    isolated = ~np.isfinite(vertex_level)
    vertex_level[isolated] = edge_level.min() if len(edge_level) else 0.0
    return _merge_tree(mesh.n_vertices, edges, edge_level, vertex_level, vertex_areas(mesh, areas))


def farthest_along(pointer: np.ndarray, holds: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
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


def ancestor_within(tree: ComponentTree, limit: np.ndarray) -> np.ndarray:
    """For every node, its highest ancestor (or itself) whose level is ``<= limit[node]``."""
    return farthest_along(tree.parent, lambda nodes: tree.level[nodes] <= limit)


def main_branch_below(tree: ComponentTree, limit: np.ndarray) -> np.ndarray:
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
    lowest_above = farthest_along(larger_child, lambda nodes: tree.level[nodes] > limit)
    below = larger_child[lowest_above]
    return np.where(below == lowest_above, -1, below)
