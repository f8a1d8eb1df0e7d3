"""Configuration of the `vpf` policy: a frozen ImageNet backbone plus a two-layer yaw head.

    from vpf_policy.configuration_vpf import VPFConfig
    cfg = VPFConfig(backbone="vgg16", weights="none")     # the paper's architecture, random init

Registered with LeRobot as policy type `vpf`, so LeRobot's factory and `lerobot-train` find it
(`--policy.discover_packages_path=vpf_policy --policy.type=vpf`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from lerobot.configs.policies import PreTrainedConfig
from lerobot.configs.types import FeatureType, NormalizationMode, PolicyFeature
from lerobot.optim.optimizers import AdamConfig
from lerobot.optim.schedulers import LRSchedulerConfig

IMAGE_KEY = "observation.images.front"  # the one input (contract: DESIGN.md)
ACTION_KEY = "action"  # the one output: yaw, rad

# ImageNet statistics: the backbones were trained on inputs normalised with these (paper Sec. 3.1).
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


@LRSchedulerConfig.register_subclass("vpf_step")
@dataclass
class StepDecaySchedulerConfig(LRSchedulerConfig):
    """The paper's schedule: multiply the lr by `gamma` every `fraction` of training."""

    fraction: float = 0.25  # paper: halve every 25 of 100 epochs
    gamma: float = 0.5
    num_warmup_steps: int = 0  # LeRobot's scheduler configs carry this field

    def build(self, optimizer, num_training_steps: int):
        from torch.optim.lr_scheduler import StepLR

        return StepLR(optimizer, step_size=max(1, math.ceil(self.fraction * num_training_steps)), gamma=self.gamma)


@PreTrainedConfig.register_subclass("vpf")
@dataclass
class VPFConfig(PreTrainedConfig):
    # --- architecture (paper: VGG-16 conv layers, frozen -> Linear(., 512) -> ReLU -> Linear(512, 1))
    backbone: str = "efficientnet_lite0_blocks"  # a name in vpf_policy.backbones.BACKBONES
    weights: str = "imagenet"  # "imagenet", "none" (seeded random init) or a local state-dict file
    freeze_backbone: bool = True  # frozen conv features (paper); enables the feature cache
    hidden_dim: int = 512  # width of the head's hidden layer (paper: 512)
    dropout: float = 0.0  # dropout before each head layer
    # Precision of the frozen backbone's forward pass: "bf16" (autocast), "fp32", or "auto"
    # (bf16 on CUDA and on CPUs with AMX / AVX512-bf16, else fp32). The head is always fp32.
    feature_dtype: str = "auto"
    init_seed: int = 0  # seeds random-init weights (backbone with weights=none, and the head)
    # Multiplies the flattened backbone features before the head. vpf-train sets it to
    # 1 / (global std of the training features) so the head sees unit-scale inputs.
    feature_scale: float = 1.0

    # --- training presets used by lerobot-train (vpf-train has its own, equal, Hydra fields)
    optimizer_lr: float = 1e-4  # Adam (paper)
    scheduler_fraction: float = 0.25  # halve the lr every quarter of training (paper: every 25 of 100 epochs)

    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.MEAN_STD,  # ImageNet mean/std, set by the processor
            "STATE": NormalizationMode.IDENTITY,  # never an input; kept untouched
            "ACTION": NormalizationMode.IDENTITY,  # yaw stays in radians
        }
    )

    def __post_init__(self):
        super().__post_init__()
        if self.hidden_dim < 1:
            raise ValueError(f"hidden_dim must be >= 1, got {self.hidden_dim}")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {self.dropout}")
        if self.feature_dtype not in ("auto", "bf16", "fp32"):
            raise ValueError(f"feature_dtype must be auto, bf16 or fp32, got {self.feature_dtype!r}")

    def validate_features(self) -> None:
        """Keep only the front camera as input (state and extras are for analysis, never inputs)."""
        if not self.input_features or IMAGE_KEY not in self.input_features:
            raise ValueError(f"the vpf policy needs the camera input {IMAGE_KEY!r}; got inputs "
                             f"{list(self.input_features or {})}")
        cam = self.input_features[IMAGE_KEY]
        if cam.type is not FeatureType.VISUAL or len(cam.shape) != 3:
            raise ValueError(f"{IMAGE_KEY} must be a (3, H, W) visual feature, got {cam}")
        self.input_features = {IMAGE_KEY: cam}
        if not self.output_features:
            self.output_features = {ACTION_KEY: PolicyFeature(type=FeatureType.ACTION, shape=(1,))}
        if ACTION_KEY not in self.output_features or tuple(self.output_features[ACTION_KEY].shape) != (1,):
            raise ValueError(f"the vpf policy predicts {ACTION_KEY!r} of shape (1,), got {self.output_features}")

    @property
    def image_shape(self) -> tuple[int, int, int]:
        return tuple(self.input_features[IMAGE_KEY].shape)

    @classmethod
    def for_camera(cls, height: int, width: int, **kwargs) -> "VPFConfig":
        """A config for frames of the given size (outside LeRobot's factory, which fills features)."""
        return cls(
            input_features={IMAGE_KEY: PolicyFeature(type=FeatureType.VISUAL, shape=(3, height, width))},
            output_features={ACTION_KEY: PolicyFeature(type=FeatureType.ACTION, shape=(1,))},
            **kwargs,
        )

    @property
    def observation_delta_indices(self) -> None:
        return None  # one frame, no history (the paper feeds each image on its own)

    @property
    def action_delta_indices(self) -> None:
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None

    def get_optimizer_preset(self) -> AdamConfig:
        return AdamConfig(lr=self.optimizer_lr, weight_decay=0.0)

    def get_scheduler_preset(self) -> StepDecaySchedulerConfig:
        return StepDecaySchedulerConfig(fraction=self.scheduler_fraction)
