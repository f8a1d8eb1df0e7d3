"""The one flight model: kinematics, waypoint tracking, the expert and the true-yaw label.

    from vpf_data.flight import fly, expert_walk, augmented_copy
    walk = expert_walk(get_path("path1"))          # the optimal path, 0.2 m steps

Recording, the gym environment and closed-loop evaluation all fly through `Drone` and
`WaypointTracker`; nothing else moves a drone.

Kinematics (paper Sec. 3.2): fixed altitude; each step the heading turns by the commanded yaw
(optionally clipped to a maximum turn) and the drone moves `step` metres along its heading.

Tracking rule (one rule, everywhere): the target is the first waypoint not yet reached, and a
waypoint i counts as reached when the drone is within `capture_radius` of it, *or* has crossed
the line through it perpendicular to the incoming segment (i-1 -> i). The second clause stops a
drone that passes a waypoint at a distance from turning back to it, and keeps labels of jittered
poses from pointing backwards at a waypoint the pose is already past. Reaching the final
waypoint (by either clause) ends the path.

True yaw (the label): wrap_to_pi(bearing(position -> target) - heading).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from vpf_data.geometry import bearing, heading_vector, wrap_to_pi
from vpf_data.metrics import cross_track_distances
from vpf_data.paths import Path


@dataclass(frozen=True)
class FlightConfig:
    step: float = 0.2  # metres moved per step, along the heading (paper: 0.2)
    capture_radius: float = 0.5  # metres: within this of the target, the target is reached
    # (0.5 m: the expert then cuts corners by at most ~0.35 m; 1 m gave a 0.10 m MCTD floor on path1)
    max_turn: float | None = None  # rad per step; None = unlimited, as in the paper


class WaypointTracker:
    """Which waypoint is next, by the tracking rule in the module docstring."""

    def __init__(self, waypoints: np.ndarray, capture_radius: float = 0.5, index: int = 1):
        self.waypoints = np.asarray(waypoints, dtype=np.float64)
        self.capture_radius = capture_radius
        self.index = index  # index of the target waypoint; len(waypoints) once the path is done

    @property
    def done(self) -> bool:
        return self.index >= len(self.waypoints)

    def reached(self, pos, i: int) -> bool:
        wp = self.waypoints
        if np.hypot(*(np.asarray(pos[:2]) - wp[i])) <= self.capture_radius:
            return True
        incoming = wp[i] - wp[i - 1]
        return float((np.asarray(pos[:2]) - wp[i]) @ incoming) >= 0.0

    def target_for(self, pos, index: int | None = None) -> int:
        """Target index for `pos`, starting from `index` (default: the tracker's), without updating."""
        i = self.index if index is None else index
        while i < len(self.waypoints) and self.reached(pos, i):
            i += 1
        return i

    def update(self, pos) -> int:
        self.index = self.target_for(pos)
        return self.index


def true_yaw(pos, heading: float, target_xy) -> float:
    """The label: how far to turn so the heading points at the target waypoint."""
    return float(wrap_to_pi(bearing(pos, target_xy) - float(heading)))  # float(): a float32 heading would make this float32 maths


@dataclass
class Drone:
    """Planar pose at fixed altitude; `act` applies one yaw command and one step."""

    x: float
    y: float
    z: float
    yaw: float
    config: FlightConfig = field(default_factory=FlightConfig)

    @classmethod
    def at_start(cls, path: Path, config: FlightConfig = FlightConfig(), offset=(0.0, 0.0), heading_offset=0.0):
        """At the path's first waypoint with its start heading, plus an optional perturbation.

        `offset` is (along, lateral) metres relative to the start heading.
        """
        h = path.heading0
        along, lateral = offset
        x = path.waypoints[0][0] + along * math.cos(h) - lateral * math.sin(h)
        y = path.waypoints[0][1] + along * math.sin(h) + lateral * math.cos(h)
        return cls(float(x), float(y), path.altitude, float(wrap_to_pi(h + heading_offset)), config)

    @property
    def pos(self) -> np.ndarray:
        return np.array([self.x, self.y])

    @property
    def state(self) -> np.ndarray:
        """[x, y, z, yaw], the dataset's observation.state layout."""
        return np.array([self.x, self.y, self.z, self.yaw], dtype=np.float32)

    def act(self, yaw_cmd: float) -> None:
        turn = float(yaw_cmd)
        if self.config.max_turn is not None:
            turn = max(-self.config.max_turn, min(self.config.max_turn, turn))
        self.yaw = float(wrap_to_pi(self.yaw + turn))
        dx, dy = heading_vector(self.yaw) * self.config.step
        self.x += float(dx)
        self.y += float(dy)


@dataclass
class Flight:
    """Poses flown (before each step), the targets and labels at them, and how the flight ended."""

    states: np.ndarray  # (T, 4) [x, y, z, yaw]
    targets: np.ndarray  # (T,) index of the target waypoint at each pose
    labels: np.ndarray  # (T,) true yaw at each pose
    end_reason: str  # "completed" | "budget" | "lost"
    final_state: np.ndarray  # pose after the last step
    reached_index: int  # tracker's target index at the end (== number of waypoints when completed)


def fly(path: Path, policy: Callable[[Drone, WaypointTracker], float], config: FlightConfig = FlightConfig(),
        drone: Drone | None = None, max_steps: int | None = None, lost_distance: float | None = None,
        on_step: Callable | None = None) -> Flight:
    """Fly `path` with `policy(drone, tracker) -> yaw command` until done, out of steps, or lost.

    `lost_distance`: end when the cross-track distance exceeds it (None: never).
    `on_step(t, drone, tracker, yaw_cmd, label)` is called after each decision, before the move.
    """
    drone = drone or Drone.at_start(path, config)
    tracker = WaypointTracker(path.waypoints, config.capture_radius)
    tracker.update(drone.pos)
    if max_steps is None:
        max_steps = default_step_budget(path, config)
    states, targets, labels = [], [], []
    reason = "budget"
    for t in range(max_steps):
        if tracker.done:
            reason = "completed"
            break
        if lost_distance is not None and cross_track_distances(drone.pos[None], path.waypoints)[0] > lost_distance:
            reason = "lost"
            break
        label = true_yaw(drone.pos, drone.yaw, path.waypoints[tracker.index])
        states.append(drone.state)
        targets.append(tracker.index)
        labels.append(label)
        cmd = policy(drone, tracker)
        if on_step is not None:
            on_step(t, drone, tracker, cmd, label)
        drone.act(cmd)
        tracker.update(drone.pos)
    else:
        if tracker.done:
            reason = "completed"
    return Flight(np.array(states, dtype=np.float32).reshape(-1, 4), np.array(targets, dtype=np.int64),
                  np.array(labels, dtype=np.float32), reason, drone.state, tracker.index)


def default_step_budget(path: Path, config: FlightConfig = FlightConfig(), factor: float = 3.0) -> int:
    """Step budget: `factor` times the steps the optimal path needs."""
    return int(math.ceil(factor * path.distance / config.step))


def oracle_policy(drone: Drone, tracker: WaypointTracker) -> float:
    """The expert: turn exactly onto the bearing of the target (the optimal shortest direction)."""
    return true_yaw(drone.pos, drone.yaw, tracker.waypoints[tracker.index])


def expert_walk(path: Path, config: FlightConfig = FlightConfig()) -> Flight:
    """The optimal path: the expert flying from the start with no noise."""
    return fly(path, oracle_policy, config)


@dataclass(frozen=True)
class JitterConfig:
    position: float = 1.0  # metres: each recorded pose gets U[-position, position] on x and on y
    heading: float = 0.1  # rad: and U[-heading, heading] on its heading


@dataclass
class AugmentedCopy:
    states: np.ndarray  # (T, 4) float32 jittered poses [x, y, z, yaw]
    targets: np.ndarray  # (T,) target waypoint index for each jittered pose
    labels: np.ndarray  # (T,) float32 true yaw at each jittered pose


def augmented_copy(path: Path, seed, jitter: JitterConfig = JitterConfig(),
                   config: FlightConfig = FlightConfig(), walk: Flight | None = None) -> AugmentedCopy:
    """One augmented ("jittered") copy of the optimal path (paper Sec. 3.3).

    Each pose of the optimal walk is perturbed in x, y and heading; its target is the walk's
    target advanced by the tracking rule for the perturbed position, and its label the true yaw
    from the perturbed pose. Deterministic for (path, seed, jitter, config); `seed` is anything
    numpy's default_rng accepts (an int or a list of ints).
    """
    walk = walk if walk is not None else expert_walk(path, config)
    rng = np.random.default_rng(seed)
    n = len(walk.states)
    dxy = rng.uniform(-jitter.position, jitter.position, size=(n, 2))
    dyaw = rng.uniform(-jitter.heading, jitter.heading, size=n)
    tracker = WaypointTracker(path.waypoints, config.capture_radius)
    states = walk.states.astype(np.float64).copy()
    states[:, :2] += dxy
    states[:, 3] = wrap_to_pi(states[:, 3] + dyaw)
    # Poses are stored as float32: round them first, so each target and label is exactly the one
    # recomputed from the stored pose (true_yaw(state[:2], state[3], waypoints[target])).
    states = states.astype(np.float32).astype(np.float64)
    # The final pose may be jittered past the last waypoint; it then has no target. Those poses
    # are dropped (passing the final waypoint ends the path).
    keep, targets, labels = [], [], []
    for k in range(n):
        i = tracker.target_for(states[k, :2], int(walk.targets[k]))
        if i >= len(path.waypoints):
            continue
        keep.append(k)
        targets.append(i)
        labels.append(true_yaw(states[k, :2], states[k, 3], path.waypoints[i]))
    return AugmentedCopy(states[keep].astype(np.float32), np.array(targets, dtype=np.int64),
                         np.array(labels, dtype=np.float32))
