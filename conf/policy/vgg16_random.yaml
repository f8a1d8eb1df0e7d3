# VGG-16 with seeded random-init weights: the paper's architecture where its weights are unavailable.
backbone: vgg16
weights: none
freeze_backbone: true
hidden_dim: 512
dropout: 0.0
