# Long strides at a walking pace, iCub: 0.55 s swing, 0.1 s double support, 0.42 m strides (about 0.32 m/s). With
# the open heading the default gains fell at 10.1 s in the nominal simulator and walked 9 of 20 draws of the real
# robot's error model, and a robust `walktune tune --budget 150` found gains that walk 20 of 20 held-out draws; with
# the heading loop (iCub's profile) the defaults walk it, and 16-17 of 20 draws, and the robust tune 20 of 20
# (docs/robust.md, "Measured"). The README's tour moved to stride-0.48. The same gait as
# benchmarks/walks/edge-0.55-0.1-0.42.yaml.
name: stride-0.42
description: "straight walk with 0.42 m strides (0.55 s swing, 0.1 s double support, about 0.32 m/s)"
duration_s: 20.0
steps: 24
first_swing_foot: left
stride_m: 0.42
initial_double_support_s: 1.0
double_support_s: 0.1
swing_s: 0.55
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
