# 0.62 m/s planned with 0.42 m strides (0.3 s swing, 0.03 s double support): the ladder's top rung, past the
# issue's 0.55 m/s aim. iCub's default gains walk it 20 s at 0.640 m/s in the nominal simulator (two-stance
# heading loop); ergoCub's fall at 3.1 s. Under the error model nothing walks half the draws past about 0.57 m/s.
name: walk-0.6-long
description: "straight walk at 0.62 m/s planned (0.3 s swing, 0.03 s double support, 0.42 m strides)"
duration_s: 20.0
steps: 48
first_swing_foot: left
stride_m: 0.42
initial_double_support_s: 1.0
double_support_s: 0.03
swing_s: 0.3
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
