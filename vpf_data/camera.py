"""The onboard camera: renders what the drone sees at a pose, plus top-down maps.

    from vpf_data.camera import get_camera
    cam = get_camera("blocks", "cpu"); frame = cam.render([x, y, z, yaw])   # (144, 256, 3) uint8

Rendering is offscreen through MuJoCo; with no display, MUJOCO_GL defaults to `egl` (Mesa's
llvmpipe on a CPU-only machine). One renderer per (scene, seed, size) is kept per process,
since creating a GL context costs far more than a frame.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache

if not os.environ.get("DISPLAY") and "MUJOCO_GL" not in os.environ:
    os.environ["MUJOCO_GL"] = "egl"  # must be set before mujoco is imported

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from vpf_data.scenes import MapView, Scene, make_scene  # noqa: E402
from vpf_data.scenes.base import yaw_quat  # noqa: E402


@dataclass(frozen=True)
class CameraSpec:
    width: int
    height: int
    hfov_deg: float = 90.0  # the paper's horizontal field of view


CAMERA_PRESETS = {
    "paper": CameraSpec(512, 288),  # the paper's resolution
    "cpu": CameraSpec(256, 144),  # default on a CPU-only machine
    "tiny": CameraSpec(64, 36),  # tests
}


def camera_spec(name_or_spec) -> CameraSpec:
    if isinstance(name_or_spec, CameraSpec):
        return name_or_spec
    try:
        return CAMERA_PRESETS[name_or_spec]
    except KeyError:
        raise ValueError(f"unknown camera preset {name_or_spec!r}; presets: {', '.join(CAMERA_PRESETS)}") from None


class OnboardCamera:
    def __init__(self, scene: Scene, spec: CameraSpec):
        self.scene, self.spec = scene, spec
        self.model = scene.build_model(spec.width, spec.height, spec.hfov_deg)
        self.data = mujoco.MjData(self.model)
        self.renderer = mujoco.Renderer(self.model, spec.height, spec.width)
        self._front = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, "front")
        self._map = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, "map")

    def render(self, state) -> np.ndarray:
        """RGB frame (H, W, 3) uint8 seen from pose [x, y, z, yaw]."""
        x, y, z, yaw = (float(v) for v in state[:4])
        self.data.mocap_pos[0] = (x, y, z)
        self.data.mocap_quat[0] = yaw_quat(yaw)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        self.renderer.update_scene(self.data, camera=self._front)
        return self.renderer.render().copy()

    def render_map(self, size: int = 768) -> MapView:
        """Top-down orthographic render of the flight area with its world-to-pixel mapping."""
        # Park the drone far below the floor so it does not appear on the map.
        self.data.mocap_pos[0] = (0, 0, -1000)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        with mujoco.Renderer(self.model, size, size) as r:
            r.update_scene(self.data, camera=self._map)
            img = r.render().copy()
        center, extent = self.scene.map_extent()
        return MapView(img, center, extent)


@lru_cache(maxsize=4)
def get_camera(scene: str, preset="cpu", seed: int = 0) -> OnboardCamera:
    """The process-wide camera for a scene and preset (created on first use)."""
    return OnboardCamera(make_scene(scene, seed), camera_spec(preset))
