"""Visibility graph: the vectorised test against shapely's DE-9IM predicate, pair by pair."""

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings, strategies as st
from shapely.geometry import LineString, box

from wmr_design.config import Arena, Config
from wmr_design.planning.obstacles import EndpointError, grow_obstacles
from wmr_design.planning.visibility import visibility_graph

CFG = Config()
ARENA = Arena(3.0, 2.4)


@st.composite
def maps(draw, max_obstacles=7):
    """Random rotated rectangles, triangles and concave stars in the arena, two free points."""
    polys = []
    for _ in range(draw(st.integers(0, max_obstacles))):
        cx, cy = draw(st.floats(0.2, 2.8)), draw(st.floats(0.2, 2.2))
        ang = draw(st.floats(0, math.pi))
        kind = draw(st.sampled_from(["rectangle", "triangle", "star"]))
        if kind == "rectangle":
            w, h = draw(st.floats(0.03, 0.6)), draw(st.floats(0.03, 0.6))
            poly = shapely.affinity.rotate(box(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2),
                                           ang, use_radians=True)
        elif kind == "star":                      # concave: reflex vertices after growing
            k = draw(st.integers(5, 9))
            a = ang + np.arange(k) * 2 * np.pi / k
            radii = np.array(draw(st.lists(st.floats(0.06, 0.5), min_size=k, max_size=k)))
            radii[::2] *= draw(st.floats(0.3, 1.0))
            poly = shapely.Polygon(np.column_stack([cx + radii * np.cos(a), cy + radii * np.sin(a)]))
        else:
            r = draw(st.floats(0.05, 0.35))
            a = ang + np.array([0.0, draw(st.floats(1.0, 2.6)), draw(st.floats(3.4, 5.5))])
            poly = shapely.Polygon(np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)]))
        polys.append(poly)
    pts = [(draw(st.floats(0.12, 2.88)), draw(st.floats(0.12, 2.28))) for _ in range(2)]
    return polys, pts


def _valid_points(fs, pts):
    """The points the planner would accept (start and goal are checked before the graph)."""
    out = []
    for p in pts:
        try:
            out.append(fs.check_point("point", p))
        except EndpointError:
            pass
    return out


def _brute_force_visible(nodes, polygons, tol=1e-9):
    """Visible pairs by shapely, one segment and polygon at a time (the O(n^2 m) reference).

    A segment is blocked when its interior meets a polygon's interior (DE-9IM 'T********').
    Segments that pass within ``tol`` of an obstacle vertex are reported separately: the
    graph blocks them on purpose (the path through the vertex has the same length).
    """
    n = len(nodes)
    vis = np.zeros((n, n), bool)
    grazing = np.zeros((n, n), bool)
    verts = [np.asarray(r.coords)[:-1] for p in polygons for r in (p.exterior, *p.interiors)]
    verts = np.concatenate(verts) if verts else np.empty((0, 2))
    for i in range(n):
        for j in range(i + 1, n):
            seg = LineString([nodes[i], nodes[j]])
            blocked = any(seg.relate_pattern(p, "T********") for p in polygons)
            vis[i, j] = vis[j, i] = not blocked
            d = nodes[j] - nodes[i]
            length = np.hypot(*d)
            w = verts - nodes[i]
            along = w @ d / max(length, 1e-300)
            off = np.abs(d[0] * w[:, 1] - d[1] * w[:, 0]) / max(length, 1e-300)
            grazing[i, j] = grazing[j, i] = bool(np.any((off <= 1e-7) & (along > tol)
                                                        & (along < length - tol)))
    return vis, grazing


