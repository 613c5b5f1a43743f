"""Visibility graph of the grown obstacles and its adjacency matrix (paper 2.2, Fig 3).

Nodes are the vertices of the grown obstacles (every ring, holes included) that lie in
the wall clearance rectangle ``FreeSpace.bounds``, followed by extra points (the start
and the goal).  Two nodes are joined when the straight segment between them does not
enter the interior of any grown obstacle; the free space is that convex rectangle minus
the obstacles, so the walls never block a segment between two nodes inside it.  (A
vertex outside the rectangle is unreachable; where an obstacle edge crosses the
clearance line the free space has a convex corner, through which no shortest path
bends, so those crossings need no nodes either.)  "The information regarding inter-node connection along the path is
stored in an adjacency matrix" (paper 2.2): ``A[i, j]`` is the Euclidean length of the
segment when it is free and ``inf`` when it is blocked (and on the diagonal).

The test is vectorised, in passes over all node pairs at once, each pass on the pairs
the previous ones left open:

1. a segment that leaves an obstacle vertex into that obstacle, i.e. inside the wedge
   between the vertex's two edges, is blocked (numpy cross products; the obstacles' own
   edges are free) -- this settles most vertex-to-vertex pairs;
2. so is one with a point a quarter, half or three quarters along it strictly inside an
   obstacle (one more ``contains_xy``, which is false on the boundary);
3. an STRtree of the obstacle edges returns, in one bulk query, the (segment, edge)
   pairs whose bounding boxes overlap; on those numpy finds a *proper crossing* (each
   segment's end points strictly on opposite sides of the other's line) or a *grazed
   vertex* (an obstacle vertex within ``tol`` of the open segment; such a segment is
   blocked, and the two segments to and from that vertex give a path of the same
   length).

A segment left open by all three neither crosses nor touches an obstacle boundary
except at its end points (or runs along an edge), so it lies wholly inside or wholly
outside each obstacle, and its midpoint (pass 2) said outside: it is free.  For n nodes
and m edges this is O(n^2) vectorised point queries plus numpy on the few candidate
pairs, instead of the O(n^2 m) loop of shapely predicates.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

from .obstacles import FreeSpace

__all__ = ["VisibilityGraph", "visibility_graph", "obstacle_edges"]

_PROBES = np.array([0.25, 0.5, 0.75])   # fractions along a segment tested in pass 2


def obstacle_edges(free: FreeSpace) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices (n, 2), edges (n, 2, 2) and ring successors (n,) of the grown obstacles.

    Every ring (exteriors and holes) is closed, so vertex ``k`` is the start point of
    edge ``k`` and ``ring_next[k]`` the index of its end point.  Rings are oriented so
    that the obstacle lies to the left of every edge (exteriors counter-clockwise,
    holes clockwise).
    """
    verts, nxt, offset = [], [], 0
    for poly in free.polygons:
        for k, ring in enumerate((poly.exterior, *poly.interiors)):
            c = np.asarray(ring.coords)[:-1]
            if shapely.is_ccw(ring) != (k == 0):
                c = c[::-1]
            verts.append(c)
            nxt.append(offset + (np.arange(len(c)) + 1) % len(c))
            offset += len(c)
    if not verts:
        return np.empty((0, 2)), np.empty((0, 2, 2)), np.empty(0, int)
    v, ring_next = np.concatenate(verts), np.concatenate(nxt)
    return v, np.stack([v, v[ring_next]], axis=1), ring_next


