"""LeRobot env config `vpf`: lets `lerobot-eval` fly a policy in `vpf/PathFollowing-v0`.

    lerobot-eval --env.type=vpf --env.discover_packages_path=vpf_policy --env.task=path1 \\
        --env.camera=cpu --policy.path=CKPT --eval.n_episodes=1 --eval.batch_size=1 \\
        --policy.device=cpu --output_dir=OUT

`--env.discover_packages_path=vpf_policy` makes LeRobot import `vpf_policy` and each of its
modules, which registers this config (type `vpf`), the policy type `vpf` and the gym env.

LeRobot builds the env with `gym.make(cfg.gym_id, **cfg.gym_kwargs)`. Its default gym id is
`gym_<type>/<task>` (a package named `gym_vpf`); this config overrides `package_name` and
`gym_id` so the env lives in `vpf_policy.env` and `task` stays the path name.

Observations map as LeRobot's `preprocess_observation` does: `pixels/front` ->
`observation.images.front` (uint8 HWC -> float CHW in [0, 1]), `agent_pos` -> `observation.state`.
No env-specific processor is needed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_IMAGES, OBS_STATE

from vpf_data.camera import camera_spec
from vpf_data.flight import FlightConfig, default_step_budget
from vpf_policy.env import ENV_ID, RENDER_FPS, resolve_env_path


@EnvConfig.register_subclass("vpf")
@dataclass
class VPFEnvConfig(EnvConfig):
    task: str | None = "path1"  # a registered path (path1..path4), or "custom" with path_file
    fps: int = RENDER_FPS
    camera: str = "cpu"  # camera preset: paper (512x288), cpu (256x144), tiny (64x36); match the policy's
    scene: str | None = None  # None: the path's own scene (needed for a custom path without one in its file)
    scene_seed: int = 0
    path_file: str | None = None  # CSV / YAML waypoints: a custom path
    step: float = FlightConfig.step  # metres per step (paper: 0.2)
    capture_radius: float = FlightConfig.capture_radius  # metres (see vpf_data/flight.py)
    max_turn: float | None = None  # rad per step; None = unlimited (paper)
    budget_factor: float = 3.0  # step budget = factor x the optimal path's steps
    lost_distance: float = 10.0  # end the episode when the cross-track distance exceeds this (m)
    start_jitter_lateral: float = 0.0  # reset draws a lateral offset U[-a, a] m ...
    start_jitter_heading: float = 0.0  # ... and a heading offset U[-b, b] rad (seeded by --seed)
    episode_length: int | None = None  # TimeLimit for lerobot; None = the env's own step budget
    render_mode: str = "rgb_array"
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(
        default_factory=lambda: {
            ACTION: ACTION,
            "agent_pos": OBS_STATE,
            "pixels/front": f"{OBS_IMAGES}.front",
        }
    )

    def __post_init__(self):
        spec = camera_spec(self.camera)  # a clear error for an unknown preset
        self.features = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(1,)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(4,)),
            "pixels/front": PolicyFeature(type=FeatureType.VISUAL, shape=(spec.height, spec.width, 3)),
        }

    @property
    def package_name(self) -> str:
        return "vpf_policy.env"  # imported by make_env when the gym id is not registered yet

    @property
    def gym_id(self) -> str:
        return ENV_ID

    def step_budget(self) -> int:
        path = resolve_env_path(self.task or "path1", self.scene, self.scene_seed, self.path_file)
        return default_step_budget(path, FlightConfig(step=self.step), self.budget_factor)

    @property
    def gym_kwargs(self) -> dict:
        return {
            "path": self.task or "path1",
            "scene": self.scene,
            "scene_seed": self.scene_seed,
            "path_file": self.path_file,
            "camera": self.camera,
            "step": self.step,
            "capture_radius": self.capture_radius,
            "max_turn": self.max_turn,
            "budget_factor": self.budget_factor,
            "lost_distance": self.lost_distance,
            "start_jitter": (self.start_jitter_lateral, self.start_jitter_heading),
            "render_mode": self.render_mode,
            "max_episode_steps": self.episode_length or self.step_budget(),
        }
