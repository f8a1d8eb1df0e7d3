# Default: EfficientNet-Lite0 with ImageNet weights shipped by a PyPI package (works offline).
backbone: efficientnet_lite0
weights: imagenet           # imagenet | none (seeded random init) | /path/to/state_dict.pth
freeze_backbone: true       # the paper freezes the convolutional layers
hidden_dim: 512             # paper: Linear(., 512) -> ReLU -> Linear(512, 1)
dropout: 0.0
