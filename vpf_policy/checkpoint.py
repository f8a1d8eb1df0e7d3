"""Saving and loading a trained policy as a LeRobot pretrained-model directory.

    policy, pre, post = load_policy("outputs/train/.../checkpoint/pretrained_model")

The directory holds config.json + model.safetensors (save_pretrained) and the pre/post
processor pipelines, exactly what lerobot-train writes, so either trainer's output loads here.
"""

from __future__ import annotations

import json
from pathlib import Path


class CheckpointError(RuntimeError):
    """A checkpoint is missing, incomplete or not a vpf policy."""


def save_policy(policy, preprocessor, postprocessor, directory: Path) -> Path:
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    policy.save_pretrained(directory)
    preprocessor.save_pretrained(directory)
    postprocessor.save_pretrained(directory)
    return directory


def resolve_pretrained_dir(path) -> Path:
    """Accept the pretrained_model dir itself, a vpf-train output dir, or a lerobot-train output dir."""
    p = Path(path).expanduser()
    for candidate in (p, p / "checkpoint" / "pretrained_model", p / "pretrained_model",
                      p / "checkpoints" / "last" / "pretrained_model"):
        if (candidate / "config.json").is_file():
            return candidate
    if not p.exists():
        raise CheckpointError(f"no checkpoint at {p}: the folder does not exist")
    raise CheckpointError(f"no checkpoint at {p}: no config.json (expected a LeRobot pretrained_model folder)")


def load_policy(path, device: str = "cpu"):
    """(policy, preprocessor, postprocessor) from a checkpoint folder, with one clear error if unusable."""
    from lerobot.processor import PolicyProcessorPipeline
    from lerobot.processor.converters import policy_action_to_transition, transition_to_policy_action

    from vpf_policy.modeling_vpf import VPFPolicy

    d = resolve_pretrained_dir(path)
    cfg = json.loads((d / "config.json").read_text())
    if cfg.get("type") != "vpf":
        raise CheckpointError(f"{d} holds a {cfg.get('type')!r} policy, not a vpf policy")
    if not (d / "model.safetensors").is_file():
        raise CheckpointError(f"{d} has no model.safetensors (incomplete checkpoint)")
    policy = VPFPolicy.from_pretrained(d)
    policy.config.device = device
    policy.to(device).eval()
    overrides = {"device_processor": {"device": device}}
    try:
        pre = PolicyProcessorPipeline.from_pretrained(d, config_filename="policy_preprocessor.json", overrides=overrides)
        post = PolicyProcessorPipeline.from_pretrained(
            d, config_filename="policy_postprocessor.json", overrides={"device_processor": {"device": "cpu"}},
            to_transition=policy_action_to_transition, to_output=transition_to_policy_action)
    except FileNotFoundError:
        from vpf_policy.processor_vpf import make_vpf_pre_post_processors

        pre, post = make_vpf_pre_post_processors(policy.config)  # checkpoints without processors
    return policy, pre, post
