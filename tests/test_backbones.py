"""Tests for vpf_policy.backbones (CPU, offline, a few seconds)."""

from __future__ import annotations

import math
import socket
from pathlib import Path

import pytest
import torch
import torch.nn.functional as F

from vpf_policy import backbones as B

MEAN = torch.tensor(B.IMAGENET_MEAN).view(1, 3, 1, 1)
STD = torch.tensor(B.IMAGENET_STD).view(1, 3, 1, 1)


def _normalise(rgb01: torch.Tensor) -> torch.Tensor:
    return (rgb01 - MEAN) / STD


def _synthetic_images(size: int = 128) -> torch.Tensor:
    """Six deterministic structured RGB images in [0, 1]: gradients, checkerboard, rings..."""
    yy, xx = torch.meshgrid(torch.linspace(0, 1, size), torch.linspace(0, 1, size), indexing="ij")
    r = ((xx - 0.5) ** 2 + (yy - 0.5) ** 2).sqrt()
    imgs = [
        torch.stack([xx, yy, 1 - xx]),
        ((torch.sin(xx * 40) > 0) ^ (torch.sin(yy * 40) > 0)).float().expand(3, -1, -1),
        torch.stack([0.5 + 0.5 * torch.sin(xx * 30), 0.5 + 0.5 * torch.sin(yy * 20),
                     0.5 + 0.5 * torch.cos((xx + yy) * 25)]),
        torch.stack([(r < 0.3).float(), 0.3 + 0 * r, 1 - 0.5 * (r < 0.3).float()]),
        (0.5 + 0.5 * torch.sin(r * 60)).expand(3, -1, -1),
        torch.stack([(xx * 8).floor() % 2, (yy * 6).floor() % 2, 0.5 + 0 * xx]),
    ]
    return torch.stack(imgs)


def _grace_hopper() -> torch.Tensor:
    """The Grace Hopper portrait shipped with matplotlib, centre crop 224, in [0, 1]."""
    cbook = pytest.importorskip("matplotlib.cbook")
    Image = pytest.importorskip("PIL.Image")
    try:
        path = cbook.get_sample_data("grace_hopper.jpg", asfileobj=False)
    except Exception:
        pytest.skip("matplotlib sample image grace_hopper.jpg not available")
    img = Image.open(path).convert("RGB")
    w, h = img.size
    c = int(min(w, h) * 0.875)  # the usual 87.5% centre crop
    left, top = (w - c) // 2, (h - c) // 2
    img = img.crop((left, top, left + c, top + c)).resize((224, 224), Image.BICUBIC)
    arr = torch.frombuffer(bytearray(img.tobytes()), dtype=torch.uint8).view(224, 224, 3)
    return arr.permute(2, 0, 1).float().div(255)[None]


@pytest.fixture(scope="module")
def lite0_classifier() -> B.EfficientNetLite0:
    return B.efficientnet_lite0("imagenet", num_classes=1000).eval()


def test_lite0_weights_load_strictly():
    path = B.lite0_weights_path()
    assert path.is_file() and path.suffix == ".pth"
    state = B.lite0_imagenet_state_dict()
    model = B.EfficientNetLite0(num_classes=1000)
    result = model.load_state_dict(state, strict=True)
    assert not result.missing_keys and not result.unexpected_keys
    # Same key set both ways (buffers included), and the backbone is the same minus _fc.
    assert set(model.state_dict()) == set(state)
    backbone = B.EfficientNetLite0()
    assert set(backbone.state_dict()) == {k for k in state if not k.startswith("_fc.")}


def _trained_like(model: torch.nn.Module) -> tuple[float, float]:
    """(lowest prediction entropy, mean pairwise cosine of logits) over the synthetic images."""
    with torch.no_grad():
        logits = model(_normalise(_synthetic_images()))
    p = logits.softmax(-1)
    entropy = -(p * p.clamp_min(1e-12).log()).sum(-1)
    cos = F.cosine_similarity(logits[:, None], logits[None], dim=-1)
    n = len(logits)
    return entropy.min().item(), ((cos.sum() - n) / (n * n - n)).item()


def test_pretrained_behaves_trained_random_does_not(lite0_classifier):
    # A trained classifier is confident on some structured images (entropy far below
    # log(1000) = 6.9) and its logits depend on the image. A random network collapses:
    # near-uniform, nearly image-independent logits. Measured at 128 px: trained min
    # entropy 0.35 / cosine 0.26; random seeds 0-5 min entropy >= 5.8 / cosine >= 0.97.
    min_entropy, cos = _trained_like(lite0_classifier)
    assert min_entropy < 3.0 and cos < 0.8, (min_entropy, cos)
    for seed in (0, 1):
        random_net = B.efficientnet_lite0("none", seed=seed, num_classes=1000).eval()
        min_entropy, cos = _trained_like(random_net)
        assert not (min_entropy < 3.0 and cos < 0.8), (seed, min_entropy, cos)
        assert min_entropy > 0.6 * math.log(1000) and cos > 0.9