@dataclass(frozen=True, eq=False)
class VisibilityGraph:
    """Nodes and adjacency matrix of a visibility graph.

    Attributes
    ----------
    nodes : ndarray, shape (n, 2)
        Obstacle vertices, then the extra points (start, goal) [m].
    adjacency : ndarray, shape (n, n)
        Segment length [m] where two nodes see each other, ``inf`` otherwise
        (and on the diagonal); symmetric.
    n_vertices : int
        How many of the nodes are obstacle vertices (the rest are the extra points).
    """

    nodes: np.ndarray
    adjacency: np.ndarray
    n_vertices: int

    @property
    def edges(self) -> np.ndarray:
        """The visible node pairs (i < j), shape (k, 2)."""
        i, j = np.nonzero(np.triu(np.isfinite(self.adjacency), 1))
        return np.column_stack([i, j])

    def to_networkx(self) -> Any:
        """A ``networkx.Graph`` with one node per row and ``weight`` = segment length."""
        import networkx as nx

        g = nx.Graph()
        g.add_nodes_from(range(len(self.nodes)))
        e = self.edges
        g.add_weighted_edges_from(zip(e[:, 0].tolist(), e[:, 1].tolist(),
                                      self.adjacency[e[:, 0], e[:, 1]].tolist()))
        return g

    def to_dict(self) -> dict[str, Any]:
        """Nodes and visible pairs (the adjacency matrix is implied by them)."""
        return {"nodes": self.nodes.tolist(), "edges": self.edges.tolist(),
                "n_vertices": self.n_vertices}


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


def _into_obstacle(vertex: np.ndarray, before: np.ndarray, after: np.ndarray,
                   direction: np.ndarray, tol: float) -> np.ndarray:
    """Whether ``direction`` leaves each obstacle vertex into the obstacle (its wedge).

    The obstacle lies left of the edges ``before -> vertex -> after``.  At a convex
    corner the obstacle's wedge runs counter-clockwise from the ray to ``after`` to the
    ray to ``before``; at a reflex corner it is the complement of the free wedge from
    the ray to ``before`` to the ray to ``after``.  Directions along an edge are free.
    """
    a, b = after - vertex, before - vertex
    scale = tol * np.hypot(direction[:, 0], direction[:, 1])
    ta, tb = scale * np.hypot(a[:, 0], a[:, 1]), scale * np.hypot(b[:, 0], b[:, 1])
    ca, cb = _cross(a, direction), _cross(direction, b)
    convex = _cross(vertex - before, after - vertex) >= 0
    return np.where(convex, (ca > ta) & (cb > tb), (ca > ta) | (cb > tb))


def _visible_pairs(nodes: np.ndarray, edges: np.ndarray, ring_next: np.ndarray,
                   wedges: tuple[np.ndarray, np.ndarray], union: Any, i: np.ndarray,
                   j: np.ndarray, tol: float) -> np.ndarray:
    """Boolean mask over the pairs (i, j): True where the segment is free."""
    p, q = nodes[i], nodes[j]
    d = q - p
    length = np.hypot(d[:, 0], d[:, 1])
    free = np.ones(len(i), bool)
    if union.is_empty:
        return free
    # 0. the obstacles' own edges are free: the grown polygons have disjoint interiors, so
    #    their sides are boundary (a point test on them would be at the mercy of rounding)
    n_v = len(ring_next)
    ring_edge = np.zeros(len(i), bool)
    vi = i < n_v
    ring_edge[vi] = ring_next[i[vi]] == j[vi]
    vj = j < n_v
    ring_edge[vj] |= ring_next[j[vj]] == i[vj]
    # 1. leaving an obstacle vertex into its own obstacle (the wedge between its edges)
    before, after = wedges
    vi, vj = np.flatnonzero(vi), np.flatnonzero(vj)
    free[vi[_into_obstacle(p[vi], before[i[vi]], after[i[vi]], d[vi], tol)]] = False
    free[vj[_into_obstacle(q[vj], before[j[vj]], after[j[vj]], -d[vj], tol)]] = False
    free[ring_edge] = True
    # 2. a quarter, half and three quarters along it inside an obstacle
    rest = np.flatnonzero(free & ~ring_edge)
    probe = p[rest, None, :] + _PROBES[None, :, None] * d[rest, None, :]
    inside = shapely.contains_xy(union, probe[..., 0].ravel(), probe[..., 1].ravel())
    free[rest[inside.reshape(len(rest), len(_PROBES)).any(axis=1)]] = False
    # 3. proper crossings and grazed vertices, on the STRtree's bounding-box candidates
    rest = np.flatnonzero(free & ~ring_edge)
    tree = shapely.STRtree(shapely.linestrings(edges))
    hit, e = tree.query(shapely.linestrings(np.stack([p[rest], q[rest]], axis=1)))
    if len(hit):
        seg = rest[hit]
        px, py, qx, qy = p[seg, 0], p[seg, 1], q[seg, 0], q[seg, 1]
        dx, dy, ld = d[seg, 0], d[seg, 1], length[seg]
        ax, ay, bx, by = edges[e, 0, 0], edges[e, 0, 1], edges[e, 1, 0], edges[e, 1, 1]
        ex, ey = bx - ax, by - ay
        t1, t2 = tol * ld, tol * np.hypot(ex, ey)
        apx, apy = ax - px, ay - py
        c1 = dx * apy - dy * apx                          # side of a w.r.t. p->q
        c2 = dx * (by - py) - dy * (bx - px)              # side of b w.r.t. p->q
        c3 = ey * apx - ex * apy                          # side of p w.r.t. a->b
        c4 = ex * (qy - ay) - ey * (qx - ax)              # side of q w.r.t. a->b
        blocked = ((np.maximum(c1, c2) > t1) & (np.minimum(c1, c2) < -t1)
                   & (np.maximum(c3, c4) > t2) & (np.minimum(c3, c4) < -t2))
        along = apx * dx + apy * dy                       # |pq| times the projection of a
        blocked |= (np.abs(c1) <= t1) & (along > t1) & (along < ld * ld - t1)
        free[seg[blocked]] = False
    return free


