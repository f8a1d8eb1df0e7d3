"""What every scene provides: bounds, obstacle geometry, an MJCF world, a top-down map.

    from vpf_data.scenes import make_scene
    scene = make_scene("blocks", seed=0)
    scene.segment_obstruction((0, 0), (10, 0), altitude=2.5)   # None when clear

A scene generator subclasses `Scene` and fills in `world_xml()` (its assets and bodies) plus
its obstacles; the drone (a mocap body carrying the onboard camera), the top-down map camera,
lights and offscreen buffer are shared and added here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vpf_data.geometry import points_segment_distance

# The offscreen framebuffer must be at least as large as any render: the `paper` camera is
# 512x288 and maps are rendered at up to 1024 px.
OFFSCREEN_SIZE = 1024


@dataclass(frozen=True)
class Obstacle:
    """Vertical prism: a box (half sizes hx, hy, axis-aligned) or a cylinder (radius), up to `top`."""

    name: str
    kind: str  # "box" | "cylinder"
    center: tuple[float, float]
    size: tuple[float, ...]  # (hx, hy) for a box, (radius,) for a cylinder
    top: float  # metres above z = 0

    def distance(self, pts: np.ndarray) -> np.ndarray:
        """Horizontal distance from each (N, 2) point to the footprint (0 inside)."""
        d = np.abs(np.asarray(pts, dtype=np.float64) - np.asarray(self.center))
        if self.kind == "box":
            q = d - np.asarray(self.size)
            return np.linalg.norm(np.maximum(q, 0.0), axis=1)
        return np.maximum(np.linalg.norm(d, axis=1) - self.size[0], 0.0)


def yaw_quat(yaw: float) -> np.ndarray:
    """MuJoCo (w, x, y, z) quaternion of a rotation by `yaw` about +z."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def vertical_fov_deg(width: int, height: int, hfov_deg: float) -> float:
    """MuJoCo's camera `fovy` is vertical: derive it from the horizontal FOV and aspect ratio."""
    return math.degrees(2.0 * math.atan(math.tan(math.radians(hfov_deg) / 2.0) * height / width))


@dataclass(frozen=True)
class MapView:
    """Top-down map image and its world-to-pixel mapping (x right, y up)."""

    image: np.ndarray  # (S, S, 3) uint8
    center: tuple[float, float]
    extent: float  # metres covered by the image side

    def world_to_pixel(self, xy) -> np.ndarray:
        xy = np.asarray(xy, dtype=np.float64)
        s = self.image.shape[0]
        u = (xy[..., 0] - self.center[0]) / self.extent * s + s / 2
        v = s / 2 - (xy[..., 1] - self.center[1]) / self.extent * s
        return np.stack([u, v], axis=-1)

    @property
    def axis_extent(self) -> tuple[float, float, float, float]:
        """(left, right, bottom, top) for matplotlib's imshow(extent=...)."""
        h = self.extent / 2
        return (self.center[0] - h, self.center[0] + h, self.center[1] - h, self.center[1] + h)


class Scene:
    """Base class of the procedural worlds. Subclasses set the fields below in __init__."""

    name: str = "scene"
    seed: int = 0
    bounds: tuple[float, float, float, float]  # whole world: xmin, xmax, ymin, ymax
    flight_bounds: tuple[float, float, float, float]  # where paths may go
    obstacles: list[Obstacle]
    clearance: float = 1.0  # metres a path segment must keep from obstacles (footprint)

    # ------------------------------------------------------------ geometry
    def ground_height(self, x, y):
        """Terrain height at (x, y); flat worlds return 0."""
        return np.zeros(np.broadcast(np.asarray(x), np.asarray(y)).shape)

    def segment_obstruction(self, a, b, altitude: float) -> str | None:
        """Describe what blocks the straight flight from a to b at `altitude`, or None."""
        a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
        n = max(2, int(np.linalg.norm(b - a) / 0.25) + 1)
        pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        lo, hi = pts.min(axis=0) - self.clearance, pts.max(axis=0) + self.clearance
        for ob in self.obstacles:
            if ob.top < altitude - self.clearance:
                continue  # flown over
            c, r = np.asarray(ob.center), max(ob.size)
            if (c + r < lo).any() or (c - r > hi).any():
                continue
            if ob.distance(pts).min() < self.clearance:
                return f"obstacle {ob.name!r} (within {self.clearance:g} m of its footprint)"
        ground = self.ground_height(pts[:, 0], pts[:, 1])
        worst = int(np.argmax(ground))
        if ground[worst] > altitude - self.clearance:
            x, y = pts[worst]
            return f"terrain {ground[worst]:.1f} m high at ({x:.1f}, {y:.1f}), above flight altitude {altitude:g} m less {self.clearance:g} m"
        return None

    def distance_to_polyline_keepout(self, pts: np.ndarray, polylines: list[np.ndarray]) -> np.ndarray:
        """Distance from each point to the nearest of several polylines (for keeping corridors free)."""
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        best = np.full(len(pts), np.inf)
        for wp in polylines:
            for i in range(len(wp) - 1):
                best = np.minimum(best, points_segment_distance(pts, wp[i], wp[i + 1]))
        return best

    # ------------------------------------------------------------ MuJoCo
    def world_xml(self) -> tuple[str, str, dict[str, bytes]]:
        """(asset XML, worldbody XML, asset files) of the scene itself."""
        raise NotImplementedError

    def map_extent(self) -> tuple[tuple[float, float], float]:
        xmin, xmax, ymin, ymax = self.flight_bounds
        return ((xmin + xmax) / 2, (ymin + ymax) / 2), max(xmax - xmin, ymax - ymin)

    def mjcf(self, width: int = 256, height: int = 144, hfov_deg: float = 90.0) -> tuple[str, dict[str, bytes]]:
        assets_xml, bodies_xml, files = self.world_xml()
        (cx, cy), extent = self.map_extent()
        xmin, xmax, ymin, ymax = self.bounds
        world = max(xmax - xmin, ymax - ymin)
        map_height = 0.75 * world
        xml = f"""<mujoco model="vpf_{self.name}">
  <statistic extent="{world:.1f}" center="0 0 0"/>
  <visual>
    <global offwidth="{OFFSCREEN_SIZE}" offheight="{OFFSCREEN_SIZE}"/>
    <quality shadowsize="0"/>
    <map znear="{0.05 / world:.6f}" zfar="3"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.35 0.35 0.35" specular="0 0 0"/>
  </visual>
  <asset>
{assets_xml}
  </asset>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 100" dir="-0.4 -0.3 -1" diffuse="0.55 0.55 0.5" specular="0 0 0" castshadow="false"/>
{bodies_xml}
    <camera name="map" mode="fixed" projection="orthographic" fovy="90" pos="{cx:.3f} {cy:.3f} {map_height:.1f}" xyaxes="1 0 0 0 1 0"/>
    <body name="drone" mocap="true" pos="0 0 2">
      <camera name="front" mode="fixed" fovy="{vertical_fov_deg(width, height, hfov_deg):.4f}" xyaxes="0 -1 0 0 0 1"/>
    </body>
  </worldbody>
</mujoco>
"""
        return xml, files

    def build_model(self, width: int = 256, height: int = 144, hfov_deg: float = 90.0):
        import mujoco

        xml, files = self.mjcf(width, height, hfov_deg)
        model = mujoco.MjModel.from_xml_string(xml, files)
        # An orthographic camera's fovy is the view height in metres, but the compiler checks it
        # against 180 as if it were degrees: set the real value after compiling.
        model.cam_fovy[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "map")] = self.map_extent()[1]
        return model
