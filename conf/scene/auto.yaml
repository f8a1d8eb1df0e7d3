# The scene the selected path belongs to.
name: auto
seed: 0   # procedural layout seed (blocks placement, terrain, trees)
