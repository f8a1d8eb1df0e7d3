"""Recording augmented path episodes as LeRobot datasets (format v3.0); reading and publishing.

    vpf-record path=path1 camera=cpu        # the Hydra app (vpf_data/record.py) calls record()
    vpf-data info vpf/path1-blocks-cpu-1a2b3c4d

One episode per flown copy: `train` holds `n_augmented` jittered copies of the optimal path,
`test` holds `n_test` fresh copies drawn from other seeds. Keys are defined once, below.
The dataset is written into a temporary folder beside its root and moved into place only when
complete, so an error or Ctrl-C never leaves a half-written dataset at `root`.
"""

from __future__ import annotations

import json
import os
import multiprocessing as mp
import shutil
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np

from vpf_data import __version__

# ---- dataset schema (contract: ../shared/DESIGN.md)
IMAGE_KEY = "observation.images.front"
STATE_KEY = "observation.state"
ACTION_KEY = "action"
NEXT_WAYPOINT_KEY = "observation.next_waypoint"  # extra: index of the target waypoint (analysis only)
VPF_META_FILE = "meta/vpf.json"  # our provenance: vpf version, resolved config, config hash


def features(height: int, width: int, video: bool) -> dict:
    return {
        IMAGE_KEY: {"dtype": "video" if video else "image", "shape": (height, width, 3),
                    "names": ["height", "width", "channels"]},
        STATE_KEY: {"dtype": "float32", "shape": (4,), "names": ["x", "y", "z", "yaw"]},
        ACTION_KEY: {"dtype": "float32", "shape": (1,), "names": ["yaw"]},
        NEXT_WAYPOINT_KEY: {"dtype": "int64", "shape": (1,), "names": ["index"]},
    }


class DatasetError(RuntimeError):
    """A dataset is missing, not ours, or cannot be written; the message says which."""


def task_string(path_name: str, scene: str) -> str:
    return f"follow {path_name} in {scene}"


def default_root(repo_id: str) -> FilePath:
    from lerobot.utils.constants import HF_LEROBOT_HOME

    return FilePath(HF_LEROBOT_HOME) / repo_id


def is_dataset(root: FilePath) -> bool:
    return (FilePath(root) / "meta" / "info.json").is_file()


def read_vpf_meta(root) -> dict | None:
    f = FilePath(root) / VPF_META_FILE
    return json.loads(f.read_text()) if f.is_file() else None


@dataclass
class EpisodePlan:
    """One episode to record: which split, which seed; the poses and labels it will hold."""

    index: int
    split: str
    seed: list[int]


def episode_plans(seed: int, n_augmented: int, n_test: int) -> list[EpisodePlan]:
    # Train copy k uses seed [seed, 0, k], test copy k [seed, 1, k]: the test split does not change
    # with n_augmented, so the paper's Figure 4 ablation compares on one test set.
    plans = [EpisodePlan(k, "train", [seed, 0, k]) for k in range(n_augmented)]
    plans += [EpisodePlan(n_augmented + k, "test", [seed, 1, k]) for k in range(n_test)]
    return plans


# ---- rendering, possibly in worker processes (each owns a renderer)

_WORKER = {}


def _init_worker(scene_name, scene_seed, spec):
    from vpf_data.camera import OnboardCamera
    from vpf_data.scenes import make_scene

    _WORKER["camera"] = OnboardCamera(make_scene(scene_name, scene_seed), spec)


def _render_states(states: np.ndarray) -> np.ndarray:
    cam = _WORKER["camera"]
    return np.stack([cam.render(s) for s in states])


