# The `blocks` world (vpf_data/scenes/blocks.py).
name: blocks
seed: 0   # procedural layout seed
