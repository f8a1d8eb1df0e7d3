# @package _global_
# Our best recipe: `wide` (±1 m, ±0.3 rad) plus a recording expert that turns at most 0.15 rad per
# 0.2 m step. The paper's expert turns onto each new segment in one step, so even with ±0.3 rad the
# data holds no pose that faces the old segment while its label asks for a sharp turn; a rounded
# corner puts those poses (mid-turn, large labels) into every copy. See BENCHMARKS.md, Table 2.
jitter:
  position: 1.0             # metres
  heading: 0.3              # rad
flight:
  expert_max_turn: 0.15     # rad per step while recording (0.75 rad/m: a 1 rad corner takes 1.3 m)
