"""Head-training benchmark: epoch time with the feature cache against without it (backbone
recomputed on decoded frames every epoch, as a generic trainer does), side by side in one run,
and the test angle MSE each reaches after the same number of epochs.

    .venv/bin/python bench/bench_train.py [--epochs 2] [--n-augmented 2]

Records its own small dataset (path1, cpu camera) under bench/.data/ unless it exists.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from pathlib import Path

from common import write_result

from vpf_data.app import compose_config
from vpf_data.dataset import is_dataset
from vpf_data.record import record_from_cfg
from vpf_policy.train import train_from_cfg


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--epochs", type=int, default=2)
    ap.add_argument("--n-augmented", type=int, default=2)
    ap.add_argument("--backbone", default="efficientnet_lite0")
    ap.add_argument("--camera", default="cpu")
    args = ap.parse_args()
    root = Path(__file__).parent / ".data" / f"train_bench_{args.camera}_{args.n_augmented}"
    base = [f"camera={args.camera}", f"dataset.n_augmented={args.n_augmented}", "dataset.n_test=1",
            f"dataset.root={root}", "dataset.workers=2", f"policy.backbone={args.backbone}",
            f"train.epochs={args.epochs}"]
    if not is_dataset(root):
        record_from_cfg(compose_config(base))
    cache = Path(tempfile.mkdtemp(prefix="vpf_bench_cache_"))
    rows = {}
    try:
        for mode in ("cached", "uncached"):
            out = Path(tempfile.mkdtemp(prefix=f"vpf_bench_{mode}_"))
            cfg = compose_config(base + [f"train.feature_cache={mode == 'cached'}", f"train.cache_dir={cache}",
                                         f"train.output_dir={out}", "train.resume=false"])
            s = train_from_cfg(cfg, out)
            hist = json.loads((out / "metrics.json").read_text())
            rows[mode] = {"mean_epoch_seconds": s["mean_epoch_seconds"], "test_mse": s["final_test_mse"],
                          "train_frames": s["dataset"]["train_frames"], "epochs": s["epochs"],
                          "feature_cache": s["feature_cache"], "history": hist}
            print(mode, rows[mode]["mean_epoch_seconds"], rows[mode]["test_mse"])
            shutil.rmtree(out, ignore_errors=True)
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    speedup = rows["uncached"]["mean_epoch_seconds"] / rows["cached"]["mean_epoch_seconds"]
    write_result(f"train_cache_{args.backbone}_{args.camera}",
                 {"args": vars(args), "rows": rows, "epoch_speedup": round(speedup, 1)})


if __name__ == "__main__":
    main()
