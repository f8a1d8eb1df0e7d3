# @package jitter
# Path augmentation as in the paper (Sec. 3.3): every recorded pose of every jittered copy gets
# U[-position, position] metres added to x and to y, and U[-heading, heading] rad to its heading.
position: 1.0               # metres (paper: 1.0)
heading: 0.1                # rad (paper: 0.1)
