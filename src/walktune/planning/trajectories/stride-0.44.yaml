# Long strides at a walking pace, iCub: 0.6 s swing, 0.2 s double support, 0.44 m strides (about 0.27 m/s). Before
# the swing foot moved over 90 % of its swing the default gains fell at 8.4 s and walked 2 of 20 draws of the real
# robot's error model, and a robust `walktune tune --budget 150` found gains that walk 20 of 20 held-out draws; now
# the defaults walk it, and 15 of 20 draws (docs/robust.md, "Measured"). The README's tour moved on (now stride-0.48).
# The same gait as benchmarks/walks/edge-0.6-0.2-0.44.yaml.
name: stride-0.44
description: "straight walk with 0.44 m strides (0.6 s swing, 0.2 s double support, about 0.27 m/s)"
duration_s: 20.0
steps: 20
first_swing_foot: left
stride_m: 0.44
initial_double_support_s: 1.0
double_support_s: 0.2
swing_s: 0.6
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
