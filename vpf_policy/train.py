"""vpf-train: train one path's yaw regressor on its recorded dataset (per-path models, as in the paper).

    vpf-train path=path1                       # the dataset vpf-record made for the same config
    vpf-train path=path1 policy=paper          # VGG-16 with ImageNet weights (the paper's preset)
    vpf-train dataset.root=DIR train.epochs=20

Frozen backbone (the default): features are computed once, in bf16 where the CPU supports it,
cached on disk (vpf_policy/features.py), and the head trains on them; an unfrozen backbone
trains end to end on decoded frames. Writes <run dir>/metrics.csv (per-epoch train and test
angle MSE, rad^2), the checkpoint (a LeRobot pretrained_model folder) and summary.json.
"""

from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path

import torch

from vpf_data.app import vpf_app
from vpf_data.dataset import DatasetError, is_dataset, open_dataset, read_vpf_meta, split_episodes
from vpf_policy.checkpoint import CheckpointError, save_policy
from vpf_policy.configuration_vpf import IMAGE_KEY, VPFConfig
from vpf_policy.features import cached_features


def pick_device(choice: str) -> str:
    if choice == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if choice.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"train.device={choice} but no CUDA device is available")
    return choice


def policy_config_from_cfg(cfg, height: int, width: int, device: str) -> VPFConfig:
    p = cfg.policy
    return VPFConfig.for_camera(
        height, width, backbone=p.backbone, weights=str(p.weights), freeze_backbone=bool(p.freeze_backbone),
        hidden_dim=int(p.hidden_dim), dropout=float(p.dropout), init_seed=int(cfg.seed),
        feature_dtype=str(cfg.train.feature_dtype), optimizer_lr=float(cfg.train.lr),
        device=device, push_to_hub=False,
    )


def open_training_dataset(cfg):
    """The dataset this config trains on, checked: exists, has a test split, matches the camera."""
    from vpf_data.record import dataset_location

    repo_id, root = dataset_location(cfg)
    if not is_dataset(root):
        raise DatasetError(f"no dataset at {root} (repo_id {repo_id}); record it first: "
                           f"vpf-record path={cfg.path.name} camera={cfg.camera.name} (or set dataset.root=DIR)")
    ds = open_dataset(repo_id, root)
    info = ds.meta.info
    train_eps, test_eps = split_episodes(info, "train"), split_episodes(info, "test")
    if not train_eps:
        raise DatasetError(f"dataset at {root} has no 'train' split")
    if not test_eps:
        raise DatasetError(f"dataset at {root} has no 'test' split: record it with dataset.n_test >= 1")
    h, w, _ = info["features"][IMAGE_KEY]["shape"]
    if (h, w) != (int(cfg.camera.height), int(cfg.camera.width)):
        raise DatasetError(f"dataset at {root} has {w}x{h} frames but camera={cfg.camera.name} is "
                           f"{cfg.camera.width}x{cfg.camera.height}; pass the camera it was recorded with")
    return ds, train_eps, test_eps


def _batches(n: int, batch_size: int, generator: torch.Generator):
    order = torch.randperm(n, generator=generator)
    for i in range(0, n, batch_size):
        yield order[i:i + batch_size]


@torch.no_grad()
def _mse_on_features(policy, feats, labels, batch_size=1024) -> float:
    total = 0.0
    for i in range(0, len(labels), batch_size):
        pred = policy.head_from_features(feats[i:i + batch_size].float())
        total += float(((pred - labels[i:i + batch_size]) ** 2).sum())
    return total / max(1, len(labels))


