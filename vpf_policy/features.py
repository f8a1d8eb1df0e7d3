"""The feature cache: frozen-backbone features of every frame, computed once and kept on disk.

    feats = cached_features(policy, preprocessor, dataset, cache_dir)   # FeatureSet for all frames

With a frozen backbone the features of a frame never change, so training the head needs them
only once. The cache key covers everything that changes them: the dataset's content (its config
hash and the bytes of its data and video files' names and sizes), the backbone, its weights, the
frame size and the compute dtype. A changed dataset or backbone therefore misses the cache.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

import torch

from vpf_policy.configuration_vpf import IMAGE_KEY

CACHE_FORMAT = 1  # bump when the way features are computed changes


def default_cache_dir() -> Path:
    return Path(os.environ.get("VPF_CACHE", Path.home() / ".cache" / "vpf")) / "features"


@dataclass
class FeatureSet:
    features: torch.Tensor  # (N, D) bf16 or fp32
    labels: torch.Tensor  # (N,) fp32 true yaw
    episode_index: torch.Tensor  # (N,) int64

    def select(self, episodes: list[int]) -> "FeatureSet":
        mask = torch.isin(self.episode_index, torch.tensor(episodes, dtype=torch.int64))
        return FeatureSet(self.features[mask], self.labels[mask], self.episode_index[mask])


def dataset_fingerprint(root: Path) -> str:
    """Content identity of a recorded dataset, cheap to compute: provenance + file names and sizes
    + a hash of the data tables (labels and poses live there)."""
    root = Path(root)
    h = hashlib.sha256()
    for f in sorted(root.rglob("*")):
        if f.is_file() and not f.name.startswith("."):
            rel = f.relative_to(root).as_posix()
            h.update(f"{rel}:{f.stat().st_size};".encode())
            if rel.startswith("data/") or rel == "meta/vpf.json":
                h.update(f.read_bytes())
    return h.hexdigest()[:16]


def weights_identity(weights: str) -> str:
    p = Path(weights).expanduser()
    if weights not in ("imagenet", "none") and p.is_file():
        return "file:" + hashlib.sha256(p.read_bytes()).hexdigest()[:16]
    return weights


def cache_key(dataset_root: Path, config, dtype: torch.dtype) -> dict:
    return {
        "format": CACHE_FORMAT,
        "dataset": dataset_fingerprint(dataset_root),
        "backbone": config.backbone,
        "weights": weights_identity(config.weights),
        "init_seed": config.init_seed if config.weights == "none" else None,
        "image_shape": list(config.image_shape),
        "dtype": str(dtype).replace("torch.", ""),
    }


@torch.no_grad()
def compute_features(policy, preprocessor, dataset, batch_size: int = 64, progress: bool = True) -> FeatureSet:
    """Run the frozen backbone over every frame of a LeRobot dataset, episode by episode, in order.

    Frames are decoded one episode at a time in a sequential pass (vpf_data.dataset.episode_frames);
    labels come straight from the dataset's table.
    """
    import numpy as np
    from tqdm import tqdm

    from vpf_data.dataset import episode_frames

    policy.eval()
    dtype = _storage_dtype(policy)
    table = dataset.hf_dataset.with_format(None)
    all_labels = torch.as_tensor(np.asarray(table["action"], dtype=np.float32).reshape(len(table), -1)[:, 0])
    all_episodes = torch.as_tensor(np.asarray(table["episode_index"], dtype=np.int64).reshape(-1))
    feats = []
    with tqdm(total=len(table), unit="img", desc="backbone features", disable=not progress) as bar:
        for ep in range(dataset.meta.total_episodes):
            frames = episode_frames(dataset, ep)
            for i in range(0, len(frames), batch_size):
                # Same conversion as LeRobot's loader: uint8 HWC -> float CHW in [0, 1].
                images = torch.from_numpy(frames[i:i + batch_size]).permute(0, 3, 1, 2).float().div_(255.0)
                images = preprocessor({IMAGE_KEY: images})[IMAGE_KEY]
                feats.append(policy.features(images).to(dtype).cpu())
                bar.update(len(images))
    feats = torch.cat(feats)
    # Frames were read episode by episode; the table is in the same (episode, frame) order.
    order = torch.argsort(all_episodes, stable=True)
    labels, episodes = all_labels[order], all_episodes[order]
    if len(feats) != len(labels):
        raise RuntimeError(f"decoded {len(feats)} frames but the dataset table has {len(labels)} rows")
    return FeatureSet(feats, labels, episodes)


def _storage_dtype(policy) -> torch.dtype:
    from vpf_policy.modeling_vpf import resolve_feature_dtype

    # Features computed in bf16 are stored in bf16 (half the disk and memory, no extra loss).
    return resolve_feature_dtype(policy.config.feature_dtype, next(policy.parameters()).device)


def cached_features(policy, preprocessor, dataset, cache_dir: Path | None = None, batch_size: int = 64,
                    progress: bool = True) -> tuple[FeatureSet, dict]:
    """Features of every frame, from the cache when present; returns (features, info)."""
    from safetensors.torch import load_file, save_file

    dtype = _storage_dtype(policy)
    key = cache_key(Path(dataset.root), policy.config, dtype)
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:20]
    folder = Path(cache_dir or default_cache_dir()) / digest
    file = folder / "features.safetensors"
    if file.is_file():
        t0 = time.perf_counter()
        t = load_file(str(file))
        fs = FeatureSet(t["features"], t["labels"], t["episode_index"])
        return fs, {"cache": "hit", "cache_dir": str(folder), "key": key, "seconds": time.perf_counter() - t0}
    t0 = time.perf_counter()
    fs = compute_features(policy, preprocessor, dataset, batch_size, progress)
    seconds = time.perf_counter() - t0
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / f".features.{os.getpid()}.tmp"
    save_file({"features": fs.features.contiguous(), "labels": fs.labels, "episode_index": fs.episode_index}, str(tmp))
    tmp.rename(file)  # atomic: a half-written cache is never read
    (folder / "key.json").write_text(json.dumps(key, indent=2))
    return fs, {"cache": "miss", "cache_dir": str(folder), "key": key, "seconds": seconds,
                "images_per_second": len(fs.labels) / seconds}
