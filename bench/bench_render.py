"""Render benchmark: onboard-camera frames per second for each scene and camera preset.

    .venv/bin/python bench/bench_render.py [--frames 300]

Poses are the expert walk along each scene's first reference path (what recording renders).
"""

from __future__ import annotations

import argparse
import time

from common import write_result

from vpf_data.camera import CAMERA_PRESETS, OnboardCamera
from vpf_data.flight import expert_walk
from vpf_data.paths import reference_paths_for_scene
from vpf_data.scenes import SCENES, make_scene


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=300)
    args = ap.parse_args()
    rows = []
    for scene in SCENES:
        path = reference_paths_for_scene(scene)[0]
        states = expert_walk(path).states[: args.frames]
        for preset in ("cpu", "paper"):
            t0 = time.perf_counter()
            cam = OnboardCamera(make_scene(scene, 0), CAMERA_PRESETS[preset])
            setup = time.perf_counter() - t0
            cam.render(states[0])  # warm-up
            t0 = time.perf_counter()
            for s in states:
                cam.render(s)
            fps = len(states) / (time.perf_counter() - t0)
            rows.append({"scene": scene, "camera": preset, "width": cam.spec.width, "height": cam.spec.height,
                         "frames": len(states), "fps": round(fps, 1), "setup_s": round(setup, 2),
                         "ngeom": int(cam.model.ngeom)})
            print(rows[-1])
    write_result("render", {"rows": rows})


if __name__ == "__main__":
    main()
