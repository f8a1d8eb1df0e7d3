"""vpf_data.flight: kinematics, the tracking rule, the true-yaw label, the expert and the jitter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vpf_data.flight import (AugmentedCopy, Drone, FlightConfig, JitterConfig, WaypointTracker, augmented_copy,
                             default_step_budget, expert_walk, fly, oracle_policy, true_yaw)
from vpf_data.geometry import wrap_to_pi
from vpf_data.metrics import cross_track_distances
from vpf_data.paths import REFERENCE_PATHS, Path

PI = math.pi
L_PATH = Path("L", "blocks", np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]))


@pytest.fixture(scope="module")
def walks():
    return {name: expert_walk(p) for name, p in REFERENCE_PATHS.items()}


def _turns(path):
    return np.abs(wrap_to_pi(np.diff(path.segment_headings)))


# ---------------------------------------------------------------- kinematics

def test_drone_act_steps_along_the_new_heading():
    d = Drone(1.0, 2.0, 2.5, 0.0)
    d.act(0.0)
    assert (d.x, d.y, d.z, d.yaw) == pytest.approx((1.2, 2.0, 2.5, 0.0))
    d.act(PI / 2)  # turn first, then step
    assert (d.x, d.y, d.yaw) == pytest.approx((1.2, 2.2, PI / 2))
    d.act(-3 * PI / 4)
    assert (d.x, d.y, d.yaw) == pytest.approx((1.2 + 0.2 * math.cos(-PI / 4), 2.2 + 0.2 * math.sin(-PI / 4), -PI / 4))
    np.testing.assert_array_equal(d.state, np.array([d.x, d.y, 2.5, d.yaw], dtype=np.float32))
    assert d.state.dtype == np.float32


def test_drone_heading_is_wrapped():
    d = Drone(0.0, 0.0, 1.0, 3.0)
    d.act(0.5)
    assert d.yaw == pytest.approx(3.5 - 2 * PI)
    assert -PI <= d.yaw < PI


def test_drone_max_turn_clips_the_command_and_step_length():
    d = Drone(0.0, 0.0, 2.0, 0.0, FlightConfig(step=0.5, max_turn=0.1))
    d.act(1.0)
    assert d.yaw == pytest.approx(0.1)
    assert (d.x, d.y) == pytest.approx((0.5 * math.cos(0.1), 0.5 * math.sin(0.1)))
    d.act(-5.0)
    assert d.yaw == pytest.approx(0.0)
    d.act(0.05)  # inside the limit: unchanged
    assert d.yaw == pytest.approx(0.05)


def test_drone_at_start_with_offsets():
    north = Path("n", "blocks", np.array([[3.0, 4.0], [3.0, 14.0]]))
    d = Drone.at_start(north)
    assert (d.x, d.y, d.z, d.yaw) == pytest.approx((3.0, 4.0, 2.5, PI / 2))
    # (along, lateral): along the start heading (+y), lateral to its left (-x).
    d = Drone.at_start(north, offset=(1.0, 2.0), heading_offset=0.3)
    assert (d.x, d.y, d.yaw) == pytest.approx((1.0, 5.0, PI / 2 + 0.3))


# ---------------------------------------------------------------- the label

@pytest.mark.parametrize("pos, heading, target, expected", [
    ((0, 0), 0.0, (1, 1), PI / 4),
    ((0, 0), 0.0, (0, -5), -PI / 2),
    ((0, 0), 0.0, (-1, 0), -PI),           # straight behind: -pi, never +pi
    ((2, 2), PI / 2, (2, 7), 0.0),
    ((0, 0), 3.0, (math.cos(-3.0), math.sin(-3.0)), 2 * PI - 6.0),  # the short way round
    ((1, 1), -PI / 2, (0, 1), -PI / 2),
])
def test_true_yaw_closed_form(pos, heading, target, expected):
    assert true_yaw(pos, heading, target) == pytest.approx(expected, abs=1e-12)


def test_true_yaw_with_float32_inputs_is_double_precision_maths():
    pos, heading, target = np.float32([10.1, -3.3]), np.float32(1.234567), (20.0, 5.0)
    expected = math.atan2(5.0 - float(pos[1]), 20.0 - float(pos[0])) - float(heading)
    assert true_yaw(pos, heading, target) == pytest.approx(expected, abs=1e-13)  # float32 maths: ~1e-7 off


# ---------------------------------------------------------------- tracking rule

def test_tracker_capture_radius():
    t = WaypointTracker(L_PATH.waypoints, capture_radius=1.0)
    assert t.target_for((5.0, 0.0)) == 1
    assert t.target_for((9.0, 0.0)) == 2          # exactly on the radius counts
    assert t.target_for((9.0 - 1e-9, 0.0)) == 1
    assert t.target_for((9.5, 0.5)) == 2
    assert t.target_for((9.0, 2.0)) == 1          # sqrt(5) away, not past the perpendicular
    assert t.index == 1                           # target_for does not update


def test_tracker_perpendicular_crossing():
    t = WaypointTracker(L_PATH.waypoints, capture_radius=1.0)
    # Passing waypoint 1 at 3 m: the line x = 10 (perpendicular to the incoming segment) is crossed.
    assert t.target_for((9.99, 3.0)) == 1
    assert t.target_for((10.0, 3.0)) == 2
    assert t.target_for((10.5, -3.0)) == 2
    # Waypoint 2's perpendicular is y = 10 (incoming segment points +y).
    assert t.target_for((14.0, 10.0)) == 3


def test_tracker_update_is_monotone_and_final_waypoint_ends():
    t = WaypointTracker(L_PATH.waypoints, capture_radius=1.0)
    assert t.update((9.5, 0.0)) == 2 and t.index == 2
    assert t.update((0.0, 0.0)) == 2              # never goes back
    assert not t.done
    assert t.update((10.0, 9.2)) == 3 and t.done  # within the radius of the last waypoint
    t = WaypointTracker(L_PATH.waypoints, capture_radius=0.5, index=2)
    assert t.update((13.0, 10.5)) == 3 and t.done  # or past its perpendicular


# ---------------------------------------------------------------- fly / expert

def test_expert_on_a_hand_made_path_closed_form():
    f = expert_walk(L_PATH, FlightConfig(capture_radius=1.0))
    assert f.end_reason == "completed"
    # 45 straight steps reach x = 9.0 (the capture radius of waypoint 1): 9.0 / 0.2 = 45 poses on the first leg.
    assert (f.targets == 1).sum() == 45
    np.testing.assert_allclose(f.states[:45, 0], np.arange(45) * 0.2, atol=1e-5)
    np.testing.assert_array_equal(f.states[:45, 1], 0.0)
    np.testing.assert_allclose(f.labels[:45], 0.0, atol=1e-6)
    # At (9, 0) it turns onto the bearing of (10, 10).
    assert f.labels[45] == pytest.approx(math.atan2(10.0, 1.0), abs=1e-6)
    assert f.targets[45] == 2
    assert np.linalg.norm(f.final_state[:2] - [10.0, 10.0]) <= 1.0
    assert f.states.dtype == np.float32 and f.labels.dtype == np.float32 and f.targets.dtype == np.int64


def test_fly_budget_and_lost():
    spin = lambda drone, tracker: 0.3  # noqa: E731  (circles on the spot)
    f = fly(L_PATH, spin, max_steps=50)
    assert f.end_reason == "budget" and len(f.states) == 50
    calls = []

    def left_then_straight(drone, tracker):
        calls.append(1)
        return PI / 2 if len(calls) == 1 else 0.0

    f = fly(L_PATH, left_then_straight, lost_distance=2.1)
    assert f.end_reason == "lost"
    # Flying +y from the start: lost once the cross-track exceeds 2.1 m, at y = 2.2 after 11 steps.
    assert len(f.states) == 11
    assert f.final_state[1] == pytest.approx(2.2)
    assert default_step_budget(L_PATH) == math.ceil(3 * 20.0 / 0.2)


def test_fly_calls_on_step_with_label_before_the_move():
    calls = []
    fly(L_PATH, oracle_policy, on_step=lambda t, d, tr, cmd, label: calls.append((t, d.x, cmd, label)), max_steps=3)
    assert [c[0] for c in calls] == [0, 1, 2]
    assert [c[1] for c in calls] == pytest.approx([0.0, 0.2, 0.4])
    assert all(c[2] == c[3] for c in calls)  # the oracle's command is the label


@pytest.mark.parametrize("name", list(REFERENCE_PATHS))
def test_expert_walk_follows_every_reference_path(walks, name):
    p, f, cfg = REFERENCE_PATHS[name], walks[name], FlightConfig()
    assert f.end_reason == "completed"
    n = len(f.labels)
    # About one pose per 0.2 m (corners are cut inside the capture radius, so a little fewer).
    assert p.distance / cfg.step - 3 * len(p.waypoints) < n <= math.ceil(p.distance / cfg.step)
    turns = _turns(p)
    corners = int((turns > 1e-2).sum())
    # Labels are small: the first pose already faces the first segment and the expert turns
    # exactly onto each new bearing. A corner needs one real turn (where its target switches) and
    # one small correction (from the cut chord onto the next segment); nothing else turns.
    assert f.labels[0] == pytest.approx(0.0, abs=1e-6)
    assert np.abs(f.labels).max() <= turns.max() + 1e-3
    assert (np.abs(f.labels) > 0.2).sum() == corners
    assert (np.abs(f.labels) > 0.02).sum() <= 2 * corners
    # Positions on the path: the target switches within the capture radius before a corner and
    # the drone flies the chord, so the cross-track never exceeds capture_radius * sin(turn).
    xy = np.vstack([f.states[:, :2], f.final_state[None, :2]]).astype(np.float64)
    ct = cross_track_distances(xy, p.waypoints)
    assert ct.max() <= cfg.capture_radius * math.sin(turns.max()) + 1e-3
    assert np.median(ct) < 0.05
    # Every waypoint is approached within the capture radius.
    wp_min = np.linalg.norm(p.waypoints[:, None] - xy[None], axis=2).min(axis=1)
    assert wp_min.max() <= cfg.capture_radius + 1e-4
    # Targets only move forward, one waypoint at a time.
    assert set(np.diff(f.targets)) <= {0, 1} and f.targets[0] == 1 and f.targets[-1] == len(p.waypoints) - 1
    # The labels are the true yaw at the recorded poses (float32 poses: 1e-5).
    re = [true_yaw(s[:2], s[3], p.waypoints[t]) for s, t in zip(f.states, f.targets)]
    np.testing.assert_allclose(re, f.labels, atol=1e-5)


@pytest.mark.parametrize("name", ["path1", "path4"])
def test_expert_walk_without_capture_radius_stays_within_one_step(name):
    """Only the perpendicular-crossing clause: the drone overshoots a corner by under one step, so
    its cross-track stays below step * sin(turn)."""
    p = REFERENCE_PATHS[name]
    cfg = FlightConfig(capture_radius=1e-9)
    f = expert_walk(p, cfg)
    assert f.end_reason == "completed"
    ct = cross_track_distances(f.states[:, :2].astype(np.float64), p.waypoints)
    assert ct.max() <= cfg.step * math.sin(_turns(p).max()) + 1e-4
    # The last step ends past the final waypoint by less than one step.
    assert np.linalg.norm(f.final_state[:2] - p.waypoints[-1]) < cfg.step


# ---------------------------------------------------------------- augmented copies

def test_augmented_copy_is_deterministic_for_a_seed(walks):
    p = REFERENCE_PATHS["path1"]
    a = augmented_copy(p, [0, 0, 3], walk=walks["path1"])
    b = augmented_copy(p, [0, 0, 3])  # the walk recomputed
    assert isinstance(a, AugmentedCopy)
    for field in ("states", "targets", "labels"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    c = augmented_copy(p, [0, 0, 4], walk=walks["path1"])
    m = min(len(a.states), len(c.states))
    assert not np.array_equal(a.states[:m], c.states[:m])
    assert np.abs(a.states[:m, :2] - c.states[:m, :2]).mean() > 0.3


def test_augmented_copy_without_jitter_is_the_walk(walks):
    p = REFERENCE_PATHS["path2"]
    a = augmented_copy(p, 0, JitterConfig(0.0, 0.0), walk=walks["path2"])
    np.testing.assert_array_equal(a.states, walks["path2"].states)
    np.testing.assert_array_equal(a.targets, walks["path2"].targets)
    np.testing.assert_allclose(a.labels, walks["path2"].labels, atol=1e-5)


@pytest.mark.parametrize("name", list(REFERENCE_PATHS))
def test_jitter_statistics(walks, name):
    p, w = REFERENCE_PATHS[name], walks[name]
    a = augmented_copy(p, [7, 0, 0], walk=w)
    n = len(w.states)
    # Only poses jittered past the final waypoint are dropped: at most the last few metres.
    assert n - 15 <= len(a.states) <= n
    m = n - 15  # before any dropped pose, copy pose k is walk pose k
    d = a.states[:m].astype(np.float64) - w.states[:m]
    assert np.abs(d[:, :2]).max() <= 1.0 + 1e-5
    dyaw = wrap_to_pi(d[:, 3])
    assert np.abs(dyaw).max() <= 0.1 + 1e-5
    np.testing.assert_array_equal(a.states[:, 2], p.altitude)
    # Uniform on [-1, 1] and [-0.1, 0.1]: mean 0, std 1/sqrt(3) of the range, both ends reached.
    for v, r in ((d[:, 0], 1.0), (d[:, 1], 1.0), (dyaw, 0.1)):
        assert abs(v.mean()) < 0.08 * r
        assert v.std() == pytest.approx(r / math.sqrt(3), rel=0.06)
        assert v.max() > 0.95 * r and v.min() < -0.95 * r
    # x and y are drawn independently.
    assert abs(np.corrcoef(d[:, 0], d[:, 1])[0, 1]) < 0.1


@pytest.mark.parametrize("name", list(REFERENCE_PATHS))
def test_labels_of_sixteen_jittered_copies(walks, name):
    p, w = REFERENCE_PATHS[name], walks[name]
    tracker = WaypointTracker(p.waypoints)
    labels = []
    for k in range(16):
        a = augmented_copy(p, [0, 0, k], walk=w)
        assert a.states.dtype == np.float32 and a.labels.dtype == np.float32 and a.targets.dtype == np.int64
        # The label is exactly the true yaw recomputed from the stored pose and its target.
        re = np.array([true_yaw(s[:2], s[3], p.waypoints[t]) for s, t in zip(a.states, a.targets)], np.float32)
        np.testing.assert_array_equal(re, a.labels)
        # Each target obeys the tracking rule: not yet reached from the pose.
        assert not any(tracker.reached(s[:2], int(t)) for s, t in zip(a.states, a.targets))
        assert (a.targets >= 1).all() and (a.targets < len(p.waypoints)).all()
        assert ((a.labels >= -PI) & (a.labels < PI)).all()
        labels.append(a.labels)
    labels = np.concatenate(labels)
    assert (np.abs(labels) > 1.5).mean() < 0.005


def test_turn_limited_expert_rounds_its_corners():
    from vpf_data.flight import FlightConfig, expert_walk
    from vpf_data.geometry import wrap_to_pi
    from vpf_data.paths import get_path

    walk = expert_walk(get_path("path1"), FlightConfig(max_turn=0.15))
    turns = np.abs(wrap_to_pi(np.diff(walk.states[:, 3].astype(np.float64))))
    assert walk.end_reason == "completed"
    assert turns.max() <= 0.15 + 1e-5
    assert (turns > 0.14).sum() >= 5  # the 0.8-1 rad corners take several limited steps each


def test_expert_max_turn_is_validated(tmp_path):
    from conftest import make_cfg
    from vpf_data.record import record_from_cfg

    cfg = make_cfg("camera=tiny", "flight.expert_max_turn=0", f"dataset.root={tmp_path / 'ds'}")
    with pytest.raises(ValueError, match="flight.expert_max_turn must be > 0"):
        record_from_cfg(cfg, progress=False)
    assert not (tmp_path / "ds").exists()
