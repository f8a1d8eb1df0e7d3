"""Turning the Hydra config (conf/vpf.yaml) into the objects the code uses, with one clear error
per problem, and the config hash that identifies a dataset.

    from vpf_data.config import resolve_path, dataset_identity
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path as FilePath

from vpf_data.camera import CameraSpec
from vpf_data.flight import FlightConfig, JitterConfig
from vpf_data.paths import Path, PathError, get_path, load_path_file, validate_in_scene
from vpf_data.scenes import SCENES, make_scene


class ConfigError(ValueError):
    """A setting is impossible; the message names it."""


def _plain(cfg):
    try:
        from omegaconf import OmegaConf

        return OmegaConf.to_container(cfg, resolve=True) if not isinstance(cfg, dict) else cfg
    except ImportError:  # pragma: no cover
        return cfg


def scene_name(cfg) -> str:
    """`scene=auto` (the default) means the selected path's own scene."""
    name = cfg.scene.name
    if name in (None, "auto"):
        name = cfg.path.scene
    if name is None:
        raise ConfigError("no scene: a custom path needs scene=NAME (or `scene:` in its YAML file); scenes: " + ", ".join(SCENES))
    if name not in SCENES:
        raise ConfigError(f"unknown scene {name!r}; registered scenes: {', '.join(SCENES)}")
    return name


def resolve_path(cfg) -> Path:
    """The path the config selects, checked against its scene (bounds and obstacles)."""
    p = cfg.path
    if p.name == "custom" or p.get("file"):
        if not p.get("file") or p.file == "???":
            raise ConfigError("path=custom needs path.file=FILE (a .csv or .yaml waypoint file)")
        scene = cfg.scene.name if cfg.scene.name not in (None, "auto") else p.get("scene")
        path = load_path_file(FilePath(p.file).expanduser(), scene=scene, altitude=p.get("altitude"),
                              start_heading=p.get("start_heading"))
        if path.scene is None:
            raise ConfigError(f"{p.file}: no scene: add scene=NAME ({', '.join(SCENES)})")
    else:
        path = get_path(p.name)
        if p.get("altitude") is not None or p.get("start_heading") is not None:
            path = Path(path.name, path.scene, path.waypoints,
                        altitude=p.altitude if p.get("altitude") is not None else path.altitude,
                        start_heading=p.get("start_heading"), source=path.source)
    name = scene_name(cfg) if path.scene is None or cfg.scene.name not in (None, "auto") else path.scene
    if name not in SCENES:
        raise ConfigError(f"unknown scene {name!r}; registered scenes: {', '.join(SCENES)}")
    if name != path.scene:
        path = Path(path.name, name, path.waypoints, path.altitude, path.start_heading, path.source)
    validate_in_scene(path, make_scene(name, int(cfg.scene.seed)))
    return path


def camera_from_cfg(cfg) -> CameraSpec:
    c = cfg.camera
    if int(c.width) < 16 or int(c.height) < 16:
        raise ConfigError(f"camera {c.width}x{c.height} is too small (at least 16x16)")
    return CameraSpec(int(c.width), int(c.height), float(c.hfov_deg))


def flight_from_cfg(cfg, max_turn=None) -> FlightConfig:
    """The flight model's settings. `max_turn` is the per-step turn limit of whoever flies
    (evaluation passes eval.max_turn); recording passes flight.expert_max_turn."""
    f = cfg.flight
    if not float(f.step) > 0:
        raise ConfigError(f"flight.step must be > 0, got {f.step}")
    return FlightConfig(step=float(f.step), capture_radius=float(f.capture_radius), max_turn=max_turn)


def jitter_from_cfg(cfg) -> JitterConfig:
    j = cfg.jitter
    if float(j.position) < 0 or float(j.heading) < 0:
        raise ConfigError(f"jitter ranges must be >= 0, got position={j.position}, heading={j.heading}")
    return JitterConfig(float(j.position), float(j.heading))


def dataset_identity(cfg) -> dict:
    """Everything that decides a dataset's contents (and nothing that does not, like its root)."""
    path = resolve_path(cfg)
    return {
        "path": path.to_dict() | {"source": path.source},
        "scene": {"name": path.scene, "seed": int(cfg.scene.seed)},
        "camera": _plain(cfg.camera),
        "flight": _plain(cfg.flight),
        "jitter": _plain(cfg.jitter),
        "seed": int(cfg.seed),
        "n_augmented": int(cfg.dataset.n_augmented),
        "n_test": int(cfg.dataset.n_test),
        "fps": int(cfg.dataset.fps),
        "video": bool(cfg.dataset.video),
        "vcodec": str(cfg.dataset.vcodec) if cfg.dataset.video else None,
    }


def config_hash(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def default_repo_id(cfg) -> str:
    ident = dataset_identity(cfg)
    return f"vpf/{ident['path']['name']}-{ident['scene']['name']}-{cfg.camera.name}-{config_hash(ident)[:8]}"


__all__ = ["ConfigError", "PathError", "camera_from_cfg", "config_hash", "dataset_identity", "default_repo_id",
           "flight_from_cfg", "jitter_from_cfg", "resolve_path", "scene_name"]