def record(path, scene_seed: int, spec, repo_id: str, root: FilePath, *, seed: int, n_augmented: int, n_test: int,
           fps: int, video: bool, vcodec: str, workers: int, overwrite: bool, jitter, flight, provenance: dict,
           progress: bool = True) -> dict:
    """Record the dataset; returns a summary dict. See the module docstring for the layout."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from tqdm import tqdm

    from vpf_data.flight import augmented_copy, expert_walk

    root = FilePath(root).expanduser().absolute()
    if n_augmented < 1:
        raise DatasetError(f"dataset.n_augmented must be >= 1, got {n_augmented}")
    if n_test < 0:
        raise DatasetError(f"dataset.n_test must be >= 0, got {n_test}")
    if fps < 1:
        raise DatasetError(f"dataset.fps must be >= 1, got {fps}")
    if workers < 1:
        raise DatasetError(f"dataset.workers must be >= 1, got {workers}")
    if root.exists():
        if not is_dataset(root):
            raise DatasetError(f"{root} exists and is not a LeRobot dataset; choose another dataset.root or remove it")
        if not overwrite:
            raise DatasetError(f"a dataset already exists at {root}; pass dataset.overwrite=true to replace it "
                               "(the old one is kept until the new one is complete)")

    t0 = time.perf_counter()
    walk = expert_walk(path, flight)
    plans = episode_plans(seed, n_augmented, n_test)
    copies = [augmented_copy(path, p.seed, jitter, flight, walk=walk) for p in plans]
    n_frames = sum(len(c.labels) for c in copies)

    root.parent.mkdir(parents=True, exist_ok=True)
    tmp = root.parent / f".{root.name}.partial"
    if tmp.exists():
        shutil.rmtree(tmp)  # left by a run that was killed hard
    task = task_string(path.name, path.scene)
    pool = None
    # A `kill` (SIGTERM) gets the same clean-up as Ctrl-C: no half-written dataset is left.
    previous_term = signal.getsignal(signal.SIGTERM)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        ds = LeRobotDataset.create(repo_id, fps, features(spec.height, spec.width, video), root=tmp,
                                   robot_type="vpf_drone", use_videos=video, vcodec=vcodec)
        if workers > 1:
            pool = mp.get_context("spawn").Pool(workers, _init_worker, (path.scene, scene_seed, spec))
            frames_iter = pool.imap(_render_states, [c.states for c in copies])
        else:
            _init_worker(path.scene, scene_seed, spec)
            frames_iter = (_render_states(c.states) for c in copies)
        bar = tqdm(total=n_frames, unit="frame", desc=f"recording {path.name}", disable=not progress)
        for plan, copy, frames in zip(plans, copies, frames_iter):
            for k in range(len(copy.labels)):
                ds.add_frame({
                    IMAGE_KEY: frames[k],
                    STATE_KEY: copy.states[k],
                    ACTION_KEY: copy.labels[k:k + 1],
                    NEXT_WAYPOINT_KEY: copy.targets[k:k + 1],
                    "task": task,
                })
            ds.save_episode()
            bar.update(len(copy.labels))
            bar.set_postfix(episode=f"{plan.index + 1}/{len(plans)}", split=plan.split)
        bar.close()
        ds.finalize()
        _write_metadata(tmp, plans, provenance, path)
        _install(tmp, root)
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, KeyboardInterrupt):
            raise KeyboardInterrupt(f"recording interrupted: nothing was written at {root}"
                                    + (" (the existing dataset there is untouched)" if root.exists() else "")) from None
        raise
    finally:
        if pool is not None:
            pool.terminate()
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, previous_term)
    wall = time.perf_counter() - t0
    return {
        "repo_id": repo_id,
        "root": str(root),
        "episodes": {"train": n_augmented, "test": n_test},
        "frames": n_frames,
        "frames_per_split": {s: int(sum(len(c.labels) for p, c in zip(plans, copies) if p.split == s))
                             for s in ("train", "test")},
        "fps": fps,
        "dataset_version": "v3.0",
        "vpf_version": __version__,
        "config_hash": provenance["config_hash"],
        "wall_time_s": round(wall, 2),
        "frames_per_second": round(n_frames / wall, 2),
        "size_on_disk_mb": round(size_on_disk(root) / 2**20, 2),
    }


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def _write_metadata(root: FilePath, plans, provenance: dict, path) -> None:
    """Splits into LeRobot's info.json, our provenance file, and the dataset card."""
    info_file = root / "meta" / "info.json"
    info = json.loads(info_file.read_text())
    n_train = sum(p.split == "train" for p in plans)
    info["splits"] = {"train": f"0:{n_train}"} | ({"test": f"{n_train}:{len(plans)}"} if len(plans) > n_train else {})
    info_file.write_text(json.dumps(info, indent=4))
    meta = {"vpf_version": __version__, **provenance}
    (root / VPF_META_FILE).write_text(json.dumps(meta, indent=2, sort_keys=True))
    card = dataset_card(info, meta)
    card.save(str(root / "README.md"))


