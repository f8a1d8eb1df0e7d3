"""Closed-loop rollout: the policy steers from camera images alone, through the one flight model.

    result = rollout(policy_fn, path, camera)   # policy_fn(frame, drone, tracker) -> yaw command (rad)

A learned policy only looks at the frame; the drone and tracker are passed so that reference
controllers (the expert oracle, a constant policy) can be flown through the very same loop.

Each step: render the onboard camera at the drone's pose, ask the policy for a yaw, turn by it
(optionally clipped to a maximum turn), move 0.2 m along the heading at fixed altitude. The
flight ends when the final waypoint is reached (within the capture radius *or* passed: crossing
the line through it perpendicular to the last segment, so a drone that misses the stop circle
does not fly on into unseen terrain), when the step budget runs out (budget_factor x the steps
the optimal path needs), or when the drone is lost (cross-track distance > lost_distance).
Metrics cover the flight up to that end, so there is no tail beyond the final waypoint.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import torch

from vpf_data.flight import Drone, FlightConfig, default_step_budget, fly
from vpf_data.metrics import cross_track_distances, path_metrics
from vpf_policy.configuration_vpf import IMAGE_KEY


@dataclass
class RolloutResult:
    metrics: dict
    states: np.ndarray  # (T, 4) poses before each step
    predictions: np.ndarray  # (T,) the policy's yaw commands
    labels: np.ndarray  # (T,) the expert's true yaw at each pose
    end_reason: str
    extra: dict = field(default_factory=dict)


def policy_fn_from(policy, preprocessor, postprocessor) -> Callable[..., float]:
    """Wrap a LeRobot policy and its processors as frame (H, W, 3) uint8 -> yaw (pose unused)."""

    @torch.no_grad()
    def fn(frame: np.ndarray, drone=None, tracker=None) -> float:
        image = torch.from_numpy(frame).permute(2, 0, 1).float().div_(255.0)  # as LeRobot's loader gives it
        batch = preprocessor({IMAGE_KEY: image})
        return float(postprocessor(policy.select_action(batch)).reshape(-1)[0])

    return fn


def rollout(policy_fn: Callable[..., float], path, camera, flight: FlightConfig = FlightConfig(),
            start_offset=(0.0, 0.0), start_heading_offset: float = 0.0, budget_factor: float = 3.0,
            lost_distance: float = 10.0, logger=None) -> RolloutResult:
    drone = Drone.at_start(path, flight, offset=tuple(start_offset), heading_offset=start_heading_offset)
    predictions = []

    def steer(d: Drone, tracker) -> float:
        frame = camera.render(d.state)
        cmd = policy_fn(frame, d, tracker)
        predictions.append(cmd)
        steer.frame = frame
        return cmd

    def on_step(t, d, tracker, cmd, label):
        if logger is not None:
            xt = float(cross_track_distances(d.pos[None], path.waypoints)[0])
            logger.log_step(t, d.state, steer.frame, cmd, label, xt, camera.spec.hfov_deg)

    t0 = time.perf_counter()
    flight_out = fly(path, steer, flight, drone=drone, max_steps=default_step_budget(path, flight, budget_factor),
                     lost_distance=lost_distance, on_step=on_step)
    seconds = time.perf_counter() - t0
    # Positions flown: every pose plus the final one (the step that reached the last waypoint).
    flown = np.vstack([flight_out.states[:, :2], flight_out.final_state[None, :2]])
    m = path_metrics(flown, path.waypoints, reached_index=flight_out.reached_index)
    steps = len(flight_out.states)
    m.update({"steps": steps, "end_reason": flight_out.end_reason, "completed": flight_out.end_reason == "completed",
              "control_rate_hz": steps / seconds if seconds > 0 else float("nan"), "wall_time_s": seconds})
    return RolloutResult(m, flight_out.states, np.array(predictions, dtype=np.float32), flight_out.labels,
                         flight_out.end_reason)
