"""Planar geometry shared by paths, the flight model and the metrics.

    from vpf_data.geometry import wrap_to_pi, point_segment_distance

Conventions: metres and radians, z up, yaw measured from +x towards +y,
angles wrapped to [-pi, pi).
"""

from __future__ import annotations

import math

import numpy as np


def wrap_to_pi(angle):
    """Wrap an angle (scalar or array) to [-pi, pi)."""
    wrapped = (np.asarray(angle, dtype=np.float64) + math.pi) % (2.0 * math.pi) - math.pi
    # Just below -pi, (angle + pi) is a tiny negative number whose modulo rounds up to 2*pi:
    # fold that pi back to -pi so the result is always in [-pi, pi).
    wrapped = np.where(wrapped >= math.pi, wrapped - 2.0 * math.pi, wrapped)
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


def bearing(src, dst) -> float:
    """Yaw of the direction from point `src` to point `dst`."""
    return math.atan2(float(dst[1]) - float(src[1]), float(dst[0]) - float(src[0]))


def heading_vector(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw), math.sin(yaw)])


def point_segment_distance(p, a, b) -> float:
    """Euclidean distance from point p to the closed segment [a, b]."""
    p, a, b = (np.asarray(v, dtype=np.float64) for v in (p, a, b))
    ab = b - a
    denom = float(ab @ ab)
    t = 0.0 if denom == 0.0 else min(1.0, max(0.0, float((p - a) @ ab) / denom))
    return float(np.linalg.norm(p - (a + t * ab)))


def points_segment_distance(points: np.ndarray, a, b) -> np.ndarray:
    """Vectorised `point_segment_distance` for an (N, 2) array of points."""
    points = np.asarray(points, dtype=np.float64)
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    ab = b - a
    denom = float(ab @ ab)
    if denom == 0.0:
        return np.linalg.norm(points - a, axis=1)
    t = np.clip((points - a) @ ab / denom, 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def segment_segment_distance(a, b, c, d) -> float:
    """Shortest distance between segments [a, b] and [c, d] (0 when they cross)."""
    if segments_intersect(a, b, c, d):
        return 0.0
    return min(
        point_segment_distance(a, c, d),
        point_segment_distance(b, c, d),
        point_segment_distance(c, a, b),
        point_segment_distance(d, a, b),
    )


def _orient(a, b, c) -> float:
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def segments_intersect(a, b, c, d) -> bool:
    """True when closed segments [a, b] and [c, d] share a point."""
    o1, o2, o3, o4 = _orient(a, b, c), _orient(a, b, d), _orient(c, d, a), _orient(c, d, b)
    if (o1 > 0) != (o2 > 0) and (o3 > 0) != (o4 > 0) and o1 != 0 and o2 != 0 and o3 != 0 and o4 != 0:
        return True
    # Collinear / touching cases: fall back to distances.
    eps = 1e-12
    return (
        (abs(o1) < eps and point_segment_distance(c, a, b) < 1e-9)
        or (abs(o2) < eps and point_segment_distance(d, a, b) < 1e-9)
        or (abs(o3) < eps and point_segment_distance(a, c, d) < 1e-9)
        or (abs(o4) < eps and point_segment_distance(b, c, d) < 1e-9)
    )
