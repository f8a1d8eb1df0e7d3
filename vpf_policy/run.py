"""vpf-run: record -> train -> eval for one path, in one go. The README's main command.

    vpf-run                                   # path1 in blocks, cpu camera, offline default backbone
    vpf-run path=path3 policy=vgg16_random
    vpf-run -m path=path1,path2,path3,path4   # the four reference paths (Hydra multirun)

Stages whose outputs already exist for the same config are skipped: the dataset (same config
hash at its root), the feature cache (same dataset and backbone) and the trained checkpoint
(same dataset, policy and training settings, all epochs done). Prints the metrics table, the
figure and .rrd paths, and how to open the recording.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from vpf_data.app import run_dir, vpf_app
from vpf_data.config import config_hash, dataset_identity
from vpf_data.dataset import is_dataset, read_vpf_meta


def work_dir(cfg) -> Path:
    """Where training output for this config lives, stable across runs (for skipping)."""
    from omegaconf import OmegaConf

    ident = {"dataset": config_hash(dataset_identity(cfg)), "policy": OmegaConf.to_container(cfg.policy, resolve=True),
             "train": {k: v for k, v in OmegaConf.to_container(cfg.train, resolve=True).items()
                       if k not in ("device", "num_workers", "cache_dir", "output_dir", "resume")},
             "seed": int(cfg.seed)}
    base = Path(cfg.train.output_dir).expanduser() if cfg.train.output_dir else Path("outputs") / "vpf-run"
    return base / f"{cfg.path.name}-{cfg.camera.name}-{config_hash(ident)[:10]}"


def run_from_cfg(cfg, out: Path, progress: bool = True) -> dict:
    from vpf_data.record import dataset_location, record_from_cfg
    from vpf_policy.evaluate import evaluate_from_cfg
    from vpf_policy.train import train_from_cfg

    t0 = time.perf_counter()
    stages = {}
    repo_id, root = dataset_location(cfg)
    want = config_hash(dataset_identity(cfg))
    meta = read_vpf_meta(root) if is_dataset(root) else None
    if meta is not None and meta.get("config_hash") == want and not cfg.dataset.overwrite:
        stages["record"] = {"skipped": True, "root": str(root), "config_hash": want}
    else:
        if is_dataset(root) and not cfg.dataset.overwrite:
            raise ValueError(f"a dataset with another config (hash {meta and meta.get('config_hash')}) is at {root}; "
                             "pass dataset.overwrite=true or another dataset.root")
        t = time.perf_counter()
        stages["record"] = record_from_cfg(cfg, progress=progress) | {"skipped": False}
        stages["record"]["stage_seconds"] = time.perf_counter() - t

    train_dir = work_dir(cfg)
    train_dir.mkdir(parents=True, exist_ok=True)
    done = train_dir / "summary.json"
    if done.is_file():
        stages["train"] = json.loads(done.read_text()) | {"skipped": True}
    else:
        t = time.perf_counter()
        summary = train_from_cfg(cfg, train_dir, progress=progress)
        done.write_text(json.dumps(summary, indent=2, default=str))
        stages["train"] = summary | {"skipped": False, "stage_seconds": time.perf_counter() - t}

    t = time.perf_counter()
    stages["eval"] = evaluate_from_cfg(cfg, out, policy_path=stages["train"]["checkpoint"], progress=progress)
    stages["eval"]["stage_seconds"] = time.perf_counter() - t
    return {"path": cfg.path.name, "camera": cfg.camera.name, "backbone": cfg.policy.backbone,
            "weights": cfg.policy.weights, "metrics": stages["eval"]["mean"], "stages": stages,
            "wall_time_s": time.perf_counter() - t0}


@vpf_app("vpf-run")
def main(cfg) -> dict:
    out = run_dir()
    summary = run_from_cfg(cfg, out)
    ev = summary["stages"]["eval"]
    print()
    print(Path(ev["table"]).read_text())
    for r in ev["rollouts"]:
        print(f"figure: {r['figure']}")
        if r.get("rrd"):
            print(f"rerun recording: {r['rrd']}  (open it with: rerun {r['rrd']})")
    print(f"total wall time: {summary['wall_time_s']:.0f} s")
    return summary


if __name__ == "__main__":
    main()