def test_pretrained_recognises_a_real_photo(lite0_classifier):
    x = _normalise(_grace_hopper())
    with torch.no_grad():
        top5 = lite0_classifier(x).softmax(-1)[0].topk(5).indices.tolist()
    # 652 military uniform (the ground truth), 400 academic gown, 457 bow tie,
    # 667 mortarboard, 834 suit, 906 windsor tie.
    assert 652 in top5, top5
    assert top5[0] in {400, 457, 652, 667, 834, 906}, top5


def test_input_normalisation_matches_bn_statistics(lite0_classifier):
    # The weights expect (rgb255 - 127) / 128; the model converts ImageNet-normalised
    # input to that. If the conversion is right the stem's pre-BN per-channel variance
    # on a natural image matches the trained running_var (ImageNet mean/std fed
    # directly would give ~5x, |log ratio| ~1.6).
    m = lite0_classifier
    seen = []
    hook = m._bn0.register_forward_hook(lambda mod, inp, out: seen.append(inp[0]))
    try:
        with torch.no_grad():
            m(_normalise(_grace_hopper()))
    finally:
        hook.remove()
    y = seen[0]
    live = m._bn0.running_var > 1e-3  # a few stem channels are dead (var 0)
    ratio = (y.var((0, 2, 3))[live] / m._bn0.running_var[live]).log().abs().median()
    assert ratio < 0.5, ratio


@pytest.mark.parametrize("name, channels, h, w", [
    ("efficientnet_lite0", 1280, 5, 8),  # TF "same" padding: ceil(144/32) = 5
    ("vgg16", 512, 4, 8),                # max-pool floors: 144 -> 72 -> 36 -> 18 -> 9 -> 4
])
def test_feature_shapes(name, channels, h, w):
    assert B.feature_shape(name, 144, 256) == (channels, h, w)
    net, out_channels = B.build_backbone(name, "none" if name == "vgg16" else None)
    assert out_channels == channels == B.BACKBONES[name].out_channels
    with torch.no_grad():
        out = net.eval()(torch.zeros(1, 3, 144, 256))
    assert out.shape == (1, channels, h, w)


def test_random_init_is_seeded_and_leaves_global_rng_alone():
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    a, _ = B.build_backbone("vgg16", "none", seed=7)
    after = torch.rand(3)
    b, _ = B.build_backbone("vgg16", "none", seed=7)
    c, _ = B.build_backbone("vgg16", "none", seed=8)
    assert torch.equal(after, expected)
    assert torch.equal(a[0].weight, b[0].weight) and not torch.equal(a[0].weight, c[0].weight)


def test_local_state_dict_files(tmp_path: Path):
    ref = B.vgg16_features("none", seed=3)
    feats = tmp_path / "vgg16_features.pth"
    torch.save(ref.state_dict(), feats)
    full = tmp_path / "vgg16_full.pth"  # torchvision vgg16 layout: features.* + classifier.*
    torch.save({**{f"features.{k}": v for k, v in ref.state_dict().items()},
                "classifier.6.bias": torch.zeros(1000)}, full)
    for path in (feats, full):
        net, _ = B.build_backbone("vgg16", str(path))
        assert torch.equal(net[28].weight, ref[28].weight)

    lite = tmp_path / "lite0.pth"
    torch.save(B.lite0_imagenet_state_dict(), lite)
    net, _ = B.build_backbone("efficientnet_lite0", str(lite))
    assert torch.equal(net._conv_head.weight, B.lite0_imagenet_state_dict()["_conv_head.weight"])
    with pytest.raises(B.BackboneWeightsError):  # vgg weights do not fit lite0
        B.build_backbone("efficientnet_lite0", str(feats))


def test_vgg16_imagenet_offline_raises_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv("TORCH_HOME", str(tmp_path))  # empty cache: no vgg16-397923af.pth
    monkeypatch.setattr(torch.hub, "_hub_dir", None, raising=False)  # no set_dir override

    def no_network(*args, **kwargs):
        raise OSError(101, "Network is unreachable")

    # Blocks the reachability probe and urllib's own connection alike.
    monkeypatch.setattr(socket, "create_connection", no_network)
    with pytest.raises(B.BackboneWeightsError) as err:
        B.build_backbone("vgg16", "imagenet")
    msg = str(err.value)
    assert "offline" in msg and "network" in msg
    assert "vgg16-397923af.pth" in msg and "weights='none'" in msg and "efficientnet_lite0" in msg
    assert isinstance(err.value, RuntimeError)


def test_unknown_name_or_weights():
    with pytest.raises(ValueError, match="efficientnet_lite0, efficientnet_lite0_blocks, vgg16"):
        B.build_backbone("resnet50", "imagenet")
    with pytest.raises(ValueError, match="efficientnet_lite0"):
        B.feature_shape("resnet50", 144, 256)
    for bad in ("imagenet21k", "/no/such/file.pth"):
        with pytest.raises(ValueError, match="'imagenet', 'none'"):
            B.build_backbone("vgg16", bad)
