"""vpf_data.metrics: MWMD, MCTD and completion on geometry with closed-form answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vpf_data.flight import FlightConfig, WaypointTracker, expert_walk
from vpf_data.metrics import (completion, cross_track_distances, mean_cross_track_distance,
                              mean_waypoints_min_distance, path_metrics)
from vpf_data.paths import Path

STRAIGHT = np.array([[float(x), 0.0] for x in range(0, 11)])  # (0,0) .. (10,0), 1 m apart


def test_parallel_line_one_metre_off():
    flown = np.stack([np.linspace(0, 10, 101), np.ones(101)], axis=1)
    assert mean_cross_track_distance(flown, STRAIGHT) == pytest.approx(1.0)
    assert mean_waypoints_min_distance(flown, STRAIGHT) == pytest.approx(1.0)
    np.testing.assert_allclose(cross_track_distances(flown, STRAIGHT), 1.0)
    m = path_metrics(flown, STRAIGHT, reached_index=11)
    assert m == pytest.approx({"mean_waypoints_min_distance_m": 1.0, "mean_cross_track_m": 1.0,
                               "max_cross_track_m": 1.0, "distance_flown_m": 10.0, "completion": 1.0})


def test_flown_exactly_on_the_path_scores_zero():
    flown = np.stack([np.linspace(0, 10, 51), np.zeros(51)], axis=1)
    m = path_metrics(flown, STRAIGHT)
    assert m["mean_cross_track_m"] == pytest.approx(0.0, abs=1e-12)
    assert m["mean_waypoints_min_distance_m"] == pytest.approx(0.0, abs=1e-12)
    assert "completion" not in m


def test_waypoint_min_distance_at_known_distances():
    waypoints = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]])
    flown = np.array([[0.0, 3.0], [10.0, -4.0], [20.0, 0.0], [30.0, 0.0]])
    # nearest approach to each waypoint: 3, 4, 0
    assert mean_waypoints_min_distance(flown, waypoints) == pytest.approx(7.0 / 3.0)


def test_cross_track_uses_the_two_segments_at_the_nearest_waypoint():
    # An L: (0,0) -> (10,0) -> (10,10).
    wp = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    pts = np.array([
        [5.0, 2.0],    # beside the first leg: 2
        [12.0, 5.0],   # beside the second leg: 2
        [11.0, -1.0],  # outside the corner: sqrt(2) to (10, 0)
        [9.0, 1.0],    # inside the corner: 1 to either leg
        [-3.0, 4.0],   # before the start: 5 to (0, 0)
        [10.0, 13.0],  # beyond the end: 3
    ])
    np.testing.assert_allclose(cross_track_distances(pts, wp), [2, 2, math.sqrt(2), 1, 5, 3], atol=1e-12)


def test_cross_track_is_local_not_global():
    # The paper's "next two closest waypoints": a point is scored against the two segments that
    # meet at its nearest waypoint, even where another segment passes closer. Here (50, 4) is
    # 4 m from the long first leg but its nearest waypoint is (50, 10), on the last leg: 6 m.
    wp = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 10.0], [50.0, 10.0]])
    np.testing.assert_allclose(cross_track_distances(np.array([[50.0, 4.0], [99.0, 5.0]]), wp), [6.0, 1.0])


def test_two_waypoint_path():
    wp = np.array([[0.0, 0.0], [0.0, 10.0]])
    np.testing.assert_allclose(cross_track_distances(np.array([[3.0, 5.0], [-4.0, 13.0]]), wp), [3.0, 5.0])


def test_completion():
    assert completion(11, 11) == 1.0
    assert completion(12, 11) == 1.0  # clipped
    assert completion(1, 4) == 0.25   # only the start
    assert completion(3, 4) == 0.75


def test_metrics_of_the_expert_walk():
    p = Path("L", "blocks", np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]))
    f = expert_walk(p)
    xy = np.vstack([f.states[:, :2], f.final_state[None, :2]])
    m = path_metrics(xy, p.waypoints, reached_index=len(p.waypoints))
    assert m["completion"] == 1.0
    # The target switches at the first 0.2 m step within the capture radius r of (10, 0), at
    # (10 - c, 0) with c = 0.2 * floor(r / 0.2); the chord from there to (10, 10) passes the
    # corner at c * 10 / hypot(c, 10) (distance from (10, 0) to that line).
    r = FlightConfig().capture_radius
    c = 0.2 * math.floor(r / 0.2 + 1e-9)
    assert m["max_cross_track_m"] < r
    # Poses are 0.2 m apart along the chord, so the nearest one is within
    # sqrt(d^2 + 0.1^2) - d of that continuous minimum d.
    d = c * 10 / math.hypot(c, 10)
    corner = float(np.linalg.norm(xy - [10.0, 0.0], axis=1).min())
    assert d <= corner <= math.hypot(d, 0.1) + 1e-6
    end = float(np.linalg.norm(xy - [10.0, 10.0], axis=1).min())
    assert end <= r
    assert m["mean_waypoints_min_distance_m"] == pytest.approx((0.0 + corner + end) / 3)
    # Tracking rule completion: the tracker at the end has passed all waypoints.
    t = WaypointTracker(p.waypoints)
    for s in xy:
        t.update(s)
    assert t.done
