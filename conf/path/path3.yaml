# Reference path 3 (registered in vpf_data/paths.py; statistics after the paper's Table 1).
name: path3
scene: mountains     # the scene this path belongs to (scene=auto picks it)
file: null
altitude: null        # null = the path's own (2.5 m)
start_heading: null   # null = the path's own (bearing of the first segment)
