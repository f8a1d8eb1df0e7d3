# EfficientNet-Lite0 including its 1x1 head conv (1280 x 5 x 8 features at the cpu camera).
backbone: efficientnet_lite0
weights: imagenet
freeze_backbone: true
hidden_dim: 512
dropout: 0.0
