# Default: EfficientNet-Lite0 with ImageNet weights shipped by a PyPI package (works offline),
# features taken after its last MBConv block (320 x 5 x 8 at the cpu camera): the head's first
# layer is 4x smaller than on the 1280-channel head conv, and trains 4x faster on 2 cores.
backbone: efficientnet_lite0_blocks
weights: imagenet           # imagenet | none (seeded random init) | /path/to/state_dict.pth
freeze_backbone: true       # the paper freezes the convolutional layers
hidden_dim: 512             # paper: Linear(., 512) -> ReLU -> Linear(512, 1)
dropout: 0.0
