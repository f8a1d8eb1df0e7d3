"""Scene registry: named procedural MuJoCo worlds, each deterministic for a seed.

    from vpf_data.scenes import make_scene, SCENES
    scene = make_scene("mountains", seed=0)
"""

from __future__ import annotations

from functools import lru_cache

from vpf_data.scenes.base import MapView, Obstacle, Scene
from vpf_data.scenes.blocks import BlocksScene


def _mountains():
    from vpf_data.scenes.mountains import MountainsScene

    return MountainsScene


SCENES = {"blocks": lambda: BlocksScene, "mountains": _mountains}


@lru_cache(maxsize=8)
def make_scene(name: str, seed: int = 0) -> Scene:
    if name not in SCENES:
        raise ValueError(f"unknown scene {name!r}; registered scenes: {', '.join(SCENES)}")
    return SCENES[name]()(seed=seed)


__all__ = ["SCENES", "MapView", "Obstacle", "Scene", "make_scene"]
