"""LeRobot's own tools on this project: lerobot-train on a recorded dataset, lerobot-eval in the
gym env, and the env config `vpf` (tiny camera, VGG-16 with random weights, CPU, offline; ~1 min).

lerobot-train is given `--dataset.episodes=[0]`: LeRobot knows nothing of the dataset's
train/test splits, so without it the held-out test episodes would be trained on too.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

BIN = Path(sys.executable).parent
PATH1_TINY = {"height": 36, "width": 64}


def _env(tmp: Path) -> dict:
    env = dict(os.environ)
    env.update(HF_HUB_OFFLINE="1", HF_LEROBOT_HOME=str(tmp / "lerobot_home"), WANDB_MODE="disabled",
               TOKENIZERS_PARALLELISM="false")
    return env


def _run(cmd: list[str], tmp: Path, timeout: int = 300) -> subprocess.CompletedProcess:
    exe = BIN / cmd[0]
    if not exe.exists():
        pytest.skip(f"{cmd[0]} is not installed next to {sys.executable}")
    proc = subprocess.run([str(exe), *cmd[1:]], cwd=tmp, env=_env(tmp), capture_output=True, text=True,
                          timeout=timeout)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout[-4000:]}\n{proc.stderr[-6000:]}"
    return proc


@pytest.fixture(scope="module")
def dataset(tiny_dataset) -> tuple[str, Path]:
    """The session's tiny recorded dataset of path1 (conftest: 2 train episodes, 1 test episode)."""
    return tiny_dataset.repo_id, tiny_dataset.root


def _one_frame() -> torch.Tensor:
    from vpf_data.camera import get_camera
    from vpf_data.paths import get_path

    p = get_path("path1")
    frame = get_camera(p.scene, "tiny").render([*p.waypoints[0], p.altitude, p.heading0])
    return torch.from_numpy(frame).permute(2, 0, 1).float()[None] / 255.0  # (1, 3, H, W) in [0, 1]


def test_lerobot_train_and_reload(dataset, tmp_path):
    from safetensors.torch import load_file

    from vpf_policy.checkpoint import load_policy
    from vpf_policy.configuration_vpf import IMAGE_KEY, VPFConfig
    from vpf_policy.modeling_vpf import VPFPolicy

    repo_id, root = dataset
    out = tmp_path / "train"
    _run(["lerobot-train", "--policy.discover_packages_path=vpf_policy", "--policy.type=vpf",
          "--policy.backbone=vgg16", "--policy.weights=none", f"--dataset.repo_id={repo_id}",
          f"--dataset.root={root}", "--dataset.episodes=[0]", "--dataset.video_backend=pyav",
          "--policy.push_to_hub=false", "--policy.device=cpu", "--steps=3", "--batch_size=4",
          "--num_workers=0", "--eval_freq=0", "--save_freq=3", f"--output_dir={out}",
          "--wandb.enable=false"], tmp_path)
    ckpt = out / "checkpoints" / "last" / "pretrained_model"
    for name in ("config.json", "model.safetensors", "policy_preprocessor.json", "policy_postprocessor.json"):
        assert (ckpt / name).is_file(), name
    cfg = json.loads((ckpt / "config.json").read_text())
    assert cfg["type"] == "vpf" and cfg["backbone"] == "vgg16"
    assert cfg["input_features"][IMAGE_KEY]["shape"] == [3, PATH1_TINY["height"], PATH1_TINY["width"]]

    # Both loaders: the project's (output dir resolves to checkpoints/last) and LeRobot's.
    policy, pre, post = load_policy(out)
    direct = VPFPolicy.from_pretrained(ckpt).eval()
    frame = _one_frame()
    with torch.no_grad():
        yaw = post(policy.select_action(pre({IMAGE_KEY: frame[0]})))
        batch = pre({IMAGE_KEY: frame[0]})
        yaw_direct = direct.select_action(batch)

        # The trained weights themselves, applied by hand: frozen backbone, then the two-layer head.
        sd = load_file(ckpt / "model.safetensors")
        x = (frame - torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1)) / torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1)
        feats = policy.features(x) * sd["feature_scale"]
        hidden = torch.relu(feats @ sd["head.1.weight"].T + sd["head.1.bias"])
        yaw_manual = hidden @ sd["head.4.weight"].T + sd["head.4.bias"]
    assert yaw.shape == (1, 1)
    torch.testing.assert_close(yaw, yaw_direct)
    torch.testing.assert_close(yaw, yaw_manual, rtol=1e-4, atol=1e-5)

    # Training moved the head away from its (seeded) initialisation; the frozen backbone stayed put.
    init = VPFPolicy(VPFConfig.for_camera(PATH1_TINY["height"], PATH1_TINY["width"], backbone="vgg16",
                                          weights="none", device="cpu", push_to_hub=False)).state_dict()
    assert not torch.equal(init["head.1.weight"], sd["head.1.weight"])
    assert torch.equal(init["backbone.0.weight"], sd["backbone.0.weight"])


