"""Rerun logging of closed-loop rollouts: desired path vs flown path, camera frames, yaw.

    rerun outputs/eval/<run>/rollout_path1_0.rrd        # open a saved rollout in the viewer

Entity paths (build your own blueprints on these):
  world/desired_path        LineStrips3D   the desired polyline at flight altitude (static)
  world/waypoints           Points3D       desired waypoints, the start in red (static)
  world/ground_map          Image          the scene's top-down map (static; 2-D view)
  world/ground_map/desired  Points2D       waypoints in map pixels (static)
  world/ground_map/flown    LineStrips2D   flown path in map pixels, growing along `step`
  world/flown_path          LineStrips3D   flown trajectory, growing along `step`
  world/drone               Transform3D    the drone's pose at each step
  world/drone/camera        Pinhole        the onboard camera's frustum (90 deg horizontal FOV)
  world/drone/camera/image  Image          the onboard camera frame (JPEG-compressed)
  plots/yaw/predicted       Scalars        the policy's yaw command (rad)
  plots/yaw/true            Scalars        the expert's true yaw at the same pose (rad)
  plots/cross_track_m       Scalars        cross-track distance (m)
Timeline: `step` (sequence).
"""

from __future__ import annotations

import math
import uuid
from pathlib import Path

import numpy as np


class RolloutLogger:
    def __init__(self, path, map_view, rrd_file: Path | None, spawn: bool = False, serve: bool = False,
                 name: str = "vpf_eval", log_every: int = 1):
        import rerun as rr

        self.rr = rr
        self.rec = rr.RecordingStream(name, recording_id=str(uuid.uuid4()))
        if rrd_file is not None:
            self.rec.save(str(rrd_file))
        if spawn:
            self.rec.spawn(connect=True)
        if serve:
            self.rec.serve_grpc()
        self.path, self.map_view, self.log_every = path, map_view, log_every
        self.flown: list[np.ndarray] = []
        self._camera_logged = False
        self._static()

    def _static(self) -> None:
        rr, rec, wp, z = self.rr, self.rec, self.path.waypoints, self.path.altitude
        pts = np.column_stack([wp, np.full(len(wp), z)])
        rec.log("world/desired_path", rr.LineStrips3D([pts], colors=[(40, 80, 255)]), static=True)
        colors = np.tile([40, 80, 255], (len(wp), 1))
        colors[0] = (255, 0, 0)
        rec.log("world/waypoints", rr.Points3D(pts, colors=colors, radii=0.25), static=True)
        if self.map_view is not None:
            rec.log("world/ground_map", rr.Image(self.map_view.image).compress(jpeg_quality=85), static=True)
            rec.log("world/ground_map/desired",
                    rr.Points2D(self.map_view.world_to_pixel(wp), colors=colors, radii=2.0), static=True)

    def log_step(self, t: int, state, frame: np.ndarray | None, predicted: float, true: float, cross_track: float,
                 hfov_deg: float = 90.0) -> None:
        rr, rec = self.rr, self.rec
        x, y, z, yaw = (float(v) for v in state)
        self.flown.append(np.array([x, y, z]))
        rec.set_time("step", sequence=t)
        rec.log("plots/yaw/predicted", rr.Scalars(predicted))
        rec.log("plots/yaw/true", rr.Scalars(true))
        rec.log("plots/cross_track_m", rr.Scalars(cross_track))
        # The flown path is re-logged whole; every `log_every` steps keeps the file small.
        if t % self.log_every == 0:
            flown = np.array(self.flown)
            rec.log("world/flown_path", rr.LineStrips3D([flown], colors=[(255, 140, 0)]))
            if self.map_view is not None:
                rec.log("world/ground_map/flown",
                        rr.LineStrips2D([self.map_view.world_to_pixel(flown[:, :2])], colors=[(255, 140, 0)]))
        rec.log("world/drone", rr.Transform3D(translation=[x, y, z],
                                              rotation=rr.RotationAxisAngle(axis=[0, 0, 1], radians=yaw)))
        if frame is not None:
            if not self._camera_logged:
                self._log_camera(frame.shape[0], frame.shape[1], hfov_deg)
            rec.log("world/drone/camera/image", rr.Image(frame).compress(jpeg_quality=80))

    def _log_camera(self, h: int, w: int, hfov_deg: float) -> None:
        rr, rec = self.rr, self.rec
        # The drone's frame is x forward, y left, z up; a pinhole looks along its own +z with x
        # right and y down (RDF). Columns: the camera's x, y, z axes in the drone frame.
        rec.log("world/drone/camera", rr.Transform3D(mat3x3=[[0, 0, 1], [-1, 0, 0], [0, -1, 0]]), static=True)
        fov_y = 2 * math.atan(math.tan(math.radians(hfov_deg) / 2) * h / w)
        rec.log("world/drone/camera", rr.Pinhole(fov_y=fov_y, aspect_ratio=w / h, camera_xyz=rr.ViewCoordinates.RDF,
                                                 image_plane_distance=1.0), static=True)
        self._camera_logged = True

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
