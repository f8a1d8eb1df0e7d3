# The `mountains` world (vpf_data/scenes/mountains.py).
name: mountains
seed: 0   # procedural layout seed
