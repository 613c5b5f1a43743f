"""Configuration space of the robot's centre: grown, merged and clipped obstacles (paper 2.2).

"The obstacles are grown considering the maximum dimensions of the robot. The obstacles
close to each other are merged into a single obstacle. All the path planning is done on
the grown configuration space" (paper 2.2).  Here:

1. each obstacle polygon is grown by ``r = geometry.robot_radius + geometry.safety_margin``
   with mitred corners (``planning.mitre_limit``): the grown polygon keeps one vertex per
   corner (two where a sharp corner is bevelled), so the visibility graph stays small,
   and it contains the exact, round-cornered grown
   obstacle, so a path clear of it keeps the robot's whole disc clear;
2. grown obstacles that overlap, touch, or are closer than ``planning.merge_gap`` are
   merged: their union is closed (dilated by half the gap, eroded back), which fills the
   narrow passage between them; an obstacle with no close neighbour keeps its exact shape;
3. the walls: the centre must stay ``r`` away from them, so the free space is the arena
   shrunk by ``r`` (a convex rectangle, ``FreeSpace.bounds``) minus the grown obstacles.
   The grown obstacles are clipped to the arena, not to that rectangle: clipping them to
   it would turn the stretch of the clearance line that runs through an obstacle
   touching a wall into a boundary edge, a zero-width "corridor" through the obstacle.
   Obstacle vertices outside the rectangle are not graph nodes (see
   :mod:`~wmr_design.planning.visibility`).

Enclosed free pockets (holes of a merged obstacle) are kept: they are free space, just
unreachable from outside, which the planner reports as :class:`~.astar.NoPathError`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np
import shapely
from shapely.geometry import Polygon, box

from ..config import Arena, Config, Obstacle

__all__ = ["PlanningError", "EndpointError", "FreeSpace", "grow_obstacles"]


class PlanningError(ValueError):
    """The planning input (obstacles, arena, robot size) is unusable."""


class EndpointError(PlanningError):
    """The start or the goal lies outside the arena, too near a wall, or inside an obstacle."""


def _as_polygon(obstacle: Any, k: int) -> Polygon:
    if isinstance(obstacle, Polygon):
        poly = obstacle
    else:
        pts = obstacle.points if isinstance(obstacle, Obstacle) else obstacle
        arr = np.asarray(pts, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 3 or not np.all(np.isfinite(arr)):
            raise PlanningError(f"obstacle {k}: expected at least three finite (x, y) vertices, "
                                f"got an array of shape {arr.shape}")
        poly = Polygon(arr)
    if not poly.is_valid:
        poly = shapely.make_valid(poly)
    return poly


def _polygons(geom: Any) -> list[Polygon]:
    """The non-empty polygons of any (multi-part) geometry."""
    return [g for g in shapely.get_parts(geom) if g.geom_type == "Polygon" and g.area > 0]


@dataclass(frozen=True, eq=False)
class FreeSpace:
    """Where the robot's centre may go: a rectangle minus grown obstacles.

    Attributes
    ----------
    polygons : tuple of shapely.Polygon
        Grown, merged obstacles clipped to the arena; pairwise disjoint interiors.
    union : shapely (Multi)Polygon
        Their union, prepared for fast point queries.
    bounds : (xmin, ymin, xmax, ymax)
        The arena shrunk by ``radius`` (the walls as a constraint).
    radius : float
        Growing radius r [m].
    arena : Arena
    obstacles : tuple of shapely.Polygon
        The obstacles as given.
    """

    polygons: tuple[Polygon, ...]
    union: Any
    bounds: tuple[float, float, float, float]
    radius: float
    arena: Arena
    obstacles: tuple[Polygon, ...]

    def check_point(self, name: str, point: Any, tol: float = 1e-9) -> np.ndarray:
        """``point`` as an array, after checking that the robot's centre may be there.

        Raises
        ------
        EndpointError
            Outside the arena, nearer a wall than ``radius``, or inside a grown obstacle.
        """
        p = np.asarray(point, dtype=float).reshape(-1)
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise EndpointError(f"{name}: expected a finite (x, y) point, got {point!r}")
        x, y = p
        w, h = self.arena.width, self.arena.height
        if not (0.0 <= x <= w and 0.0 <= y <= h):
            raise EndpointError(f"{name} ({x:.3f}, {y:.3f}) lies outside the arena "
                                f"[0, {w}] x [0, {h}] m")
        x0, y0, x1, y1 = self.bounds
        if not (x0 - tol <= x <= x1 + tol and y0 - tol <= y <= y1 + tol):
            raise EndpointError(f"{name} ({x:.3f}, {y:.3f}) is nearer than {self.radius:.3f} m "
                                "(robot radius + safety margin) to a wall; move it inwards or "
                                "reduce geometry.safety_margin")
        if shapely.contains_xy(self.union, x, y):
            pt = shapely.Point(x, y)
            if self.union.boundary.distance(pt) > tol:
                k = next(i for i, poly in enumerate(self.polygons) if poly.contains(pt))
                raise EndpointError(f"{name} ({x:.3f}, {y:.3f}) lies inside grown obstacle {k} "
                                    f"(obstacles are grown by {self.radius:.3f} m); choose a "
                                    "point farther from the obstacles")
        return p

    def to_dict(self) -> dict[str, Any]:
        """Grown polygons (exterior rings, [m]), bounds and radius."""
        return {"grown_obstacles": [np.asarray(p.exterior.coords)[:-1].tolist()
                                    for p in self.polygons],
                "bounds": list(self.bounds), "radius": self.radius}


def _close_groups(grown: list[Polygon], gap: float) -> list[list[int]]:
    """Indices of the grown obstacles that overlap, touch or are closer than ``gap``,
    grouped transitively (an STRtree query and a union-find)."""
    if not grown:
        return []
    tree = shapely.STRtree(grown)
    if gap > 0:
        a, b = tree.query(grown, predicate="dwithin", distance=gap)
    else:
        a, b = tree.query(grown, predicate="intersects")
    parent = list(range(len(grown)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i, j in zip(a.tolist(), b.tolist()):
        parent[root(i)] = root(j)
    groups: dict[int, list[int]] = {}
    for i in range(len(grown)):
        groups.setdefault(root(i), []).append(i)
    return list(groups.values())


def grow_obstacles(obstacles: Iterable[Any], arena: Arena, config: Config) -> FreeSpace:
    """Grow, merge and clip the obstacles (paper 2.2; steps in the module docstring).

    Parameters
    ----------
    obstacles : iterable of Obstacle, (k, 2) array_like or shapely.Polygon
        Obstacle polygons in the world frame [m].
    arena : Arena
    config : Config
        ``geometry.robot_radius + geometry.safety_margin`` is the growing radius;
        ``planning.merge_gap`` and ``planning.mitre_limit``.

    Returns
    -------
    FreeSpace

    Raises
    ------
    PlanningError
        A malformed obstacle, or a robot too large for the arena.

    Examples
    --------
    >>> from wmr_design.config import Arena, Config
    >>> fs = grow_obstacles([[(1, 1), (2, 1), (2, 2), (1, 2)]], Arena(3.0, 3.0), Config())
    >>> [round(v, 2) for v in fs.polygons[0].bounds]
    [0.89, 0.89, 2.11, 2.11]
    """
    geo, pl = config.geometry, config.planning
    r = geo.robot_radius + geo.safety_margin
    if 2 * r >= min(arena.width, arena.height):
        raise PlanningError(f"the robot (radius + margin {r:.3f} m) does not fit in the "
                            f"{arena.width} x {arena.height} m arena")
    given = tuple(_as_polygon(o, k) for k, o in enumerate(obstacles))
    parts = [p for g in given for p in _polygons(g)]
    grown = list(shapely.buffer(np.array(parts, dtype=object), r, join_style="mitre",
                                mitre_limit=pl.mitre_limit)) if parts else []
    bounds = (r, r, arena.width - r, arena.height - r)
    arena_box = box(0.0, 0.0, arena.width, arena.height)
    polygons = []
    for group in _close_groups(grown, pl.merge_gap):
        members = [grown[i] for i in group]
        if len(members) == 1:
            shape = members[0]                       # no close neighbour: its exact shape
        elif pl.merge_gap > 0:                       # closing fills the passage between them
            half = pl.merge_gap / 2
            closed = shapely.union_all(shapely.buffer(np.array(members, dtype=object), half,
                                                      join_style="mitre",
                                                      mitre_limit=pl.mitre_limit))
            closed = closed.buffer(-half, join_style="mitre", mitre_limit=pl.mitre_limit)
            shape = shapely.union_all([closed, *members]).simplify(1e-9)
        else:
            shape = shapely.union_all(members).simplify(1e-9)
        if not arena_box.contains(shape):
            shape = shape.intersection(arena_box).simplify(1e-9)
        polygons += _polygons(shape)
    # the groups are farther apart than merge_gap (or disjoint), so the parts form a valid
    # MultiPolygon without a costly union
    union = shapely.MultiPolygon(polygons) if polygons else Polygon()
    shapely.prepare(union)
    return FreeSpace(polygons=tuple(polygons), union=union, bounds=bounds, radius=r,
                     arena=arena, obstacles=given)
