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

from vpf_policy.configuration_vpf import ACTION_KEY, IMAGE_KEY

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
def compute_features(policy, preprocessor, dataset, batch_size: int = 64, num_workers: int = 0,
                     progress: bool = True) -> FeatureSet:
    """Run the frozen backbone over every frame of a LeRobot dataset, in order."""
    from tqdm import tqdm

    loader = torch.utils.data.DataLoader(dataset, batch_size=batch_size, shuffle=False, num_workers=num_workers)
    policy.eval()
    feats, labels, episodes = [], [], []
    dtype = None
    with tqdm(total=len(dataset), unit="img", desc="backbone features", disable=not progress) as bar:
        for batch in loader:
            images = preprocessor({IMAGE_KEY: batch[IMAGE_KEY]})[IMAGE_KEY]
            f = policy.features(images)
            dtype = dtype or _storage_dtype(policy)
            feats.append(f.to(dtype).cpu())
            labels.append(batch[ACTION_KEY].reshape(len(f), -1)[:, 0].float())
            episodes.append(batch["episode_index"].reshape(-1).long())
            bar.update(len(f))
    return FeatureSet(torch.cat(feats), torch.cat(labels), torch.cat(episodes))


def _storage_dtype(policy) -> torch.dtype:
    from vpf_policy.modeling_vpf import resolve_feature_dtype

    # Features computed in bf16 are stored in bf16 (half the disk and memory, no extra loss).
    return resolve_feature_dtype(policy.config.feature_dtype, next(policy.parameters()).device)


def cached_features(policy, preprocessor, dataset, cache_dir: Path | None = None, batch_size: int = 64,
                    num_workers: int = 0, progress: bool = True) -> tuple[FeatureSet, dict]:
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
    fs = compute_features(policy, preprocessor, dataset, batch_size, num_workers, progress)
    seconds = time.perf_counter() - t0
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / f".features.{os.getpid()}.tmp"
    save_file({"features": fs.features.contiguous(), "labels": fs.labels, "episode_index": fs.episode_index}, str(tmp))
    tmp.rename(file)  # atomic: a half-written cache is never read
    (folder / "key.json").write_text(json.dumps(key, indent=2))
    return fs, {"cache": "miss", "cache_dir": str(folder), "key": key, "seconds": seconds,
                "images_per_second": len(fs.labels) / seconds}
