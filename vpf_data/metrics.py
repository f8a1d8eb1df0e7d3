"""Closed-loop path-following metrics (paper Sec. 3.4), plus completion.

    from vpf_data.metrics import path_metrics
    path_metrics(flown_xy, path.waypoints)   # {"mean_waypoints_min_distance_m": ..., ...}

- Mean Waypoints Minimum Distance (MWMD): for each desired waypoint, the minimum distance the
  flown path came to it; averaged over waypoints.
- Mean Cross Track Distance (MCTD): for each flown position, the distance to the desired path
  near it: the closer of the two segments meeting at the waypoint nearest to the position (the
  paper's "next two closest waypoints"); averaged over flown positions.
- Completion: the fraction of waypoints reached, by the flight model's tracking rule.
"""

from __future__ import annotations

import numpy as np

from vpf_data.geometry import points_segment_distance


def mean_waypoints_min_distance(flown_xy: np.ndarray, waypoints: np.ndarray) -> float:
    flown_xy, waypoints = np.asarray(flown_xy, dtype=np.float64), np.asarray(waypoints, dtype=np.float64)
    d = np.linalg.norm(waypoints[:, None, :] - flown_xy[None, :, :], axis=2)
    return float(d.min(axis=1).mean())


def cross_track_distances(flown_xy: np.ndarray, waypoints: np.ndarray) -> np.ndarray:
    """Per-position cross-track distance (see module docstring)."""
    flown_xy, waypoints = np.asarray(flown_xy, dtype=np.float64), np.asarray(waypoints, dtype=np.float64)
    n = len(waypoints)
    nearest = np.argmin(np.linalg.norm(flown_xy[:, None, :] - waypoints[None, :, :], axis=2), axis=1)
    seg_d = np.stack([points_segment_distance(flown_xy, waypoints[i], waypoints[i + 1]) for i in range(n - 1)], axis=1)
    before = seg_d[np.arange(len(flown_xy)), np.clip(nearest - 1, 0, n - 2)]
    after = seg_d[np.arange(len(flown_xy)), np.clip(nearest, 0, n - 2)]
    return np.minimum(before, after)


def mean_cross_track_distance(flown_xy: np.ndarray, waypoints: np.ndarray) -> float:
    return float(cross_track_distances(flown_xy, waypoints).mean())


def completion(reached_index: int, n_waypoints: int) -> float:
    """Fraction of waypoints reached; `reached_index` is the tracker's target index at the end
    (the start waypoint counts as reached, a finished path has index == n_waypoints)."""
    return min(reached_index, n_waypoints) / n_waypoints


def path_metrics(flown_xy: np.ndarray, waypoints: np.ndarray, reached_index: int | None = None) -> dict:
    flown_xy = np.asarray(flown_xy, dtype=np.float64).reshape(-1, 2)
    out = {
        "mean_waypoints_min_distance_m": mean_waypoints_min_distance(flown_xy, waypoints),
        "mean_cross_track_m": mean_cross_track_distance(flown_xy, waypoints),
        "max_cross_track_m": float(cross_track_distances(flown_xy, waypoints).max()),
        "distance_flown_m": float(np.linalg.norm(np.diff(flown_xy, axis=0), axis=1).sum()),
    }
    if reached_index is not None:
        out["completion"] = completion(reached_index, len(waypoints))
    return out
