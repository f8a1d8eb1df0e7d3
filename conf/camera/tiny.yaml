# For tests only.
name: tiny
width: 64
height: 36
hfov_deg: 90.0