def visibility_graph(free: FreeSpace, points: Any = (), *, tol: float = 1e-9) -> VisibilityGraph:
    """Build the visibility graph of the grown obstacles plus ``points``.

    Parameters
    ----------
    free : FreeSpace
        From :func:`~wmr_design.planning.obstacles.grow_obstacles`.
    points : array_like, shape (k, 2)
        Extra nodes appended after the obstacle vertices (start and goal); they should
        have been checked with :meth:`FreeSpace.check_point`.
    tol : float
        Distance [m] under which a vertex counts as lying on a segment's line.

    Returns
    -------
    VisibilityGraph

    Examples
    --------
    >>> from wmr_design.config import Arena, Config
    >>> from wmr_design.planning.obstacles import grow_obstacles
    >>> fs = grow_obstacles([[(1, 1), (2, 1), (2, 2), (1, 2)]], Arena(3.0, 3.0), Config())
    >>> vg = visibility_graph(fs, [(0.5, 1.5), (2.5, 1.5)])
    >>> bool(vg.adjacency[4, 5] == float("inf")), len(vg.edges)   # square between them
    (True, 8)
    """
    verts, edges, ring_next = obstacle_edges(free)
    x0, y0, x1, y1 = free.bounds
    keep = np.flatnonzero((verts[:, 0] >= x0 - tol) & (verts[:, 0] <= x1 + tol)
                          & (verts[:, 1] >= y0 - tol) & (verts[:, 1] <= y1 + tol))
    renumber = np.full(len(verts), -1)           # old vertex index -> node index, or -1
    renumber[keep] = np.arange(len(keep))
    next_kept = renumber[ring_next[keep]]        # ring successor as a node (-1: dropped)
    ring_prev = np.empty_like(ring_next)
    ring_prev[ring_next] = np.arange(len(ring_next))
    wedges = (verts[ring_prev[keep]], verts[ring_next[keep]])
    extra = np.asarray(points, dtype=float).reshape(-1, 2)
    nodes = np.concatenate([verts[keep], extra])
    n = len(nodes)
    adjacency = np.full((n, n), np.inf)
    i, j = np.triu_indices(n, 1)
    ok = _visible_pairs(nodes, edges, next_kept, wedges, free.union, i, j, tol)
    i, j = i[ok], j[ok]
    dist = np.hypot(*(nodes[j] - nodes[i]).T)
    adjacency[i, j] = dist
    adjacency[j, i] = dist
    return VisibilityGraph(nodes=nodes, adjacency=adjacency, n_vertices=len(keep))