CARD_TAGS = ["vpf", "drone", "path-following", "mujoco"]


def dataset_card(info: dict, meta: dict):
    from lerobot.datasets.utils import create_lerobot_dataset_card

    return create_lerobot_dataset_card(tags=CARD_TAGS, dataset_info=info, license="apache-2.0",
                                       dataset_description=card_description(meta))


def card_description(meta: dict) -> str:
    """How the data was made: scene, path, statistics, jitter, camera, config."""
    ident = meta["config"]
    p = ident["path"]
    return (
        f"Visual path following dataset recorded by [vpf](https://pypi.org/project/vpf/) {meta['vpf_version']}.\n\n"
        f"A drone flies {ident['n_augmented']} jittered copies (split `train`) and {ident['n_test']} fresh copies "
        f"(split `test`) of path `{p['name']}` in the MuJoCo scene `{ident['scene']['name']}` "
        f"(layout seed {ident['scene']['seed']}) in {ident['flight']['step']} m steps at {p['altitude_m']} m altitude. "
        f"Path: {p['n_waypoints']} waypoints, {p['distance_m']:.2f} m, Sum of Angle Change {p['sum_angle_change_rad']:.2f} rad. "
        f"Jitter per recorded pose: U[-{ident['jitter']['position']}, {ident['jitter']['position']}] m on x and y, "
        f"U[-{ident['jitter']['heading']}, {ident['jitter']['heading']}] rad on heading. "
        f"Camera: {ident['camera']['width']}x{ident['camera']['height']}, {ident['camera']['hfov_deg']} deg horizontal FOV.\n\n"
        f"`action` is the true yaw wrap_to_pi(bearing to the next waypoint - heading) in rad; "
        f"`observation.state` is the camera pose [x, y, z, yaw] (analysis only, never a policy input); "
        f"`observation.next_waypoint` is the index of the target waypoint.\n\n"
        f"Config hash: `{meta['config_hash']}`. Resolved config:\n\n```json\n{json.dumps(ident, indent=2, sort_keys=True)}\n```"
    )


def _install(tmp: FilePath, root: FilePath) -> None:
    """Move the complete dataset into place; an old one is removed only after the move."""
    old = None
    if root.exists():
        old = root.parent / f".{root.name}.old"
        if old.exists():
            shutil.rmtree(old)
        root.rename(old)
    tmp.rename(root)
    if old is not None:
        shutil.rmtree(old)


def size_on_disk(root) -> int:
    return sum(f.stat().st_size for f in FilePath(root).rglob("*") if f.is_file())


