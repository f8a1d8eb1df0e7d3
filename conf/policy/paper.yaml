# The paper's setup: VGG-16 convolutional layers, ImageNet weights (torchvision download; on a
# machine without network put vgg16-397923af.pth in the torch hub cache or pass a file path).
backbone: vgg16
weights: imagenet
freeze_backbone: true
hidden_dim: 512
dropout: 0.0
