"""Support polygon of the active contacts: the hull h[E1] the CoM task aims at, and CoM margins."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull, QhullError

from mcret import _native
from mcret.robots.model import Surface

WEIGHT_BEARING_COS = math.cos(math.radians(45.0))
"""A contact carries the robot's weight when its surface faces down within 45° of the vertical."""


def support_polygon(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise vertices (k, 2) of the convex hull of points' ground projections (n, 2|3) (the
    compiled monotone chain; scipy's Qhull costs ~0.1 ms a call here).

    Raises:
        ValueError: the points do not span an area.
    """
    return _native.convex_hull_2d(np.ascontiguousarray(points, dtype=float))


def support_polygon_qhull(points: np.ndarray) -> np.ndarray:
    """The same hull by scipy's Qhull (the reference of the tests)."""
    xy = np.asarray(points, dtype=float)[:, :2]
    try:
        hull = ConvexHull(xy)
    except QhullError as exc:
        raise ValueError(f"the contact points do not span an area: {exc}") from None
    return xy[hull.vertices]


def weight_bearing(pose: pin.SE3) -> bool:
    """Whether a robot contact surface at ``pose`` (z axis: its outward normal) rests on something within 45°
    of horizontal, so that its corners bound the region the CoM may stand over; a hand flat on a wall does
    not (it can push the robot, not hold it up)."""
    return -float(pose.rotation[2, 2]) >= WEIGHT_BEARING_COS


def contact_support_polygon(contacts: Iterable[tuple[Surface, pin.SE3]]) -> np.ndarray:
    """Support polygon (k, 2) of contact surfaces at their world poses: the hull of the weight-bearing ones'
    corners (of all of them if none bears weight)."""
    placed = list(contacts)
    bearing = [(s, pose) for s, pose in placed if weight_bearing(pose)] or placed
    return support_polygon(np.vstack([s.world_corners(pose) for s, pose in bearing]))


def polygon_centroid(vertices: np.ndarray) -> np.ndarray:
    """Area centroid (2,) of a simple polygon given counter-clockwise (k, 2) vertices [m]."""
    x, y = vertices[:, 0], vertices[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = cross.sum() / 2.0
    if abs(area) < 1e-12:
        return vertices.mean(axis=0)
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * area)


def signed_margin(point: np.ndarray, vertices: np.ndarray) -> float:
    """Distance [m] from a 2D point to the polygon's boundary: > 0 inside, < 0 outside (CCW vertices);
    compiled (:func:`signed_margin_numpy` is the same in numpy, the tests' reference)."""
    return float(_native.signed_margin(np.ascontiguousarray(point[:2], dtype=float),
                                       np.ascontiguousarray(vertices, dtype=float)))


def signed_margin_numpy(point: np.ndarray, vertices: np.ndarray) -> float:
    """:func:`signed_margin` in numpy."""
    p = np.asarray(point, dtype=float)[:2]
    a = vertices
    b = np.roll(vertices, -1, axis=0)
    edge = b - a
    length = np.linalg.norm(edge, axis=1)
    # signed distance to each edge's supporting line (positive on the interior side of a CCW polygon)
    inside = (edge[:, 0] * (p[1] - a[:, 1]) - edge[:, 1] * (p[0] - a[:, 0])) / length
    if (inside >= 0).all():
        return float(inside.min())
    t = np.clip(((p - a) * edge).sum(axis=1) / length**2, 0.0, 1.0)
    nearest = a + t[:, None] * edge
    return -float(np.min(np.linalg.norm(nearest - p, axis=1)))
