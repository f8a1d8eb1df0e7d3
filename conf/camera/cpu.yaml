# Half the paper's resolution: the default on a CPU-only machine.
name: cpu
width: 256
height: 144
hfov_deg: 90.0
