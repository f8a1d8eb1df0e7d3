# The paper's onboard camera: 512x288, 90 degree horizontal field of view.
name: paper
width: 512
height: 288
hfov_deg: 90.0
