# ergoCub (the paper's robot, 1.5 m, 56.7 kg) from a URDF the user supplies. walktune does not ship
# it (it is not on PyPI); see design/robot-models.md sections 4 and 5.
#
# Give the model with `--robot ergocub --robot-model PATH` or the environment variable
# WALKTUNE_ERGOCUB_MODEL. PATH may be
#   - the URDF itself: .../ergoCub/robots/ergoCubSN000/model.urdf;
#   - a folder below which a `model.urdf` lies: the robot folder (.../robots/ergoCubSN000), the
#     `ergoCub` folder, or the folder that holds `ergoCub/` (an ergocub-software `urdf/` folder, the
#     paper repository's `src/models/urdf`). When several robots are found, ergoCubSN000 is taken.
# Meshes (`package://ergoCub/...`) resolve against the nearest folder named `ergoCub` above the URDF,
# else against the folders listed in RRU_ADDITIONAL_PATHS that hold `ergoCub/`.
# Only the URDF is supported: the paper's MJCF (muj_model.xml) has no torso joints and a different
# mass (62.97 kg), and model_with_torso.xml switches gravity off for 23.5 kg.
#
# The URDF as shipped has one singular inertia (l_lower_leg): the loader clips its eigenvalues to
# >= 1e-5 kg m^2 (urdf_source._fix_inertia). All URDF efforts (50000) and velocities (120) are
# placeholders: the limits below replace them.
name: ergocub
description: ergoCub SN000 from a user-supplied URDF (ergocub-software, BSD-3-Clause), 56.7 kg, 23 controlled joints
source:
  kind: urdf
  package: ergoCub
  env_var: WALKTUNE_ERGOCUB_MODEL
  urdf_name: model.urdf
  urdf_glob: "*/ergoCubSN000/model.urdf"
base_link: root_link
# ergoCub's root_link is x forward, y left, z up (unlike iCub's): no yaw offset.
base_yaw_rad: 0.0
# The paper's 23 joints; the names are iCub's. The URDF's other 34 joints (neck 3, camera_tilt,
# wrists 3+3, fingers 12+12) are locked (turned into fixed joints) by the loader.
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
  # Sole frames: l_sole/r_sole (on the rear foot plate, x forward, z up), as in the paper's code.
  # Contact box: the footprint of the two foot plate meshes (l_foot_front + l_foot_rear) measured in
  # the sole frame: x -0.1181...+0.1181, y -0.050...+0.050, bottom 2 mm below the sole frame. The box
  # is 0.236 x 0.100 m, 1 cm thick, its bottom face on the mesh bottom (z = -0.002).
  #
  # FT frame: each ergoCub foot has two 6-axis sensors, ankle_2 -> foot_front and ankle_2 ->
  # foot_rear, each seeing one plate. The controller reads one wrench per foot, so the sensor site
  # goes on l_ankle_2, the link that carries both plates: it measures the whole foot's ground
  # reaction (what the sum of the two real sensors gives), less the weight of ankle_2 and the two
  # plates (1.98 kg; the standing ZMP estimate is biased by about 2 mm).
  left:
    sole_frame: l_sole
    ft_frame: l_ankle_2
    box_center_m: [0.0, 0.0, 0.003]
    box_size_m: [0.236, 0.100, 0.01]
  right:
    sole_frame: r_sole
    ft_frame: r_ankle_2
    box_center_m: [0.0, 0.0, 0.003]
    box_size_m: [0.236, 0.100, 0.01]
