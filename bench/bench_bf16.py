"""Accuracy cost of bf16 features: train the same head on fp32 and on bf16 backbone features of
the same frames (same seed, same epochs) and compare the test angle MSE.

    .venv/bin/python bench/bench_bf16.py [--epochs 10] [--n-augmented 2]

Uses the small dataset bench_train.py records (path1, cpu camera).
"""

from __future__ import annotations

import argparse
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
    ap.add_argument("--epochs", type=int, default=10)
    ap.add_argument("--n-augmented", type=int, default=2)
    ap.add_argument("--backbone", default="efficientnet_lite0_blocks")
    args = ap.parse_args()
    root = Path(__file__).parent / ".data" / f"train_bench_cpu_{args.n_augmented}"
    base = ["camera=cpu", f"dataset.n_augmented={args.n_augmented}", "dataset.n_test=1", f"dataset.root={root}",
            "dataset.workers=2", f"policy.backbone={args.backbone}", f"train.epochs={args.epochs}",
            f"train.lr_step_epochs={max(1, args.epochs // 4)}", "train.resume=false"]
    if not is_dataset(root):
        record_from_cfg(compose_config(base))
    rows = {}
    cache = Path(tempfile.mkdtemp(prefix="vpf_bench_bf16_"))
    try:
        for dtype in ("fp32", "bf16"):
            out = cache / dtype
            s = train_from_cfg(compose_config(base + [f"train.feature_dtype={dtype}", f"train.cache_dir={cache}",
                                                      f"train.output_dir={out}"]), out)
            rows[dtype] = {"test_mse": s["final_test_mse"], "best_test_mse": s["best_test_mse"],
                           "train_mse": s["final_train_mse"],
                           "extraction_images_per_s": s["feature_cache"].get("images_per_second")}
            print(dtype, rows[dtype])
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    write_result(f"bf16_accuracy_{args.backbone}", {"args": vars(args), "rows": rows})


if __name__ == "__main__":
    main()
