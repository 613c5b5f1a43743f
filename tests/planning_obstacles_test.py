"""Growing, merging and clipping obstacles; start/goal validation."""

import dataclasses

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings, strategies as st
from shapely.geometry import Polygon, box

from wmr_design.config import Arena, Config
from wmr_design.planning.obstacles import EndpointError, PlanningError, grow_obstacles

CFG = Config()
R = CFG.geometry.robot_radius + CFG.geometry.safety_margin
BIG = Arena(10.0, 10.0)


@st.composite
def polygons(draw):
    """A random simple polygon, star-shaped around its centre (so possibly concave)."""
    n = draw(st.integers(3, 8))
    cx, cy = draw(st.floats(3.0, 7.0)), draw(st.floats(3.0, 7.0))
    gaps = np.array(draw(st.lists(st.floats(0.1, 1.0), min_size=n, max_size=n)))
    angles = np.cumsum(gaps) * (2 * np.pi / gaps.sum())    # distinct, at least ~0.07 apart
    assume(np.max(np.diff(np.concatenate([[0.0], angles]))) < np.pi)   # centre inside
    radii = draw(st.lists(st.floats(0.1, 1.0), min_size=n, max_size=n))
    poly = Polygon(np.column_stack([cx + np.cos(angles) * radii, cy + np.sin(angles) * radii]))
    assume(poly.is_valid)
    return poly


@settings(max_examples=80, deadline=None)
@given(polygons())
def test_grown_polygon_contains_the_exact_round_growth_and_stays_within_the_mitre_bound(poly):
    fs = grow_obstacles([poly], BIG, CFG)
    assert len(fs.polygons) == 1
    grown = fs.polygons[0]
    exact = poly.buffer(R, quad_segs=64)
    assert grown.buffer(1e-9).contains(exact)
    # a mitre reaches at most limit * r from its vertex; its bevel's ends, on the edges'
    # offset lines, at most sqrt(limit^2 + 1) * r
    reach = np.hypot(CFG.planning.mitre_limit, 1.0) * R
    assert poly.buffer(reach + 1e-9, quad_segs=64).contains(grown)


def test_mitred_rectangle_keeps_four_vertices_and_grows_by_r_on_each_side():
    fs = grow_obstacles([box(1, 1, 2, 1.5)], BIG, CFG)
    grown = fs.polygons[0]
    assert len(grown.exterior.coords) - 1 == 4
    np.testing.assert_allclose(grown.bounds, (1 - R, 1 - R, 2 + R, 1.5 + R), atol=1e-12)


def _two_squares(gap_after_growing):
    """Two unit squares whose grown shapes are ``gap_after_growing`` apart."""
    d = 2 * R + gap_after_growing
    return [box(2, 2, 3, 3), box(3 + d, 2, 4 + d, 3)]


def test_obstacles_nearly_touching_after_growing_are_merged_and_the_gap_is_filled():
    gap = 0.6 * CFG.planning.merge_gap
    fs = grow_obstacles(_two_squares(gap), BIG, CFG)
    assert len(fs.polygons) == 1
    mid = 3 + R + gap / 2
    assert shapely.contains_xy(fs.polygons[0], mid, 2.5)          # the passage is closed
    for sq in _two_squares(gap):
        assert fs.polygons[0].buffer(1e-9).contains(sq.buffer(R, join_style="mitre"))


def test_obstacles_farther_apart_keep_their_exact_grown_shapes():
    squares = _two_squares(1.5 * CFG.planning.merge_gap)
    fs = grow_obstacles(squares, BIG, CFG)
    assert len(fs.polygons) == 2
    for sq in squares:
        exact = sq.buffer(R, join_style="mitre")
        assert min(exact.symmetric_difference(p).area for p in fs.polygons) < 1e-12


def test_overlapping_obstacles_become_one_and_merge_gap_zero_only_unites_touching_ones():
    cfg = dataclasses.replace(CFG, planning=dataclasses.replace(CFG.planning, merge_gap=0.0))
    assert len(grow_obstacles([box(2, 2, 3, 3), box(2.5, 2.5, 4, 4)], BIG, cfg).polygons) == 1
    assert len(grow_obstacles(_two_squares(0.01), BIG, cfg).polygons) == 2


def test_obstacles_are_clipped_to_the_arena_and_the_walls_kept_as_a_rectangle():
    arena = Arena(3.0, 2.4)
    fs = grow_obstacles([box(0.7, 0.0, 1.0, 1.1), box(2.9, 2.0, 3.2, 2.6)], arena, CFG)
    assert fs.bounds == (R, R, 3.0 - R, 2.4 - R)
    for p in fs.polygons:
        assert box(0, 0, 3.0, 2.4).buffer(1e-12).contains(p)
    # an obstacle against a wall still blocks the clearance line along that wall
    assert min(p.bounds[1] for p in fs.polygons) == pytest.approx(0.0)
    with pytest.raises(EndpointError, match="inside grown obstacle"):
        fs.check_point("start", (0.85, R))


def test_a_ring_of_obstacles_keeps_its_free_pocket_as_a_hole():
    walls = [box(3, 3, 7, 3.3), box(3, 6.7, 7, 7), box(3, 3, 3.3, 7), box(6.7, 3, 7, 7)]
    fs = grow_obstacles(walls, BIG, CFG)
    assert len(fs.polygons) == 1 and len(fs.polygons[0].interiors) == 1
    fs.check_point("goal", (5.0, 5.0))           # the pocket is free space
    with pytest.raises(EndpointError, match="inside grown obstacle"):
        fs.check_point("goal", (3.35, 5.0))


@pytest.mark.parametrize("point, words", [
    ((-0.1, 1.0), "outside the arena"), ((3.5, 1.0), "outside the arena"),
    ((0.05, 1.0), "wall"), ((1.5, 2.35), "wall"), ((0.85, 0.5), "inside grown obstacle"),
    ((float("nan"), 1.0), "finite"),
])
def test_bad_start_or_goal_raises_a_value_error_that_says_why(point, words):
    fs = grow_obstacles([box(0.7, 0.0, 1.0, 1.1)], Arena(3.0, 2.4), CFG)
    with pytest.raises(EndpointError, match=words) as info:
        fs.check_point("start", point)
    assert isinstance(info.value, ValueError)


def test_malformed_obstacles_and_oversized_robots_raise_planning_errors():
    with pytest.raises(PlanningError, match="obstacle 1"):
        grow_obstacles([box(1, 1, 2, 2), [(0, 0), (1, 1)]], BIG, CFG)
    with pytest.raises(PlanningError, match="does not fit"):
        grow_obstacles([], Arena(0.2, 0.2), CFG)


def test_a_self_intersecting_obstacle_is_repaired_not_rejected():
    bowtie = [(1, 1), (2, 2), (2, 1), (1, 2)]
    fs = grow_obstacles([bowtie], Arena(3.0, 3.0), CFG)
    assert len(fs.polygons) == 1 and fs.polygons[0].contains(shapely.Point(1.5, 1.5))
