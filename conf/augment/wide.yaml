# @package jitter
# Our best shipped recipe: the paper's augmentation with the heading jitter widened to ±0.3 rad.
# With ±0.1 rad the expert turns onto each new segment in one step, so no training pose faces the
# old segment just past a corner; the policy never learns to turn hard and overshoots into views it
# has not seen. ±0.3 rad covers those poses (BENCHMARKS.md, Table 2: path1 and path2 completed).
position: 1.0               # metres
heading: 0.3                # rad