# chest: the torso frame the paper's IK uses (the QP tracks its stance orientation, so no offset).
torso_frame: chest
pelvis_frame: root_link
# Actuator groups: position servos (kp N m/rad, kv N m s/rad) with torque limits (N m).
# Torque limits: 100 N m for every joint, the +-100 N m range of the motors in the paper's own
# ergoCub simulation (muj_model.xml; it has no torso joints, the torso gets the same). Walking the
# forward trajectory uses at most 71 N m (knee), 52 N m (hip roll), 13 N m (torso), 7 N m (arms).
# Gains: at iCub's leg kp 3000 / kv 100 (or kp 4000) the 56.7 kg ergoCub stands but falls sideways
# on its first steps (3.2 s): the stance leg sags under the heavier body and the lateral sway grows.
# Stiffer leg servos walk the 20 s forward trajectory with the default gains: leg kp 6000-12000
# (kv 200) with torso kp 1500-8000, and kp 10000 with kv 100-300, all walk; kp 15000 / kv 300 falls.
# The values below sit in the middle of that region. The paper's own gains (legs kp
# 35*[70,70,40,100,100,100], kd 15*[0.15,0.15,0.35,0.15,0.15,0.15], torso ~100-120) stand but fall
# at 3.3 s here, like iCub's: they belong to the paper's torque-level joint loop, not to these servos.
actuator_groups:
  - joints: [l_hip_pitch, l_hip_roll, l_hip_yaw, l_knee, l_ankle_pitch, l_ankle_roll,
             r_hip_pitch, r_hip_roll, r_hip_yaw, r_knee, r_ankle_pitch, r_ankle_roll]
    kp: 10000.0
    kv: 200.0
    effort_limit_nm: 100.0
    armature_kg_m2: 0.05  # motor behind a 100:1 harmonic drive, as iCub's (see icub.yaml)
  - joints: [torso_pitch, torso_roll, torso_yaw]
    kp: 5000.0
    kv: 100.0
    effort_limit_nm: 100.0
    armature_kg_m2: 0.05
  - joints: [l_shoulder_pitch, l_shoulder_roll, l_shoulder_yaw, l_elbow,
             r_shoulder_pitch, r_shoulder_roll, r_shoulder_yaw, r_elbow]
    kp: 100.0
    kv: 2.0
    effort_limit_nm: 100.0
# Velocity limit for every joint (the URDF's 120 rad/s is a placeholder), rad/s.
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
  # Root 0.739 m (0.779 m with straight legs): knee -39.9 deg, hip pitch +18.5 deg, ankle -21.4 deg,
  # hip and ankle roll 0.5 deg, CoM 0.700 m. The hips are 0.149 m apart; the feet stand 0.16 m apart
  # (box centres). 0.15-0.18 m all walk.
  base_height_m: 0.739
  feet_lateral_distance_m: 0.16
  leg_seed_rad: {hip_pitch: 0.3, knee: -0.6, ankle_pitch: -0.3}
simulation:
  timestep_s: 0.002
  floor_friction: 1.0
controller:
  # Push recovery by stepping off by default (ControllerSettings(step_adapter=StepAdapterSettings()) turns it
  # on): over benchmarks/envelope.py's 120 undisturbed gaits it arms at the envelope's edge and walks fewer,
  # the default gains 76 instead of 83, ergocub-walk-0.2 80 instead of 84 (main 876c8dc), and on the paper's
  # walk it gains little: chest pushes for 0.1 s, 20 draws, 100 N 16 -> 16, 150 N 16 -> 16, 200 N 12 -> 14.
  push_stepping: false
  # The real ergoCubSN001's rates (`--rates robot`), from the dnn-mpc-walking app the paper's experiment ran on
  # (paper_romualdi_viceconte_2024_humanoids_dnn-mpc-walking 50d8269, ergoCubSN001/dnn-mpc-walking.ini):
  # [WHOLE_BODY_RUNNER] sampling_time 0.002 (500 Hz) and [CENTOIDAL_MPC_RUNNER] sampling_time 0.05 (20 Hz);
  # walking-controllers runs ergoCubSN001 at 1 kHz (it has no centroidal MPC).
  robot_rates:
    whole_body_period_s: 0.002
    mpc_period_s: 0.05
    source: "dnn-mpc-walking 50d8269 ergoCubSN001 (500 Hz whole-body loop, 20 Hz MPC)"