def open_dataset(repo_id: str, root=None, episodes=None, revision=None):
    """LeRobot's own loader, with the PyAV decoder (torchcodec needs system FFmpeg)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = FilePath(root).expanduser() if root else None
    if root is not None and not is_dataset(root):
        raise DatasetError(f"no dataset at {root} (no meta/info.json); record one with vpf-record")
    return LeRobotDataset(repo_id, root=root, episodes=episodes, revision=revision, video_backend="pyav")


def episode_frames(ds, episode_index: int) -> np.ndarray:
    """All camera frames of one episode, (T, H, W, 3) uint8, decoded in one sequential pass.

    LeRobot's item loader seeks and decodes per frame (about 20 frames/s at 256x144 here), which
    is right for random access but far too slow to stream a dataset through a backbone. This
    reads the same mp4 with the same decoder (PyAV) front to back, so the pixels are identical.
    PNG-frame datasets fall back to the item loader.
    """
    import av

    ep = ds.meta.episodes[episode_index]
    start, length = int(ep["dataset_from_index"]), int(ep["length"])
    if IMAGE_KEY not in ds.meta.video_keys:
        rows = [ds.hf_dataset[start + k][IMAGE_KEY] for k in range(length)]
        return np.stack([np.asarray(r.convert("RGB")) if hasattr(r, "convert") else
                         (r.permute(1, 2, 0).numpy() * 255).round().astype(np.uint8) for r in rows])
    file = ds.root / ds.meta.get_video_file_path(episode_index, IMAGE_KEY)
    t0 = float(ep[f"videos/{IMAGE_KEY}/from_timestamp"])
    fps = ds.fps
    out = [None] * length
    with av.open(str(file)) as container:
        stream = container.streams.video[0]
        container.seek(int(t0 / stream.time_base), stream=stream, backward=True, any_frame=False)
        for frame in container.decode(stream):
            k = round((float(frame.pts * stream.time_base) - t0) * fps)
            if k >= length:
                break
            if k >= 0:
                out[k] = frame.to_ndarray(format="rgb24")
    missing = [k for k, f in enumerate(out) if f is None]
    if missing:
        raise DatasetError(f"{file}: episode {episode_index} is missing {len(missing)} frames (first: {missing[0]})")
    return np.stack(out)


def split_episodes(info: dict, split: str) -> list[int]:
    """Episode indices of a split from info.json's 'start:stop' ranges."""
    rng = info.get("splits", {}).get(split)
    if rng is None:
        return []
    start, stop = (int(v) for v in rng.split(":"))
    return list(range(start, stop))


def dataset_info(repo_id: str, root=None) -> dict:
    ds = open_dataset(repo_id, root)
    info, meta = ds.meta.info, read_vpf_meta(ds.root) or {}
    return {
        "repo_id": repo_id,
        "root": str(ds.root),
        "codebase_version": info.get("codebase_version"),
        "episodes": ds.num_episodes,
        "frames": ds.num_frames,
        "fps": ds.fps,
        "splits": {k: len(split_episodes(info, k)) for k in info.get("splits", {})},
        "features": {k: {"dtype": v["dtype"], "shape": list(v["shape"])} for k, v in info["features"].items()},
        "vpf_version": meta.get("vpf_version"),
        "config_hash": meta.get("config_hash"),
        "tasks": list(ds.meta.tasks.index) if hasattr(ds.meta.tasks, "index") else None,
        "size_on_disk_mb": round(size_on_disk(ds.root) / 2**20, 2),
    }


def publish(repo_id: str, root, private: bool = False, branch: str | None = None) -> str:
    """Push through LeRobot's push_to_hub with the v3.0 tag and our card. Checks network and
    credentials first, so an offline machine fails at once and nothing local changes."""
    import huggingface_hub
    from huggingface_hub.utils import HfHubHTTPError

    ds = open_dataset(repo_id, root)
    meta = read_vpf_meta(ds.root)
    if meta is None:
        raise DatasetError(f"{ds.root} has no {VPF_META_FILE}: not recorded by vpf-record")
    if os.environ.get("HF_HUB_OFFLINE", "0") not in ("0", "", "false", "False"):
        raise DatasetError("cannot publish: HF_HUB_OFFLINE is set; unset it on a machine with network access")
    try:
        who = huggingface_hub.HfApi().whoami()
    except (OSError, HfHubHTTPError, ValueError) as exc:
        # OSError covers connection errors (requests' exceptions subclass it); a missing token
        # surfaces as LocalTokenNotFoundError (an EnvironmentError) or a 401.
        raise DatasetError(f"cannot publish {repo_id}: the Hugging Face Hub is unreachable or you are not logged in "
                           f"({type(exc).__name__}: {str(exc).splitlines()[0][:200]}); run `huggingface-cli login` "
                           "on a machine with network access. Nothing was changed locally.") from None
    ds.push_to_hub(branch=branch, tags=CARD_TAGS, private=private, dataset_description=card_description(meta))
    return f"https://huggingface.co/datasets/{repo_id} (pushed as {who.get('name')}, tag v3.0)"
