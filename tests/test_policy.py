"""The vpf policy as a LeRobot policy: round trip, processors, loss, bad checkpoints."""

from __future__ import annotations

import json

import pytest
import torch

from vpf_policy.checkpoint import CheckpointError, load_policy, save_policy
from vpf_policy.configuration_vpf import IMAGE_KEY, IMAGENET_MEAN, IMAGENET_STD, VPFConfig
from vpf_policy.modeling_vpf import VPFPolicy
from vpf_policy.processor_vpf import make_vpf_pre_post_processors


def tiny_policy(**kw) -> VPFPolicy:
    cfg = VPFConfig.for_camera(36, 64, device="cpu", push_to_hub=False, **kw)
    return VPFPolicy(cfg)


def test_architecture_is_the_papers_head_on_a_frozen_backbone():
    p = tiny_policy(backbone="vgg16", weights="none")
    linears = [m for m in p.head if isinstance(m, torch.nn.Linear)]
    assert [(m.in_features, m.out_features) for m in linears] == [(512 * 1 * 2, 512), (512, 1)]
    assert not any(q.requires_grad for q in p.backbone.parameters())
    assert all(q.requires_grad for q in p.head.parameters())
    assert set(p.get_optim_params()) == set(p.head.parameters())
    p.train()
    assert not p.backbone.training  # frozen BatchNorm statistics too


def test_only_the_camera_is_an_input():
    from lerobot.configs.types import FeatureType, PolicyFeature

    cfg = VPFConfig(input_features={IMAGE_KEY: PolicyFeature(FeatureType.VISUAL, (3, 36, 64)),
                                    "observation.state": PolicyFeature(FeatureType.STATE, (4,))},
                    output_features={"action": PolicyFeature(FeatureType.ACTION, (1,))}, device="cpu")
    cfg.validate_features()
    assert list(cfg.input_features) == [IMAGE_KEY]
    with pytest.raises(ValueError, match="needs the camera input"):
        VPFConfig(input_features={"observation.state": PolicyFeature(FeatureType.STATE, (4,))}, device="cpu").validate_features()


def test_preprocessor_normalises_with_imagenet_statistics():
    p = tiny_policy(backbone="vgg16", weights="none")
    pre, post = make_vpf_pre_post_processors(p.config, dataset_stats={IMAGE_KEY: {"mean": torch.zeros(3, 1, 1),
                                                                                   "std": torch.ones(3, 1, 1)}})
    img = torch.rand(3, 36, 64)
    out = pre({IMAGE_KEY: img})[IMAGE_KEY]
    mean, std = torch.tensor(IMAGENET_MEAN).view(3, 1, 1), torch.tensor(IMAGENET_STD).view(3, 1, 1)
    assert out.shape == (1, 3, 36, 64)  # batch dimension added
    torch.testing.assert_close(out[0], (img - mean) / std)
    yaw = torch.tensor([[0.3]])
    torch.testing.assert_close(post(yaw), yaw)  # radians stay radians


def test_save_and_load_round_trip_exactly(tmp_path):
    p = tiny_policy(backbone="efficientnet_lite0_blocks", weights="imagenet", init_seed=3)
    p.feature_scale.fill_(0.25)
    pre, post = make_vpf_pre_post_processors(p.config)
    save_policy(p, pre, post, tmp_path / "ckpt")
    q, pre2, post2 = load_policy(tmp_path / "ckpt")
    img = torch.rand(3, 36, 64, generator=torch.Generator().manual_seed(0))
    a = post(p.select_action(pre({IMAGE_KEY: img})))
    b = post2(q.select_action(pre2({IMAGE_KEY: img})))
    assert torch.equal(a, b)
    assert float(q.feature_scale) == 0.25
    assert json.loads((tmp_path / "ckpt" / "config.json").read_text())["type"] == "vpf"


def test_forward_loss_is_mse_and_falls_when_fitting_a_batch():
    p = tiny_policy(backbone="efficientnet_lite0_blocks", weights="imagenet")
    x = torch.randn(8, 3, 36, 64, generator=torch.Generator().manual_seed(1))
    y = torch.linspace(-0.5, 0.5, 8)  # (B,), as LeRobot's loader gives a (1,) feature
    loss0, info = p.forward({IMAGE_KEY: x, "action": y})
    torch.testing.assert_close(loss0, torch.mean((p.predict_yaw(x) - y) ** 2))
    p.feature_scale.fill_(1.0 / float(p.features(x).std()))  # as vpf-train does
    loss0, _ = p.forward({IMAGE_KEY: x, "action": y})
    opt = torch.optim.Adam(p.get_optim_params(), lr=1e-3)
    for _ in range(40):
        loss, _ = p.forward({IMAGE_KEY: x, "action": y[:, None]})  # (B, 1) works too
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert float(loss) < 0.2 * float(loss0)


def test_wrong_image_size_is_refused_clearly():
    p = tiny_policy(backbone="vgg16", weights="none")
    with pytest.raises(ValueError, match=r"expects images of shape \(3, 36, 64\)"):
        p.predict_yaw(torch.zeros(1, 3, 72, 128))


def test_bad_checkpoints(tmp_path):
    with pytest.raises(CheckpointError, match="does not exist"):
        load_policy(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(CheckpointError, match="no config.json"):
        load_policy(tmp_path / "empty")
    other = tmp_path / "act"
    other.mkdir()
    (other / "config.json").write_text(json.dumps({"type": "act"}))
    with pytest.raises(CheckpointError, match="holds a 'act' policy, not a vpf policy"):
        load_policy(other)