def train_from_cfg(cfg, out_dir: Path, progress: bool = True) -> dict:
    from tqdm import tqdm

    from vpf_policy.modeling_vpf import VPFPolicy
    from vpf_policy.processor_vpf import make_vpf_pre_post_processors

    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    tc = cfg.train
    if int(tc.epochs) < 1 or int(tc.batch_size) < 1 or not float(tc.lr) > 0:
        raise ValueError(f"train.epochs, train.batch_size must be >= 1 and train.lr > 0 "
                         f"(got {tc.epochs}, {tc.batch_size}, {tc.lr})")
    torch.manual_seed(int(cfg.seed))
    torch.set_flush_denormal(True)  # denormal floats in the head's gradients nearly doubled epoch time
    device = pick_device(str(tc.device))
    ds, train_eps, test_eps = open_training_dataset(cfg)
    if tc.get("train_episodes") is not None:
        n = int(tc.train_episodes)
        if not 1 <= n <= len(train_eps):
            raise ValueError(f"train.train_episodes={n} but the dataset has {len(train_eps)} train episodes")
        train_eps = train_eps[:n]
    h, w, _ = ds.meta.info["features"][IMAGE_KEY]["shape"]
    pconf = policy_config_from_cfg(cfg, h, w, device)
    policy = VPFPolicy(pconf).to(device)
    pre, post = make_vpf_pre_post_processors(pconf)

    ckpt_dir = out_dir / "checkpoint"
    state_file = ckpt_dir / "training_state.pt"
    history, start_epoch = [], 0
    use_cache = pconf.freeze_backbone and bool(tc.feature_cache)
    cache_info = None
    if use_cache:
        cache_dir = Path(tc.cache_dir).expanduser() if tc.cache_dir else None
        fs, cache_info = cached_features(policy, pre, ds, cache_dir, progress=progress)
        train_fs, test_fs = fs.select(train_eps), fs.select(test_eps)
        # One global scale so the head sees unit-variance inputs (helps Adam at lr 1e-4).
        std = float(train_fs.features[:4096].float().std())
        policy.feature_scale.fill_(1.0 / max(std, 1e-8))
        pconf.feature_scale = float(policy.feature_scale)
        train_x, train_y = train_fs.features.to(device), train_fs.labels.to(device)
        test_x, test_y = test_fs.features.to(device), test_fs.labels.to(device)
    else:
        from torch.utils.data import DataLoader

        train_ds = open_dataset(ds.repo_id, ds.root, episodes=train_eps)
        test_ds = open_dataset(ds.repo_id, ds.root, episodes=test_eps)
    params = policy.get_optim_params()
    # Fused Adam: one kernel for the whole update, several times faster than the per-tensor loop
    # on a 10^7-parameter head.
    opt = torch.optim.Adam(params, lr=float(tc.lr), fused=True)
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=int(tc.lr_step_epochs), gamma=float(tc.lr_gamma))
    gen = torch.Generator().manual_seed(int(cfg.seed))
    if bool(tc.resume) and state_file.is_file():
        st = torch.load(state_file, weights_only=False)
        if st["identity"] != _identity(cfg, ds):
            raise CheckpointError(f"{state_file} belongs to another training config or dataset; "
                                  "use a new train.output_dir or train.resume=false")
        policy.load_state_dict(st["model"])
        opt.load_state_dict(st["optimizer"])
        sched.load_state_dict(st["scheduler"])
        gen.set_state(st["generator"])
        history, start_epoch = st["history"], st["epoch"] + 1
        pconf.feature_scale = float(policy.feature_scale)

    epochs = int(tc.epochs)
    bar = tqdm(range(start_epoch, epochs), initial=start_epoch, total=epochs, unit="epoch", desc="training",
               disable=not progress)
    for epoch in bar:
        t0 = time.perf_counter()
        policy.train()
        total, count = 0.0, 0
        if use_cache:
            for idx in _batches(len(train_y), int(tc.batch_size), gen):
                pred = policy.head_from_features(train_x[idx].float())
                loss = torch.nn.functional.mse_loss(pred, train_y[idx])
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                total += loss.item() * len(idx)
                count += len(idx)
            policy.eval()
            test_mse = _mse_on_features(policy, test_x, test_y)
        else:
            loader = DataLoader(train_ds, batch_size=int(tc.batch_size), shuffle=True, generator=gen,
                                num_workers=int(tc.num_workers))
            for batch in loader:
                batch = pre({IMAGE_KEY: batch[IMAGE_KEY], "action": batch["action"]})
                loss, _ = policy.forward(batch)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                total += loss.item() * len(batch["action"])
                count += len(batch["action"])
            test_mse = evaluate_mse(policy, pre, test_ds, int(tc.batch_size))
        sched.step()
        row = {"epoch": epoch + 1, "lr": opt.param_groups[0]["lr"], "train_mse": total / max(1, count),
               "test_mse": test_mse, "epoch_seconds": time.perf_counter() - t0}
        history.append(row)
        bar.set_postfix(loss=f"{row['train_mse']:.4f}", test_mse=f"{test_mse:.4f}")
        _write_history(out_dir, history)
        save_policy(policy, pre, post, ckpt_dir / "pretrained_model")
        torch.save({"identity": _identity(cfg, ds), "model": policy.state_dict(), "optimizer": opt.state_dict(),
                    "scheduler": sched.state_dict(), "generator": gen.get_state(), "history": history,
                    "epoch": epoch}, state_file.with_suffix(".tmp"))
        state_file.with_suffix(".tmp").replace(state_file)
    bar.close()
    if not history:
        raise ValueError("nothing trained: train.epochs is not above the resumed epoch")
    epoch_times = [r["epoch_seconds"] for r in history[start_epoch:]] or [0.0]
    return {
        "dataset": {"repo_id": ds.repo_id, "root": str(ds.root), "config_hash": (read_vpf_meta(ds.root) or {}).get("config_hash"),
                    "train_episodes": len(train_eps),
                    "train_frames": int(sum(ds.meta.episodes[i]["length"] for i in train_eps)),
                    "test_frames": int(sum(ds.meta.episodes[i]["length"] for i in test_eps))},
        "policy": {"backbone": pconf.backbone, "weights": pconf.weights, "frozen": pconf.freeze_backbone,
                   "feature_dim": policy.feature_dim, "feature_dtype": pconf.feature_dtype},
        "device": device,
        "epochs": len(history),
        "resumed_from_epoch": start_epoch,
        "final_train_mse": history[-1]["train_mse"],
        "final_test_mse": history[-1]["test_mse"],
        "best_test_mse": min(r["test_mse"] for r in history),
        "feature_cache": cache_info and {k: v for k, v in cache_info.items() if k != "key"},
        "mean_epoch_seconds": sum(epoch_times) / len(epoch_times),
        "wall_time_s": time.perf_counter() - t_start,
        "checkpoint": str(ckpt_dir / "pretrained_model"),
        "metrics_csv": str(out_dir / "metrics.csv"),
    }