@pytest.fixture(scope="module")
def random_checkpoint(tmp_path_factory) -> Path:
    from vpf_policy.checkpoint import save_policy
    from vpf_policy.configuration_vpf import VPFConfig
    from vpf_policy.modeling_vpf import VPFPolicy
    from vpf_policy.processor_vpf import make_vpf_pre_post_processors

    cfg = VPFConfig.for_camera(PATH1_TINY["height"], PATH1_TINY["width"], backbone="vgg16", weights="none",
                               device="cpu", push_to_hub=False)
    policy = VPFPolicy(cfg)
    pre, post = make_vpf_pre_post_processors(cfg)
    return save_policy(policy, pre, post, tmp_path_factory.mktemp("ckpt") / "pretrained_model")


def test_lerobot_eval(random_checkpoint, tmp_path):
    out = tmp_path / "eval"
    # budget_factor keeps the episode short (~37 steps); the random policy cannot finish anyway
    _run(["lerobot-eval", "--env.type=vpf", "--env.discover_packages_path=vpf_policy", "--env.task=path1",
          "--env.camera=tiny", "--env.budget_factor=0.05", f"--policy.path={random_checkpoint}",
          "--eval.n_episodes=1", "--eval.batch_size=1", "--policy.device=cpu", f"--output_dir={out}"], tmp_path)
    info = json.loads((out / "eval_info.json").read_text())
    overall = info["overall"]
    assert overall["n_episodes"] == 1
    assert overall["pc_success"] == 0.0
    assert overall["avg_sum_reward"] < 0  # reward = minus cross-track distance
    assert info["per_group"]["vpf"]["n_episodes"] == 1
    videos = overall["video_paths"]
    assert len(videos) == 1 and Path(videos[0]).is_file()


def test_env_config_in_process():
    """The env config `vpf` as lerobot-eval uses it: features, policy features, make_env, observations."""
    from lerobot.envs.configs import EnvConfig
    from lerobot.envs.factory import make_env
    from lerobot.envs.utils import env_to_policy_features, preprocess_observation

    from vpf_policy.env import ENV_ID
    from vpf_policy.env_config import VPFEnvConfig

    assert EnvConfig.get_choice_class("vpf") is VPFEnvConfig
    cfg = VPFEnvConfig(task="path1", camera="tiny")
    assert cfg.gym_id == ENV_ID and cfg.type == "vpf"
    feats = env_to_policy_features(cfg)
    assert tuple(feats["observation.images.front"].shape) == (3, 36, 64)
    assert tuple(feats["observation.state"].shape) == (4,)
    assert tuple(feats["action"].shape) == (1,)

    envs = make_env(cfg, n_envs=1)
    vec = envs["vpf"][0]
    try:
        assert vec.call("_max_episode_steps")[0] == cfg.step_budget() == vec.envs[0].unwrapped.budget
        obs, _ = vec.reset(seed=[0])
        lr_obs = preprocess_observation(obs)
        assert lr_obs["observation.images.front"].shape == (1, 3, 36, 64)
        assert lr_obs["observation.images.front"].dtype == torch.float32
        assert float(lr_obs["observation.images.front"].max()) <= 1.0
        assert lr_obs["observation.state"].shape == (1, 4)
        obs, reward, terminated, truncated, info = vec.step(np.zeros((1, 1), dtype=np.float32))
        assert reward.shape == (1,) and reward[0] <= 0
        assert "is_success" in info
    finally:
        vec.close()