@settings(max_examples=120, deadline=None)
@given(maps())
def test_adjacency_matches_shapely_pair_by_pair(m):
    polys, pts = m
    fs = grow_obstacles(polys, ARENA, CFG)
    vg = visibility_graph(fs, _valid_points(fs, pts))
    ours = np.isfinite(vg.adjacency)
    ref, grazing = _brute_force_visible(vg.nodes, fs.polygons)
    np.fill_diagonal(ref, False)
    # never visible where shapely says blocked; blocked where shapely says visible only
    # for segments through an obstacle vertex
    assert not np.any(ours & ~ref)
    assert not np.any(~ours & ref & ~grazing)


@settings(max_examples=60, deadline=None)
@given(maps())
def test_adjacency_is_symmetric_euclidean_with_inf_diagonal(m):
    polys, pts = m
    fs = grow_obstacles(polys, ARENA, CFG)
    pts = _valid_points(fs, pts)
    vg = visibility_graph(fs, pts)
    a = vg.adjacency
    assert np.array_equal(a, a.T)
    assert np.all(np.isinf(np.diag(a)))
    i, j = vg.edges.T
    np.testing.assert_allclose(a[i, j], np.hypot(*(vg.nodes[i] - vg.nodes[j]).T), rtol=1e-15)
    assert vg.n_vertices == len(vg.nodes) - len(pts)


def test_obstacle_edges_are_always_visible_and_diagonals_never():
    fs = grow_obstacles([box(1.0, 1.0, 1.6, 1.4)], ARENA, CFG)
    vg = visibility_graph(fs, [])
    vis = np.isfinite(vg.adjacency)
    assert vis.sum() == 2 * 4                     # the four sides, both directions
    assert not vis[0, 2] and not vis[1, 3]        # diagonals run through the interior


def test_square_between_two_points_hand_count():
    fs = grow_obstacles([box(1.0, 1.0, 2.0, 2.0)], Arena(3.0, 3.0), CFG)
    vg = visibility_graph(fs, [(0.5, 1.5), (2.5, 1.5)])
    s, g = len(vg.nodes) - 2, len(vg.nodes) - 1
    assert math.isinf(vg.adjacency[s, g])
    # each point sees exactly the two corners on its side
    assert sorted(np.flatnonzero(np.isfinite(vg.adjacency[s]))) == sorted(
        k for k in range(4) if vg.nodes[k, 0] < 1.5)
    assert len(vg.edges) == 4 + 2 + 2


def test_segment_grazing_a_vertex_is_blocked_but_its_halves_are_free():
    fs = grow_obstacles([box(1.0, 1.0, 1.5, 1.5)], ARENA, CFG)
    r = fs.radius
    corner = np.array([1.0 - r, 1.0 - r])
    a, b = corner + [-0.4, 0.4], corner + [0.4, -0.4]   # the line through the corner
    vg = visibility_graph(fs, [a, b])
    k = int(np.argmin(np.hypot(*(vg.nodes[:4] - corner).T)))
    s, g = len(vg.nodes) - 2, len(vg.nodes) - 1
    assert math.isinf(vg.adjacency[s, g])
    assert vg.adjacency[s, k] + vg.adjacency[k, g] == pytest.approx(np.hypot(*(b - a)), rel=1e-12)


def test_free_pocket_inside_a_ring_is_reachable_only_from_inside():
    walls = [box(0.6, 0.5, 2.4, 0.7), box(0.6, 1.7, 2.4, 1.9), box(0.6, 0.5, 0.8, 1.9),
             box(2.2, 0.5, 2.4, 1.9)]
    fs = grow_obstacles(walls, ARENA, CFG)
    vg = visibility_graph(fs, [(1.5, 1.2), (0.15, 0.15)])
    inside, outside = len(vg.nodes) - 2, len(vg.nodes) - 1
    assert math.isinf(vg.adjacency[inside, outside])
    hole = shapely.Polygon(fs.polygons[0].interiors[0])
    seen = np.flatnonzero(np.isfinite(vg.adjacency[inside]))
    assert len(seen) and all(hole.buffer(1e-9).contains(shapely.Point(vg.nodes[k])) for k in seen)
