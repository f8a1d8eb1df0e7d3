"""Feature-extraction benchmark: backbone images/s per backbone, camera and dtype, plus the
accuracy cost of bf16 (relative error of bf16 features against fp32 on the same frames).

    .venv/bin/python bench/bench_features.py [--batches 4]

Inputs are real rendered frames from the blocks scene along path1.
"""

from __future__ import annotations

import argparse
import time

import torch
from common import write_result

from vpf_data.camera import CAMERA_PRESETS, OnboardCamera
from vpf_data.flight import expert_walk
from vpf_data.paths import get_path
from vpf_data.scenes import make_scene
from vpf_policy.configuration_vpf import VPFConfig
from vpf_policy.modeling_vpf import VPFPolicy
from vpf_policy.processor_vpf import make_vpf_pre_post_processors


def frames(preset: str, n: int) -> torch.Tensor:
    cam = OnboardCamera(make_scene("blocks", 0), CAMERA_PRESETS[preset])
    states = expert_walk(get_path("path1")).states[:: max(1, 700 // n)][:n]
    imgs = torch.stack([torch.from_numpy(cam.render(s)).permute(2, 0, 1).float() / 255 for s in states])
    return imgs


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--batches", type=int, default=3)
    ap.add_argument("--batch-size", type=int, default=32)
    ap.add_argument("--backbones", default="efficientnet_lite0,efficientnet_lite0_blocks,vgg16")
    ap.add_argument("--cameras", default="cpu,paper")
    args = ap.parse_args()
    torch.set_num_threads(torch.get_num_threads())
    rows = []
    for preset in args.cameras.split(","):
        spec = CAMERA_PRESETS[preset]
        imgs = frames(preset, args.batch_size)
        for bb in args.backbones.split(","):
            # vgg16 with random init here: ImageNet weights need a download; speed does not depend on them.
            weights = "imagenet" if bb.startswith("efficientnet") else "none"
            feats = {}
            for dtype in ("fp32", "bf16"):
                cfg = VPFConfig.for_camera(spec.height, spec.width, backbone=bb, weights=weights,
                                           feature_dtype=dtype, device="cpu", push_to_hub=False)
                policy = VPFPolicy(cfg).eval()
                pre, _ = make_vpf_pre_post_processors(cfg)
                x = pre({"observation.images.front": imgs})["observation.images.front"]
                with torch.no_grad():
                    policy.features(x)  # warm-up (oneDNN primitive creation)
                    t0 = time.perf_counter()
                    for _ in range(args.batches):
                        f = policy.features(x)
                    dt = time.perf_counter() - t0
                feats[dtype] = f
                rows.append({"camera": preset, "backbone": bb, "weights": weights, "dtype": dtype,
                             "images_per_s": round(args.batches * len(x) / dt, 1),
                             "ms_per_image": round(1000 * dt / (args.batches * len(x)), 2),
                             "feature_dim": int(f.shape[1])})
                print(rows[-1])
            err = (feats["bf16"] - feats["fp32"]).norm() / feats["fp32"].norm()
            cos = torch.nn.functional.cosine_similarity(feats["bf16"], feats["fp32"], dim=1)
            rows[-1]["bf16_rel_l2_error"] = round(float(err), 4)
            rows[-1]["bf16_min_cosine"] = round(float(cos.min()), 4)
            rows[-1]["bf16_speedup"] = round(rows[-1]["images_per_s"] / rows[-2]["images_per_s"], 2)
    write_result("features", {"batch_size": args.batch_size, "rows": rows})


if __name__ == "__main__":
    main()
