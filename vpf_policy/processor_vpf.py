"""Pre/post-processing pipelines of the `vpf` policy (LeRobot processor pipelines).

    pre, post = make_vpf_pre_post_processors(config)

Preprocessing normalises the camera with ImageNet mean/std (what the backbones were trained
on, and what the paper does), whatever the dataset's own image statistics; the yaw target and
prediction stay in radians (identity).
"""

from __future__ import annotations

from typing import Any

import torch

from lerobot.processor import (
    AddBatchDimensionProcessorStep,
    DeviceProcessorStep,
    NormalizerProcessorStep,
    PolicyAction,
    PolicyProcessorPipeline,
    RenameObservationsProcessorStep,
    UnnormalizerProcessorStep,
)
from lerobot.processor.converters import policy_action_to_transition, transition_to_policy_action
from lerobot.utils.constants import POLICY_POSTPROCESSOR_DEFAULT_NAME, POLICY_PREPROCESSOR_DEFAULT_NAME
from vpf_policy.configuration_vpf import IMAGE_KEY, IMAGENET_MEAN, IMAGENET_STD, VPFConfig


def imagenet_stats() -> dict[str, dict[str, torch.Tensor]]:
    return {IMAGE_KEY: {"mean": torch.tensor(IMAGENET_MEAN).view(3, 1, 1),
                        "std": torch.tensor(IMAGENET_STD).view(3, 1, 1)}}


def make_vpf_pre_post_processors(
    config: VPFConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[PolicyProcessorPipeline[dict[str, Any], dict[str, Any]], PolicyProcessorPipeline[PolicyAction, PolicyAction]]:
    # Dataset statistics are accepted for LeRobot's factory but only the camera's ImageNet
    # statistics matter: state is never an input and the yaw is not normalised.
    stats = {k: v for k, v in (dataset_stats or {}).items() if k != IMAGE_KEY} | imagenet_stats()
    features = {**config.input_features, **config.output_features}
    pre = [
        RenameObservationsProcessorStep(rename_map={}),
        AddBatchDimensionProcessorStep(),
        DeviceProcessorStep(device=config.device),
        NormalizerProcessorStep(features=features, norm_map=config.normalization_mapping, stats=stats),
    ]
    post = [
        UnnormalizerProcessorStep(features=config.output_features, norm_map=config.normalization_mapping, stats=stats),
        DeviceProcessorStep(device="cpu"),
    ]
    return (
        PolicyProcessorPipeline[dict[str, Any], dict[str, Any]](steps=pre, name=POLICY_PREPROCESSOR_DEFAULT_NAME),
        PolicyProcessorPipeline[PolicyAction, PolicyAction](
            steps=post, name=POLICY_POSTPROCESSOR_DEFAULT_NAME,
            to_transition=policy_action_to_transition, to_output=transition_to_policy_action),
    )
