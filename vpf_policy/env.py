"""The gymnasium environment: fly a path by yaw commands, seeing only the onboard camera.

    import gymnasium as gym, vpf_policy.env                       # registers vpf/PathFollowing-v0
    env = gym.make("vpf/PathFollowing-v0", path="path1", camera="tiny")
    obs, info = env.reset(seed=0)          # obs["pixels"]["front"]: (H, W, 3) uint8, obs["agent_pos"]: [x, y, z, yaw]
    obs, reward, terminated, truncated, info = env.step([yaw_cmd])

The drone moves only through the one flight model (`vpf_data.flight`: `Drone.act`,
`WaypointTracker.update`), so the env, recording and `vpf-eval` fly identically.

- Action: `Box(-pi, pi, (1,))`, the yaw command in rad (the policy's `action`).
- Observation: `{"pixels": {"front": frame}, "agent_pos": [x, y, z, yaw]}`; lerobot-eval maps it
  to `observation.images.front` and `observation.state` (the state is for analysis only).
- Reward: minus the cross-track distance (m) of the pose after the step
  (`vpf_data.metrics.cross_track_distances`).
- `terminated` when the path is completed (the tracker passed the final waypoint);
  `truncated` when the step budget (`budget_factor` x the optimal path's steps,
  `vpf_data.flight.default_step_budget`) is spent, or when lost (cross-track > `lost_distance`).
- `info`: `is_success` (path completed), `next_waypoint` (the tracker's target index),
  `cross_track_m`, `steps`; `end_reason` ("completed" | "lost" | "budget") once the episode ends.

The gymnasium registration's `max_episode_steps` (10000) is only a backstop for LeRobot, which
needs one; the env ends itself at its own budget (`VPFEnvConfig` passes that budget to
`gym.make` as `max_episode_steps`, so both coincide under lerobot-eval).

LeRobot (`lerobot-eval --env.type=vpf --env.discover_packages_path=vpf_policy`) uses
`vpf_policy.env_config.VPFEnvConfig`.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from vpf_data.camera import camera_spec, get_camera
from vpf_data.flight import Drone, FlightConfig, WaypointTracker, default_step_budget
from vpf_data.metrics import cross_track_distances
from vpf_data.paths import Path

ENV_ID = "vpf/PathFollowing-v0"
REGISTERED_MAX_EPISODE_STEPS = 10000  # backstop only: path4's own budget is 6190 steps
RENDER_FPS = 10  # the datasets' fps: one 0.2 m step per frame


def resolve_env_path(path: str = "path1", scene: str | None = None, scene_seed: int = 0,
                     path_file: str | None = None) -> Path:
    """The path an env flies, checked against its scene, as the Hydra apps resolve it.

    `path_file` (CSV/YAML waypoints) selects a custom path (then `scene` is needed unless the
    file names one); otherwise `path` names a registered path and `scene` may override its scene.
    """
    from omegaconf import OmegaConf

    from vpf_data.config import resolve_path

    custom = path_file is not None or path == "custom"
    cfg = OmegaConf.create({
        "path": {"name": "custom" if custom else path, "file": path_file, "scene": scene if custom else None,
                 "altitude": None, "start_heading": None},
        "scene": {"name": scene or "auto", "seed": int(scene_seed)},
    })
    if not custom:
        from vpf_data.paths import get_path

        cfg.path.scene = get_path(path).scene
    return resolve_path(cfg)


class VPFPathEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": RENDER_FPS}

    def __init__(self, path: str = "path1", scene_seed: int = 0, camera="cpu", step: float = FlightConfig.step,
                 capture_radius: float = FlightConfig.capture_radius, max_turn: float | None = None, budget_factor: float = 3.0,
                 lost_distance: float = 10.0, start_jitter=(0.0, 0.0), path_file: str | None = None,
                 scene: str | None = None, render_mode: str | None = "rgb_array"):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        if not step > 0:
            raise ValueError(f"step must be > 0, got {step}")
        if not budget_factor > 0:
            raise ValueError(f"budget_factor must be > 0, got {budget_factor}")
        if not lost_distance > 0:
            raise ValueError(f"lost_distance must be > 0, got {lost_distance}")
        jitter = tuple(float(v) for v in start_jitter)
        if len(jitter) != 2 or min(jitter) < 0:
            raise ValueError(f"start_jitter must be (lateral_m, heading_rad) >= 0, got {start_jitter}")
        self.render_mode = render_mode
        self.path = resolve_env_path(path, scene, scene_seed, path_file)
        self.task = f"{self.path.scene}/{self.path.name}"  # LeRobot passes it to the policy (unused by vpf)
        self.scene_seed = int(scene_seed)
        self.flight = FlightConfig(step=float(step), capture_radius=float(capture_radius),
                                   max_turn=None if max_turn is None else float(max_turn))
        self.budget = default_step_budget(self.path, self.flight, float(budget_factor))
        self.lost_distance = float(lost_distance)
        self.start_jitter = jitter
        self.spec_camera = camera_spec(camera)
        self._camera_name = camera
        self._camera = None  # created on first render (one GL context per process, shared)
        h, w = self.spec_camera.height, self.spec_camera.width
        self.observation_space = spaces.Dict({
            "pixels": spaces.Dict({"front": spaces.Box(0, 255, (h, w, 3), np.uint8)}),
            "agent_pos": self._pose_space(),
        })
        self.action_space = spaces.Box(-math.pi, math.pi, (1,), np.float32)
        self.drone: Drone | None = None
        self.tracker: WaypointTracker | None = None
        self.steps = 0
        self._frame: np.ndarray | None = None

    # ---------------------------------------------------------------- helpers
    def _pose_space(self) -> spaces.Box:
        """[x, y, z, yaw] bounds: the path's box widened by how far a pose can stray before the
        episode ends (lost_distance, one more step, the start jitter), z around the fixed altitude, yaw in [-pi, pi]."""
        margin = self.lost_distance + self.flight.step + self.start_jitter[0] + 1.0
        lo, hi = self.path.waypoints.min(axis=0) - margin, self.path.waypoints.max(axis=0) + margin
        alt = self.path.altitude  # fixed; the z bounds are loose only so that low < high
        dz = abs(alt) + 1.0
        return spaces.Box(np.array([lo[0], lo[1], alt - dz, -math.pi], dtype=np.float32),
                          np.array([hi[0], hi[1], alt + dz, math.pi], dtype=np.float32), dtype=np.float32)

    @property
    def camera(self):
        if self._camera is None:
            if isinstance(self._camera_name, str):
                self._camera = get_camera(self.path.scene, self._camera_name, self.scene_seed)
            else:  # a CameraSpec: not cacheable by name
                from vpf_data.camera import OnboardCamera
                from vpf_data.scenes import make_scene

                self._camera = OnboardCamera(make_scene(self.path.scene, self.scene_seed), self.spec_camera)
        return self._camera

    def _observe(self) -> dict:
        self._frame = self.camera.render(self.drone.state)
        return {"pixels": {"front": self._frame}, "agent_pos": self.drone.state}

    def _cross_track(self) -> float:
        return float(cross_track_distances(self.drone.pos[None], self.path.waypoints)[0])

    def _info(self, cross_track: float) -> dict:
        return {"is_success": bool(self.tracker.done), "next_waypoint": int(self.tracker.index),
                "cross_track_m": cross_track, "steps": self.steps}

    # ---------------------------------------------------------------- gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        lateral_max, heading_max = self.start_jitter
        lateral = float(self.np_random.uniform(-lateral_max, lateral_max)) if lateral_max > 0 else 0.0
        heading = float(self.np_random.uniform(-heading_max, heading_max)) if heading_max > 0 else 0.0
        self.drone = Drone.at_start(self.path, self.flight, offset=(0.0, lateral), heading_offset=heading)
        self.tracker = WaypointTracker(self.path.waypoints, self.flight.capture_radius)
        self.tracker.update(self.drone.pos)
        self.steps = 0
        return self._observe(), self._info(self._cross_track())

    def step(self, action):
        if self.drone is None:
            raise RuntimeError("call reset() before step()")
        yaw = np.asarray(action, dtype=np.float64).reshape(-1)
        if yaw.size != 1 or not np.isfinite(yaw[0]):
            raise ValueError(f"action must be one finite yaw command (rad), got {action!r}")
        self.drone.act(float(yaw[0]))
        self.tracker.update(self.drone.pos)
        self.steps += 1
        ct = self._cross_track()
        terminated = self.tracker.done
        lost = ct > self.lost_distance
        out_of_steps = self.steps >= self.budget
        truncated = not terminated and (lost or out_of_steps)
        info = self._info(ct)
        if terminated:
            info["end_reason"] = "completed"
        elif truncated:
            info["end_reason"] = "lost" if lost else "budget"
        return self._observe(), -ct, bool(terminated), bool(truncated), info

    def render(self):
        if self.render_mode is None:
            return None
        if self._frame is None:
            raise RuntimeError("call reset() before render()")
        return self._frame

    def close(self):
        self._camera = None  # the renderer itself is process-wide (vpf_data.camera.get_camera)


def register_env() -> None:
    """Register `vpf/PathFollowing-v0` once (importing this module does it)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="vpf_policy.env:VPFPathEnv",
                     max_episode_steps=REGISTERED_MAX_EPISODE_STEPS)


register_env()