@torch.no_grad()
def evaluate_mse(policy, pre, dataset, batch_size: int = 64) -> float:
    """Angle MSE (rad^2) of the policy on every frame of a dataset, from decoded frames."""
    policy.eval()
    total, count = 0.0, 0
    for batch in torch.utils.data.DataLoader(dataset, batch_size=batch_size):
        b = pre({IMAGE_KEY: batch[IMAGE_KEY], "action": batch["action"]})
        pred = policy.predict_yaw(b[IMAGE_KEY])
        target = b["action"].reshape(len(pred), -1)[:, 0]
        total += float(((pred - target) ** 2).sum())
        count += len(pred)
    return total / max(1, count)


def _identity(cfg, ds) -> dict:
    from omegaconf import OmegaConf

    t = OmegaConf.to_container(cfg.train, resolve=True)
    keep = {k: t.get(k) for k in ("batch_size", "lr", "lr_step_epochs", "lr_gamma", "feature_cache", "feature_dtype",
                                   "train_episodes")}
    return {"train": keep, "policy": OmegaConf.to_container(cfg.policy, resolve=True), "seed": int(cfg.seed),
            "dataset": (read_vpf_meta(ds.root) or {}).get("config_hash")}


def _write_history(out_dir: Path, history: list[dict]) -> None:
    with open(out_dir / "metrics.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(history[0]))
        w.writeheader()
        w.writerows(history)
    (out_dir / "metrics.json").write_text(json.dumps(history, indent=1))


def train_output_dir(cfg) -> Path:
    from vpf_data.app import run_dir

    return Path(cfg.train.output_dir).expanduser() if cfg.train.output_dir else run_dir()


@vpf_app("vpf-train")
def main(cfg) -> dict:
    out = train_output_dir(cfg)
    out.mkdir(parents=True, exist_ok=True)
    return train_from_cfg(cfg, out)


if __name__ == "__main__":
    main()
