# @package jitter
# The paper's augmentation with the heading jitter widened to ±0.3 rad (wide_smooth builds on it).
# With ±0.1 rad the expert turns onto each new segment in one step, so no training pose faces the
# old segment just past a corner; the policy never learns to turn hard and overshoots into views it
# has not seen. ±0.3 rad covers those poses (BENCHMARKS.md, Table 2: paths 1-3 completed, path4 lost).
position: 1.0               # metres
heading: 0.3                # rad
