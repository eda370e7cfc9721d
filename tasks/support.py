"""Support polygon of the active contacts: the hull h[E1] the CoM task aims at, and CoM margins."""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError


def support_polygon(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise vertices (k, 2) of the convex hull of points' ground projections (n, 2|3)."""
    xy = np.asarray(points, dtype=float)[:, :2]
    try:
        hull = ConvexHull(xy)
    except QhullError as exc:
        raise ValueError(f"the contact points do not span an area: {exc}") from None
    return xy[hull.vertices]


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
    """Distance [m] from a 2D point to the polygon's boundary: > 0 inside, < 0 outside (CCW vertices)."""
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
