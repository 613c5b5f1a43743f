"""Tracking error (eq 5), angle wrapping and reference selection."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from wmr_design.config import Pose
from wmr_design.runtime import (Reference, ReferenceSelector, TrajectoryError, tracking_error,
                                wrap_angle)
from runtime_helpers import straight_trajectory

angles = st.floats(-50.0, 50.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(angles)
def test_wrap_angle_range_and_equivalence(a):
    w = wrap_angle(a)
    assert -math.pi < w <= math.pi
    k = (a - w) / (2 * math.pi)
    assert abs(k - round(k)) < 1e-9


def test_wrap_angle_edges():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == pytest.approx(math.pi, abs=1e-15)
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi, abs=1e-12)
    assert wrap_angle(0.3) == 0.3


coords = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(coords, coords, angles, coords, coords, angles)
def test_tracking_error_is_eq5_matrix(xr, yr, thr, xd, yd, thd):
    rot = np.array([[math.cos(thr), math.sin(thr), 0.0],
                    [-math.sin(thr), math.cos(thr), 0.0],
                    [0.0, 0.0, 1.0]])
    e = rot @ np.array([xr - xd, yr - yd, thr - thd])
    ex, ey, et = tracking_error(Pose(xr, yr, thr), Reference(xd, yd, thd, 0.0, 0.0))
    assert ex == pytest.approx(e[0], abs=1e-12)
    assert ey == pytest.approx(e[1], abs=1e-12)
    assert math.cos(et) == pytest.approx(math.cos(e[2]), abs=1e-9)
    assert math.sin(et) == pytest.approx(math.sin(e[2]), abs=1e-9)
    assert -math.pi < et <= math.pi


def test_tracking_error_meaning_in_our_frame():
    ref = Reference(1.0, 1.0, math.pi / 2, 0.1, 0.0)
    # robot heading +y (up), 0.2 m ahead of q_d and 0.1 m to its left (-x)
    ex, ey, _ = tracking_error((0.9, 1.2, math.pi / 2), ref)
    assert ex == pytest.approx(0.2, abs=1e-12)   # along the heading
    assert ey == pytest.approx(0.1, abs=1e-12)   # across it, positive to the left


def test_nearest_is_monotone_and_windowed():
    traj = straight_trajectory(length=1.0, spacing=0.01)
    sel = ReferenceSelector(traj, window=10)
    assert sel.select((0.305, 0.2, 0.0), 0.0).x == pytest.approx(0.09)  # window [0, 10)
    assert sel.index == 9
    assert sel.select((0.305, 0.2, 0.0), 0.0).x == pytest.approx(0.18)
    # going backwards never lowers the index
    assert sel.select((0.0, 0.0, 0.0), 0.0).x == pytest.approx(0.18)
    assert not sel.finished
    for _ in range(20):
        sel.select((2.0, 0.0, 0.0), 0.0)
    assert sel.index == len(traj.x) - 1 and sel.finished
    sel.reset()
    assert sel.index == 0 and not sel.finished


def test_nearest_picks_the_true_nearest_inside_the_window():
    # on a straight segment the heading term of the pose metric is the same for every
    # way-point: whatever the robot's heading, the choice is the position-nearest one
    rng = np.random.default_rng(3)
    traj = straight_trajectory(length=2.0, spacing=0.01)
    sel = ReferenceSelector(traj, window=400)
    p = (0.0, 0.0, 0.0)
    for _ in range(30):
        p = (p[0] + rng.uniform(0, 0.05), rng.uniform(-0.1, 0.1), rng.uniform(-3.0, 3.0))
        i0 = sel.index
        ref = sel.select(p, 0.0)
        seg = slice(i0, min(i0 + 400, len(traj.x)))
        d = np.hypot(traj.x[seg] - p[0], traj.y[seg] - p[1])
        assert ref.x == pytest.approx(traj.x[seg][np.argmin(d)], abs=1e-12)


def test_nearest_min_speed_only_before_the_end():
    s = np.linspace(0, 1, 11)
    traj = SimpleNamespace(t=s, x=s, y=0 * s, theta=0 * s, v=np.zeros(11), omega=0 * s)
    sel = ReferenceSelector(traj, min_speed=0.02)
    assert sel.select((0, 0, 0), 0).v == 0.02
    assert sel.select((5, 0, 0), 0).v == 0.0 and sel.finished


def test_timed_interpolates_like_numpy():
    t = np.array([0.0, 1.0, 2.0, 4.0])
    th = np.array([3.0, -3.0, -2.5, -2.0])   # crosses pi between 0 and 1
    traj = SimpleNamespace(t=t, x=np.array([0.0, 1.0, 1.0, 2.0]), y=np.array([0.0, 0.0, 1.0, 1.0]),
                           theta=th, v=np.array([0.1, 0.2, 0.2, 0.0]), omega=np.zeros(4))
    sel = ReferenceSelector(traj, mode="timed")
    for tq in (0.0, 0.25, 1.5, 3.0, 2.0):
        r = sel.select(None, tq)
        assert r.x == pytest.approx(np.interp(tq, t, traj.x), abs=1e-12)
        assert r.y == pytest.approx(np.interp(tq, t, traj.y), abs=1e-12)
        assert r.v == pytest.approx(np.interp(tq, t, traj.v), abs=1e-12)
        expect = np.interp(tq, t, np.unwrap(th))
        assert math.cos(r.theta - expect) == pytest.approx(1.0, abs=1e-12)
    r = sel.select(None, 0.5)     # midway across the wrap: theta near pi, not 0
    assert abs(r.theta) > 3.0
    assert sel.select(None, 10.0).x == 2.0 and sel.finished


def test_distance_to_path():
    sel = ReferenceSelector(straight_trajectory(length=1.0, spacing=0.01))
    assert sel.distance_to_path((0.5, 0.03, 0.0)) == pytest.approx(0.03, abs=1e-12)


@pytest.mark.parametrize("bad, match", [
    (dict(t=[0, 1], x=[0, 1], y=[0, 1], theta=[0, 0], v=[0, 0]), "omega"),
    (dict(t=[0, 1], x=[0, 1, 2], y=[0, 1], theta=[0, 0], v=[0, 0], omega=[0, 0]), "trajectory.x"),
    (dict(t=[1, 0], x=[0, 1], y=[0, 1], theta=[0, 0], v=[0, 0], omega=[0, 0]), "non-decreasing"),
    (dict(t=[], x=[], y=[], theta=[], v=[], omega=[]), "empty"),
])
def test_bad_trajectories(bad, match):
    with pytest.raises(TrajectoryError, match=match):
        ReferenceSelector(SimpleNamespace(**bad))


def test_bad_mode():
    with pytest.raises(TrajectoryError, match="mode"):
        ReferenceSelector(straight_trajectory(1.0), mode="closest")
