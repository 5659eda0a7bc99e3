# iCub v2.7 simulation model from the PyPI package icub-models (CC BY-SA 4.0), built at load time.
name: icub
description: iCub v2.7 (iCubGazeboV2_7 from icub-models 3.2.0), 33 kg, 23 controlled joints
source:
  kind: icub-models
  variant: iCubGazeboV2_7
base_link: root_link
# iCub's root_link has x backward: yaw pi makes the robot face world +x.
base_yaw_rad: 3.141592653589793
controlled_joints:
  - l_hip_pitch
  - l_hip_roll
  - l_hip_yaw
  - l_knee
  - l_ankle_pitch
  - l_ankle_roll
  - r_hip_pitch
  - r_hip_roll
  - r_hip_yaw
  - r_knee
  - r_ankle_pitch
  - r_ankle_roll
  - torso_pitch
  - torso_roll
  - torso_yaw
  - l_shoulder_pitch
  - l_shoulder_roll
  - l_shoulder_yaw
  - l_elbow
  - r_shoulder_pitch
  - r_shoulder_roll
  - r_shoulder_yaw
  - r_elbow
feet:
  left:
    sole_frame: l_sole
    ft_frame: l_foot
    # contact box in the sole frame: centre and full size, metres (the URDF's own foot collision box)
    box_center_m: [0.0265, 0.005, -0.0055]
    box_size_m: [0.16, 0.072, 0.01]
  right:
    sole_frame: r_sole
    ft_frame: r_foot
    box_center_m: [0.0265, -0.005, -0.0055]
    box_size_m: [0.16, 0.072, 0.01]
torso_frame: chest
pelvis_frame: root_link
# Actuator groups: position servos (kp N m/rad, kv N m s/rad) with torque limits (N m) and the motors'
# reflected inertia (armature, kg m^2): iCub's leg and torso joints are brushless motors behind 100:1
# harmonic drives, a rotor of about 5e-6 kg m^2 reflected as 5e-6 x 100^2 = 0.05 kg m^2. Without it the
# light swing leg under kv 100 oscillated at the tick rate once its hip hit the torque limit (+-55.5 N m
# every 10 ms) and every gait faster than 0.1 m/s fell; the arms' small motors are left out.
# Leg efforts are the URDF's (hip pitch 55.5, others 37). The URDF's torso and arm efforts are the
# 50000 placeholder: we use 50 N m for the torso (iCub's torso motors are rated about that) and
# 20 N m for the arms (shoulder/elbow rated continuous torque is below that).
actuator_groups:
  - joints: [l_hip_pitch, l_hip_roll, l_hip_yaw, l_knee, l_ankle_pitch, l_ankle_roll,
             r_hip_pitch, r_hip_roll, r_hip_yaw, r_knee, r_ankle_pitch, r_ankle_roll]
    kp: 3000.0
    kv: 100.0
    effort_limit_nm: urdf
    armature_kg_m2: 0.05
  - joints: [torso_pitch, torso_roll, torso_yaw]
    kp: 1500.0
    kv: 50.0
    effort_limit_nm: 50.0
    armature_kg_m2: 0.05
  - joints: [l_shoulder_pitch, l_shoulder_roll, l_shoulder_yaw, l_elbow,
             r_shoulder_pitch, r_shoulder_roll, r_shoulder_yaw, r_elbow]
    kp: 100.0
    kv: 2.0
    effort_limit_nm: 20.0
# Velocity limits for the joints whose URDF value is a placeholder (rad/s).
default_velocity_limit_radps: 3.0
# Nominal posture: arms and torso given; legs solved at load time for the stance below.
nominal_posture_rad:
  torso_pitch: 0.0
  torso_roll: 0.0
  torso_yaw: 0.0
  l_shoulder_pitch: -0.15
  l_shoulder_roll: 0.45
  l_shoulder_yaw: 0.0
  l_elbow: 0.6
  r_shoulder_pitch: -0.15
  r_shoulder_roll: 0.45
  r_shoulder_yaw: 0.0
  r_elbow: 0.6
stance:
  base_height_m: 0.60
  feet_lateral_distance_m: 0.136   # between the contact-box centres
  leg_seed_rad: {hip_pitch: 0.3, knee: -0.6, ankle_pitch: -0.3}
simulation:
  timestep_s: 0.002
  floor_friction: 1.0
controller:
  # Toe-off: the trailing foot lifts its heel by this pitch (rad) over the last 0.2 s of the double support
  # before its swing, about its toe edge, and is flat again by 60 % of the swing. With flat feet the trailing
  # ankle is sent past its -0.61 rad joint limit on every gait faster than 0.25 m/s (to -0.75 rad behind 0.36 m
  # strides); the real ankle stops there, the heel rises uncontrolled, the landing foot hovers unloaded and the
  # robot falls in the first steps (docs/envelope/stride-ceiling.md). 0.2: every rung still walks with the default
  # and the shipped gains; 0.3 lost icub-walk-0.25 on walk-0.25 (13.0 s). 0 restores the flat feet.
  toe_off_rad: 0.2
  # The heading loop (walktune.control.heading_loop): each swing takes back half of the walk's heading error (the
  # mean turn of the two feet's last stances on the floor), so a fast walk keeps its heading and its path. With it
  # the default gains walk 174 of 240 held-out draws on 12 gaits instead of 125, and end at most 0.21 m off their
  # plan instead of up to 1.4 m
  # (docs/results/heading-loop/). false restores the open heading, which every figure measured before it was
  # switched on used (docs/robust.md says which).
  heading_loop: true
  # The real iCubGenova09's rates (`--rates robot`): walking-controllers runs its whole-body loop at 500 Hz
  # (robotology/walking-controllers 7e76f51, iCubGenova09/dcm_walking_with_joypad.ini [GENERAL] sampling_time
  # 0.002); the centroidal MPC of centroidal-mpc-walking runs at 10 Hz (paper_romualdi_2022_icra_centroidal-mpc-walking
  # 0bed18c, iCubGenova09/centroidal_mpc_walking.ini [CENTOIDAL_MPC_RUNNER] sampling_time 0.1; that app runs its
  # whole-body loop at 100 Hz, walktune's default).
  robot_rates:
    whole_body_period_s: 0.002
    mpc_period_s: 0.1
    source: "walking-controllers 7e76f51 iCubGenova09 (500 Hz whole-body loop); centroidal-mpc-walking 0bed18c iCubGenova09 (10 Hz MPC)"
