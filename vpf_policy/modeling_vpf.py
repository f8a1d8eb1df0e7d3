"""The `vpf` policy: camera image -> yaw that turns the drone towards its next waypoint.

    policy = VPFPolicy(VPFConfig.for_camera(144, 256)); yaw = policy.select_action(batch)

The paper's architecture: an ImageNet-pretrained convolutional backbone, frozen, its feature
map flattened, then Linear(., 512) -> ReLU -> Linear(512, 1), trained with MSE on the true yaw.
Inputs arrive ImageNet-normalised from the policy's preprocessor (processor_vpf.py).
"""

from __future__ import annotations

import contextlib
import contextvars
import math

import torch
from torch import Tensor, nn

from lerobot.policies.pretrained import PreTrainedPolicy
from vpf_policy.backbones import build_backbone, feature_shape
from vpf_policy.configuration_vpf import ACTION_KEY, IMAGE_KEY, VPFConfig

# Set while from_pretrained builds the model: the checkpoint holds the backbone weights, so the
# constructor must not fetch them again (VGG-16's ImageNet weights may not be downloadable).
_LOADING_CHECKPOINT = contextvars.ContextVar("vpf_loading_checkpoint", default=False)


def cpu_has_bf16() -> bool:
    """AMX or AVX512-bf16: bf16 matmuls and convolutions run natively."""
    try:
        flags = open("/proc/cpuinfo").read()
    except OSError:
        return False
    return any(f in flags for f in (" amx_bf16", " avx512_bf16"))


def resolve_feature_dtype(choice: str, device: torch.device | str) -> torch.dtype:
    if choice == "bf16":
        return torch.bfloat16
    if choice == "fp32":
        return torch.float32
    return torch.bfloat16 if (torch.device(device).type == "cuda" or cpu_has_bf16()) else torch.float32


class VPFPolicy(PreTrainedPolicy):
    config_class = VPFConfig
    name = "vpf"

    def __init__(self, config: VPFConfig, dataset_stats=None, dataset_meta=None, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        weights = "none" if _LOADING_CHECKPOINT.get() else config.weights
        self.backbone, _ = build_backbone(config.backbone, weights, seed=config.init_seed)
        if config.freeze_backbone:
            self.backbone.requires_grad_(False)
        _, h, w = config.image_shape
        self.feature_dim = math.prod(feature_shape(config.backbone, h, w))
        gen_state = torch.random.get_rng_state()
        torch.manual_seed(config.init_seed)  # the head's init is seeded too, without touching global RNG use
        self.head = nn.Sequential(
            nn.Dropout(config.dropout),
            nn.Linear(self.feature_dim, config.hidden_dim),
            nn.ReLU(),
            nn.Dropout(config.dropout),
            nn.Linear(config.hidden_dim, 1),
        )
        torch.random.set_rng_state(gen_state)
        self.register_buffer("feature_scale", torch.tensor(float(config.feature_scale)))

    # ---------------------------------------------------------------- LeRobot API
    @classmethod
    def from_pretrained(cls, pretrained_name_or_path, **kwargs):
        token = _LOADING_CHECKPOINT.set(True)
        try:
            return super().from_pretrained(pretrained_name_or_path, **kwargs)
        finally:
            _LOADING_CHECKPOINT.reset(token)

    def train(self, mode: bool = True):
        super().train(mode)
        if self.config.freeze_backbone:
            self.backbone.eval()  # frozen means frozen BatchNorm statistics too
        return self

    def get_optim_params(self):
        return [p for p in self.parameters() if p.requires_grad]

    def reset(self):
        pass  # no state between steps: each image is judged on its own, as in the paper

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict]:
        pred = self.predict_yaw(batch[IMAGE_KEY])
        target = batch[ACTION_KEY].reshape(len(pred), -1)[:, 0].to(pred.dtype)
        loss = nn.functional.mse_loss(pred, target)
        return loss, {"mse": float(loss.detach())}

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        return self.predict_yaw(batch[IMAGE_KEY])[:, None, None]  # (B, chunk=1, action_dim=1)

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        self.eval()
        return self.predict_action_chunk(batch)[:, 0]  # (B, 1)

    # ---------------------------------------------------------------- pieces (also used by the trainer)
    def features(self, images: Tensor) -> Tensor:
        """Flattened backbone features of ImageNet-normalised images (B, 3, H, W) -> (B, D), fp32."""
        device = images.device
        dtype = resolve_feature_dtype(self.config.feature_dtype, device)
        grad = not self.config.freeze_backbone and torch.is_grad_enabled()
        autocast = (torch.autocast(device.type, dtype=torch.bfloat16) if dtype == torch.bfloat16
                    else contextlib.nullcontext())
        with torch.set_grad_enabled(grad), autocast:
            fmap = self.backbone(images.contiguous(memory_format=torch.channels_last))
        return fmap.flatten(1).float()

    def head_from_features(self, feats: Tensor) -> Tensor:
        """Yaw (B,) from flattened backbone features (cached or fresh)."""
        return self.head(feats * self.feature_scale)[:, 0]

    def predict_yaw(self, images: Tensor) -> Tensor:
        if tuple(images.shape[1:]) != self.config.image_shape:
            raise ValueError(f"this vpf checkpoint expects images of shape {self.config.image_shape} (C, H, W), got "
                             f"{tuple(images.shape[1:])}: use the camera preset it was trained with")
        return self.head_from_features(self.features(images))
